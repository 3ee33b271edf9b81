"""Where work that outlives one output folder is kept: capability maps, by their hash.

The folder is ``$ARPLACE_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/arplace``, else
``~/.cache/arplace``; every command that builds a map takes ``--cache-dir`` to override it
(tests point it at a temporary folder). A map is a pure function of its config and arm model
file, so one built for any output folder serves every other.
"""

from __future__ import annotations

import os
import pathlib


def default_cache_dir() -> pathlib.Path:
    """The cache folder (see the module docstring); not created here."""
    if os.environ.get("ARPLACE_CACHE_DIR"):
        return pathlib.Path(os.environ["ARPLACE_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base).expanduser() / "arplace"


def cached_map_path(cache_dir: str | os.PathLike, digest: str) -> pathlib.Path:
    """The cached map of a map hash."""
    return pathlib.Path(cache_dir) / "capmaps" / f"{digest[:24]}.npz"
