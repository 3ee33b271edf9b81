#!/usr/bin/env python3
"""How long the demo takes: `arplace demo` into a fresh folder, wall and CPU-seconds, per stage.

Runs `arplace demo --profile PROFILE --robot ROBOT --out <fresh folder> --json` in a child process
and prints one JSON object:
``wall_seconds``, ``cpu_seconds`` (the demo and all its worker processes, user + system),
``stages`` (each stage's label, wall and CPU-seconds, from the demo's summary), and the
settings. By default the trial cache is off (``--no-trial-cache``), so every trial is run and
the figure is the demo's real cost; ``--trial-cache`` measures a second output folder instead.
Capability maps come from the cache folder (``--cache-dir``) when they are there.

Usage:
    python scripts/bench_demo.py                          # the B21, demo profile (about 10 minutes)
    python scripts/bench_demo.py --profile tiny --trial-cache
    python scripts/bench_demo.py --keep out-bench               # keep the demo's folder (report, store)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import pathlib
import resource
import subprocess
import sys
import tempfile
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="demo", choices=["tiny", "demo", "full"], help="the demo's profile")
    parser.add_argument("--robot", default="b21", help="the robot (default: b21)")
    parser.add_argument("--cache-dir", default=None, help="the cache folder (default: the environment's)")
    parser.add_argument("--trial-cache", action="store_true", help="let the demo reuse cached trials")
    parser.add_argument(
        "--keep",
        type=pathlib.Path,
        help="write the demo into this new folder and keep it (default: a temporary folder, removed)",
    )
    args = parser.parse_args(argv)
    if args.keep is not None and args.keep.exists():
        parser.error(f"--keep {args.keep}: the folder exists; the benchmark measures a fresh one")
    with contextlib.ExitStack() as stack:
        out = str(args.keep) if args.keep else stack.enter_context(tempfile.TemporaryDirectory(prefix="bench-demo-"))
        cmd = [
            sys.executable,
            "-m",
            "arplace_drake.cli",
            "demo",
            "--profile",
            args.profile,
            "--robot",
            args.robot,
            "--out",
            out,
            "--json",
        ]
        cmd += ["--cache-dir", args.cache_dir] if args.cache_dir else []
        cmd += [] if args.trial_cache else ["--no-trial-cache"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if p.returncode:
            print(p.stderr, file=sys.stderr)
            return p.returncode
        summary = json.loads(p.stdout)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(
        json.dumps(
            {
                "profile": args.profile,
                "robot": args.robot,
                "trial_cache": args.trial_cache,
                "wall_seconds": round(wall, 1),
                "cpu_seconds": round(cpu, 1),
                "stages": summary.get("stages", []),
            },
            sort_keys=True,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
