"""Where work that outlives one output folder is kept: capability maps by their hash, trials, numba's code.

The folder is ``$ARPLACE_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/arplace``, else
``~/.cache/arplace``; every command that builds a map takes ``--cache-dir`` to override it
(tests point it at a temporary folder). A map is a pure function of its config and arm model
file, so one built for any output folder serves every other.
"""

from __future__ import annotations

import os
import pathlib

from arplace_drake.files import FileError, check_writable_folder


def default_cache_dir() -> pathlib.Path:
    """The cache folder (see the module docstring); not created here."""
    if os.environ.get("ARPLACE_CACHE_DIR"):
        return pathlib.Path(os.environ["ARPLACE_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base).expanduser() / "arplace"


def cached_map_path(cache_dir: str | os.PathLike, digest: str) -> pathlib.Path:
    """The cached map of a map hash."""
    return pathlib.Path(cache_dir) / "capmaps" / f"{digest[:24]}.npz"


def configure_numba_cache() -> None:
    """Points numba's compiled-code cache at ``<cache folder>/numba`` (before numba is imported).

    numba writes its cache next to the module by default, which a read-only install (a wheel in
    system site-packages, a container) does not allow; in the cache folder every later process
    starts warm. A ``NUMBA_CACHE_DIR`` of the user's own is kept, and so is numba's default when
    the cache folder cannot be written.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = default_cache_dir() / "numba"
    try:
        check_writable_folder(folder, "numba's cache")
    except FileError:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
