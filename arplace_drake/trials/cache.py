"""Trials kept across output folders: a trial store in the cache folder, one per version of the code.

A trial is a pure function of its spec (which carries its seed) and of the code and model files
that run it. The cache is a :class:`~arplace_drake.trials.store.TrialStore` at
``<cache folder>/trials/<code hash>.sqlite``, where the code hash (:func:`trial_code_hash`) covers
every source file of the package and every file of its model package: any change to them starts
a fresh cache, so a result is never reused by code that might decide it differently. Trials
of the built-in robots and of robots named by their content (``NAME@HASH``) are cached; older
specs that named a user's description file are not (the file may have changed under that path).

:func:`arplace_drake.trials.executor.run_trials` takes the cache: trials it holds are copied into
the run's own store instead of being run again, and every new result goes into both. The run's
store ends with the same trials, outcomes and results either way (tested).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import pathlib

from arplace_drake.packages import models_dir
from arplace_drake.robot.description import BUILTIN
from arplace_drake.robot.loaded import SPEC_NAME
from arplace_drake.trials.spec import TrialSpec
from arplace_drake.trials.store import TrialStore

_PACKAGE = pathlib.Path(__file__).resolve().parents[1]


@functools.cache
def trial_code_hash() -> str:
    """SHA-256 over the package's Python sources and the model package's files (names and bytes)."""
    h = hashlib.sha256()
    systems = importlib.util.find_spec("arplace_drake.systems").submodule_search_locations
    roots = [_PACKAGE, *(pathlib.Path(p).resolve() for p in systems), models_dir().resolve()]
    for root in roots:
        for path in sorted(
            p
            for p in root.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and (p.suffix == ".py" or root == roots[-1])
        ):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def cacheable(spec: TrialSpec) -> bool:
    """Is the trial's result a function of its spec and this code alone?

    A built-in robot's trial, or one naming its robot by content (``NAME@HASH``); not one of the
    older specs that named a description file, whose content could have changed since.
    """
    return spec.robot == "" or spec.robot in BUILTIN or SPEC_NAME.fullmatch(spec.robot) is not None


def open_trial_cache(cache_dir: str | os.PathLike) -> TrialStore:
    """The trial cache of this code in a cache folder (created when missing)."""
    return TrialStore(pathlib.Path(cache_dir) / "trials" / f"{trial_code_hash()[:24]}.sqlite")
