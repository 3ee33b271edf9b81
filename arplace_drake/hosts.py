"""Host names a server is asked to listen on, checked before any server starts."""

from __future__ import annotations

import concurrent.futures
import socket

from arplace_drake.errors import ArplaceError, shown


class HostError(ArplaceError, ValueError):
    """A host a server cannot listen on; the message names the option and the host."""


# How long resolving a --meshcat-host may take, seconds (a typo must not hang the command).
HOST_LOOKUP_SECONDS = 5.0


def check_host(host: str) -> str:
    """The host, if Meshcat can listen on it: "*", or a name or address this machine resolves.

    Drake's server retries an unresolvable host for ever and ignores SIGTERM meanwhile, so the
    name is resolved here first, in a thread bounded by HOST_LOOKUP_SECONDS.

    Raises:
        HostError: naming --meshcat-host and the host.
    """
    if host == "*":
        return host
    if not isinstance(host, str) or not host or len(host) > 253 or any(c.isspace() for c in host):
        raise HostError(f"--meshcat-host {shown(host)} is not a host name or address")
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
    try:
        infos = pool.submit(socket.getaddrinfo, host, None, type=socket.SOCK_STREAM).result(timeout=HOST_LOOKUP_SECONDS)
    except concurrent.futures.TimeoutError:
        raise HostError(
            f"--meshcat-host {shown(host)}: no answer resolving it within {HOST_LOOKUP_SECONDS:g} s "
            f"(use localhost, an address of this machine, or '*')"
        ) from None
    except (OSError, UnicodeError) as e:
        raise HostError(
            f"--meshcat-host {shown(host)} cannot be resolved ({e}); use localhost, an address of this machine, or '*'"
        ) from None
    finally:
        pool.shutdown(wait=False)
    for family, kind, proto, _, address in infos:
        try:
            with socket.socket(family, kind, proto) as sock:
                sock.bind((address[0], 0))
            return host
        except OSError:
            continue
    raise HostError(
        f"--meshcat-host {shown(host)} is not an address of this machine; Meshcat can only listen "
        f"on one of its own (localhost, or '*' for every interface)"
    )
