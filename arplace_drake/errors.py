"""Errors a user can act on. The CLI prints them as one line without a traceback."""

import reprlib

# At most this many characters of a value are shown in an error message.
SHOWN_CHARACTERS = 60

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxdict, _REPR.maxlist, _REPR.maxtuple = 2, 4, 4, 4
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = SHOWN_CHARACTERS


class ArplaceError(Exception):
    """Base of the project's own errors; the message names the problem."""


def shown(value, limit: int = SHOWN_CHARACTERS) -> str:
    """A short, bounded repr of a value for an error message (at most ``limit`` characters).

    Nested containers are cut at a few levels and elements, so that a value that is huge
    (a 20 MB string) or shares itself many times over (a YAML alias bomb) prints in
    constant time and space.
    """
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def reason(e: BaseException, limit: int = 200) -> str:
    """An exception's message for an error line: its first line, at most ``limit`` characters."""
    text = (str(e).strip().splitlines() or [type(e).__name__])[0]
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ConfigError(ArplaceError, ValueError):
    """A configuration file or value that cannot be used; the message names the problem."""
