"""What the ``arplace`` commands share: JSON output and the options every run takes."""

from __future__ import annotations

import argparse
import json
import pathlib


def print_json(obj) -> None:
    """Prints one JSON object on stdout."""
    print(json.dumps(obj, sort_keys=True))


def add_scenario_arg(p: argparse.ArgumentParser) -> None:
    """The --scenario option."""
    p.add_argument("--scenario", type=pathlib.Path, default=None,
                   help="scenario YAML (default: the built-in kitchen scene)")


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of every experiment run: profile, seed, output folder, workers, output."""
    p.add_argument("--profile", choices=["tiny", "demo", "full"], default="demo",
                   help="scale: tiny (tests), demo (the main job), full (the paper's)")
    p.add_argument("--seed", type=int, default=0, help="seed of samples, trials and human data")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out"), help="artefact folder")
    p.add_argument("--workers", type=int, default=0, help="trial processes (0: one per core; 1: this process)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run_settings(args):
    """Run settings from parsed options.

    The :class:`~arplace_drake.experiments.common.RunSettings` of parsed run options
    (quiet when JSON is printed).
    """
    from arplace_drake.experiments.common import RunSettings
    return RunSettings(profile=args.profile, seed=args.seed, out_dir=args.out, workers=args.workers,
                       quiet=args.quiet or args.json)
