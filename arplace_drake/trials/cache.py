"""Trials kept across output folders: a trial store in the cache folder, one per version of the code that runs a trial.

A trial is a pure function of its spec (which carries its seed) and of the code and model files
that run it. The cache is a :class:`~arplace_drake.trials.store.TrialStore` at
``<cache folder>/trials/<code hash>.sqlite``, where the code hash (:func:`trial_code_hash`) covers
the sources of the modules a trial runs (:func:`trial_modules`: the import closure of
:mod:`arplace_drake.trials.runner`, read from the sources), the versions of the third-party
distributions they import, and every file of the model package. A change to any of them starts a
fresh cache, so a result is never reused by code that might decide it differently; a change to an
experiment, a figure, the report or the command line keeps it. Trials of the built-in robots and of
robots named by their content (``NAME@HASH``) are cached; older specs that named a user's
description file are not (the file may have changed under that path).

:func:`arplace_drake.trials.executor.run_trials` takes the cache: trials it holds are copied into
the run's own store instead of being run again, and every new result goes into both. The run's
store ends with the same trials, outcomes and results either way (tested).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.metadata
import importlib.util
import os
import pathlib
import sys

from arplace_drake.packages import models_dir
from arplace_drake.robot.description import BUILTIN
from arplace_drake.robot.loaded import SPEC_NAME
from arplace_drake.trials.spec import TrialSpec
from arplace_drake.trials.store import TrialStore

TRIAL_ENTRY = "arplace_drake.trials.runner"


def _source(module: str) -> pathlib.Path | None:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):  # ``from package import name`` where name is not a module
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    return pathlib.Path(spec.origin).resolve()


@functools.cache
def trial_modules() -> tuple[dict[str, pathlib.Path], frozenset[str]]:
    """The package's modules a trial runs (name -> source) and the top-level third-party modules they import.

    The import closure of :data:`TRIAL_ENTRY` over every ``import`` statement of its sources,
    function-local ones included, and over the packages that contain each module (importing
    ``a.b`` runs ``a/__init__.py``). Read from the sources with :mod:`ast`, so it holds every
    module a trial could import, not only those one trial happened to.
    """
    own = TRIAL_ENTRY.split(".")[0]
    found: dict[str, pathlib.Path] = {}
    third_party: set[str] = set()
    todo = [TRIAL_ENTRY]
    while todo:
        name = todo.pop()
        if name in found or (path := _source(name)) is None:
            continue
        found[name] = path
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            else:
                continue
            for n in names:
                top = n.split(".")[0]
                if top == own:
                    todo.append(n)
                elif top not in sys.stdlib_module_names and top != "__future__":
                    third_party.add(top)
    return found, frozenset(third_party)


def _distribution_versions(modules) -> list[str]:
    """``name==version`` of the installed distributions providing these top-level modules."""
    providers = importlib.metadata.packages_distributions()
    dists = sorted({d for m in modules for d in providers.get(m, ())})
    return [f"{d}=={importlib.metadata.version(d)}" for d in dists]


@functools.cache
def trial_code_hash() -> str:
    """SHA-256 over the sources a trial runs, the versions of what they import, and the model package's files."""
    h = hashlib.sha256()
    modules, third_party = trial_modules()
    for name in sorted(modules):
        h.update(name.encode())
        h.update(modules[name].read_bytes())
    for line in _distribution_versions(third_party):
        h.update(line.encode())
    root = models_dir().resolve()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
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
