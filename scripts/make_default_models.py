#!/usr/bin/env python3
"""Fits the ARPLACE models that ship with the package, one per built-in robot.

Each is the model `arplace demo` fits for that robot (the demo profile, seed 0): the PDM over
Table I's Default boundaries (the same trials, same specs and ids), with its map calibration
fitted on FIT_TRIALS trials of its own instead of the demo's 2,600 (``arplace experiment
calibration --fit-trials 16000`` fits and measures the same one). It is written to
``models/arplace/<robot>.npz``, which `arplace episode`, the README's embedding snippet and
``arplace_drake.examples.embed`` load when no ``out/pdm.npz`` exists, so that a fresh install
runs a fetch in its first minute.

Usage:
    python scripts/make_default_models.py                 # every built-in robot
    python scripts/make_default_models.py --robot b21 --work /tmp/models

Prints one JSON object: per robot the file, its SHA-256, n_modes, the trials it took and
wall and CPU seconds.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import resource
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
# The shipped models' calibration is fitted on this many trials (the demo's 2,600 in its proportions,
# scaled): on 10,000 held-out trials the demo's is measurably off and this one is not (README).
FIT_TRIALS = 16000


def cpu_seconds() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main(argv=None) -> int:
    from arplace_drake.robot.description import BUILTIN

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", choices=BUILTIN, action="append", help="a built-in robot (default: all)")
    parser.add_argument(
        "--work",
        type=pathlib.Path,
        default=ROOT / "out" / "default-models",
        help="folder for the trial stores and maps (default: out/default-models)",
    )
    parser.add_argument(
        "--out",
        type=pathlib.Path,
        default=ROOT / "models" / "arplace",
        help="where the models are written (default: models/arplace)",
    )
    parser.add_argument("--workers", type=int, default=0, help="trial processes (default 0: one per core)")
    parser.add_argument(
        "--fit-trials",
        type=int,
        default=FIT_TRIALS,
        help=f"the map calibration's fit trials (default {FIT_TRIALS}: see the module docstring)",
    )
    args = parser.parse_args(argv)

    from arplace_drake.cache import default_cache_dir
    from arplace_drake.experiments.common import RunSettings
    from arplace_drake.experiments.model import fit_arplace_model
    from arplace_drake.experiments.table1 import run_table1
    from arplace_drake.trials import TrialStore

    report = {}
    for name in args.robot or BUILTIN:
        t0, c0 = time.perf_counter(), cpu_seconds()
        run = RunSettings(
            profile="demo",
            seed=0,
            out_dir=args.work / name,
            workers=args.workers,
            robot=name,
            quiet=False,
            cache_dir=default_cache_dir(),  # the arm's map, built once for every command (as `arplace` does)
        )
        model = fit_arplace_model(run, run_table1(run), fit_trials=args.fit_trials)
        path = args.out / f"{name}.npz"
        model.save(path)
        with TrialStore(run.out_dir / "trials.sqlite", readonly=True) as store:
            trials = store.count()
        report[name] = {
            "file": str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path),
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            "n_modes": int(model.first.n_modes_),
            "trials": trials,
            "wall_seconds": round(time.perf_counter() - t0, 1),
            "cpu_seconds": round(cpu_seconds() - c0, 1),
        }
        print(f"{name}: {report[name]}", file=sys.stderr)
    print(json.dumps(report, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
