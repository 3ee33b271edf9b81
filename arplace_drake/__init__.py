"""arplace-drake: a mobile manipulator learns where to stand to grasp (Stulp et al., Humanoids 2009)."""

from arplace_drake._version import __version__
from arplace_drake.cache import configure_numba_cache

configure_numba_cache()

__all__ = ["__version__"]
