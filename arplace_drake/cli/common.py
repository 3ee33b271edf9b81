"""What the ``arplace`` commands share: JSON output and the options every run takes."""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every command's help: each option's default shown, the examples epilog as written.

    Options without a default (None, empty, a flag that is off) say what happens then in
    their own help text, as do those whose help already names their default.
    """

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default in (None, "", False, argparse.SUPPRESS) or action.required or "default" in text:
            return text
        return super()._get_help_string(action)


def print_json(obj) -> None:
    """Prints one JSON object on stdout."""
    print(json.dumps(obj, sort_keys=True))


def add_scenario_arg(p: argparse.ArgumentParser) -> None:
    """The --scenario option."""
    p.add_argument("--scenario", type=pathlib.Path, default=None,
                   help="scenario YAML: the table's pose, the cup and the robot's start (default: the built-in "
                        "kitchen scene, models/scenarios/default.yaml)")


def add_robot_arg(p: argparse.ArgumentParser) -> None:
    """The --robot option."""
    p.add_argument("--robot", default="b21", metavar="YAML",
                   help="robot description: a models/robots/NAME.yaml file of your own, or a built-in's name "
                        "(b21, the paper's robot; ridgeback_panda)")


def load_robot_arg(args):
    """The robot the --robot option names (a ConfigError naming the file and field when it does not load)."""
    from arplace_drake.robot import load_robot
    return load_robot(args.robot)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of every experiment run: profile, seed, output folder, workers, robot, output."""
    p.add_argument("--profile", choices=["tiny", "demo", "full"], default="demo",
                   help="scale: tiny (tests, about 2 minutes), demo (the main job), full (the paper's: hours)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the samples, the trials and the human data")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out"),
                   help="artefact folder (trials.sqlite, figures, report; created if missing)")
    p.add_argument("--workers", type=workers, default=0, help="trial processes (0: one per core; 1: this process)")
    add_cache_dir(p)
    add_robot_arg(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_meshcat_host(p)


def run_settings(args):
    """Run settings from parsed options.

    The :class:`~arplace_drake.experiments.common.RunSettings` of parsed run options
    (quiet when JSON is printed).
    """
    from arplace_drake.experiments.common import RunSettings, planned_stages
    robot = load_robot_arg(args)
    command = getattr(args, "experiment", None) or args.command
    return RunSettings(profile=args.profile, seed=args.seed, out_dir=args.out, workers=args.workers,
                       quiet=args.quiet or args.json, meshcat_host=args.meshcat_host, robot=robot,
                       cache_dir=args.cache_dir, stages=planned_stages(command, robot))


def add_cache_dir(p: argparse.ArgumentParser) -> None:
    """The --cache-dir option: where capability maps are kept by their hash, shared by every output folder."""
    from arplace_drake.cache import default_cache_dir
    p.add_argument("--cache-dir", type=pathlib.Path, default=default_cache_dir(),
                   help="capability maps by their hash, shared by all output folders (env ARPLACE_CACHE_DIR)")


def _number(text: str, kind, what: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def finite_float(text: str) -> float:
    """An argparse type: a finite number."""
    return _number(text, float, "a number")


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    value = _number(text, float, "a number")
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; it must be 0 or more")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    value = _number(text, float, "a number")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be more than 0")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    value = _number(text, int, "an integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
    return value


def seed(text: str) -> int:
    """An argparse type: a seed, an integer >= 0."""
    value = _number(text, int, "an integer")
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; seeds are integers from 0")
    return value


def workers(text: str) -> int:
    """An argparse type: 0 (one per core) to WORKERS_PER_CORE workers per core."""
    from arplace_drake.config import WORKERS_PER_CORE
    value = _number(text, int, "an integer")
    most = WORKERS_PER_CORE * (os.cpu_count() or 1)
    if not 0 <= value <= most:
        raise argparse.ArgumentTypeError(f"{text!r}: workers must be from 0 (one per core) to {most} "
                                         f"({WORKERS_PER_CORE} per core on this machine)")
    return value


def timeout(text: str) -> float | None:
    """An argparse type: seconds > 0, or 0 for no limit (None)."""
    value = _number(text, float, "a number of seconds")
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; give seconds, or 0 for no limit")
    return None if value == 0 else value


def add_meshcat_host(p: argparse.ArgumentParser) -> None:
    """The --meshcat-host option of commands that start a Meshcat server."""
    p.add_argument("--meshcat-host", default="localhost", metavar="HOST",
                   help="interface the Meshcat server listens on: localhost (this machine only) or '*' (every "
                        "interface, reachable from other machines)")
