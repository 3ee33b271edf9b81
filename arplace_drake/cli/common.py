"""What the ``arplace`` commands share: JSON output and the options every run takes."""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib

from arplace_drake.errors import ArplaceError, shown


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every command's help: each option's default shown, the examples epilog as written.

    Every default is shown, 0 and False included (an empty string reads "empty"); options
    without one (None) say what happens then in their own help text, as do those whose help
    already names their default.
    """

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or action.default is argparse.SUPPRESS or action.required or "default" in text:
            return text
        value = "empty" if action.default == "" else "%(default)s"
        return f"{text} (default: {value})"


def print_json(obj) -> None:
    """Prints one JSON object on stdout."""
    print(json.dumps(obj, sort_keys=True))


def add_scenario_arg(p: argparse.ArgumentParser) -> None:
    """The --scenario option."""
    p.add_argument(
        "--scenario",
        type=pathlib.Path,
        default=None,
        help="scenario YAML: the table's pose, the cup and the robot's start (default: the built-in "
        "kitchen scene, models/scenarios/default.yaml)",
    )


def add_task_arg(p: argparse.ArgumentParser) -> None:
    """The --task option."""
    p.add_argument(
        "--task",
        default=None,
        metavar="YAML",
        help="the task: a task file of your own (models/tasks/*.yaml shows how) or a built-in's name: cup "
        "(the paper's, the default), bottle_counter, bowl_coffee_table, box_shelf; it replaces the scenario's",
    )


def task_of(args, scenario=None):
    """The task --task names, else the scenario's, else the cup (a ConfigError naming the file and field)."""
    from arplace_drake.task import load_task

    if getattr(args, "task", None):
        return load_task(args.task)
    return load_task(scenario.task if scenario is not None else None)


def scenario_of(args, robot):
    """The --scenario (or the default scene) with the --task in it, checked.

    The task's object stands at its ``object_at`` unless a --scenario places it; it must lie on the
    support surface, and the robot's start clear of the furniture and the obstacles.
    """
    import dataclasses

    from arplace_drake.config import CupOnTable
    from arplace_drake.scenario import load_scenario

    scenario = load_scenario(args.scenario, robot=robot)
    if not getattr(args, "task", None):
        return scenario
    task = task_of(args)
    cup = scenario.cup if args.scenario is not None else CupOnTable(*task.description.object_at)
    scenario = dataclasses.replace(scenario.with_task(task), cup=cup)
    where = args.scenario or "the default scenario"
    try:
        scenario.check_task(task)
    except Exception as e:
        raise type(e)(f"{where} with --task {args.task}: {e}") from None
    s = scenario.robot_start
    robot.check_start(scenario.table, (s.x, s.y, s.theta), f"{where}: robot_start", task=task)
    return scenario


def add_cov_arg(p: argparse.ArgumentParser) -> None:
    """The --cov option (the same default in every command)."""
    p.add_argument(
        "--cov",
        type=non_negative_float,
        default=0.0,
        help="isotropic variance of the belief about the cup, m^2 (0: its position is known; 0.01: a "
        "standard deviation of 10 cm)",
    )


# Where arplace demo and arplace experiment table2 write their model by default.
DEFAULT_PDM = pathlib.Path("out/pdm.npz")


def add_pdm_arg(p: argparse.ArgumentParser, use: str) -> None:
    """The --pdm option: the ARPLACE model; by default the output folder's, else the one shipped for the robot."""
    p.add_argument(
        "--pdm",
        type=pathlib.Path,
        default=None,
        help=f"{use} (none given: {DEFAULT_PDM} if it exists, as arplace demo and arplace experiment "
        f"table2 write it, else the model shipped for a built-in robot)",
    )


def pdm_of(args, robot, *, quiet: bool = False, task=None):
    """The ARPLACE model that --pdm names, or the default, saying which it used (on stderr).

    Raises:
        CliError: no --pdm, no out/pdm.npz and no model shipped for the robot; or a model learnt for
            another task than ``task`` (a Task; None: the cup).
    """
    import sys

    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.packages import shipped_model

    if args.pdm is not None:
        path, how = args.pdm, "given"
    elif DEFAULT_PDM.exists():
        path, how = DEFAULT_PDM, "the output folder's"
    else:
        path = shipped_model(robot.name) if robot.spec_name == robot.name else None
        how = f"the model shipped for {robot.name} (demo profile, seed 0; calibrated on 16,000 trials)"
        if path is None:
            raise CliError(
                f"no ARPLACE model for robot {robot.name}: fit one with `arplace demo --robot ...` "
                f"(it writes OUT/pdm.npz) and give --pdm"
            )
    model = ArplaceModel.load(path)
    wanted = task.spec_name if task is not None else ""
    if model.task != wanted:
        raise CliError(
            f"the ARPLACE model {path} ({how}) was learnt for task {model.task or 'cup'}, not "
            f"{wanted or 'cup'}: give --pdm a model of this task (arplace experiment table2 --task ... writes one)"
        )
    if not quiet and how != "given":
        print(f"ARPLACE model: {path} ({how}; --pdm chooses another)", file=sys.stderr)
    return model


def add_robot_arg(p: argparse.ArgumentParser) -> None:
    """The --robot option."""
    p.add_argument(
        "--robot",
        default="b21",
        metavar="YAML",
        help="robot description: a models/robots/NAME.yaml file of your own, or a built-in's name "
        "(b21, the paper's robot; ridgeback_panda)",
    )


def load_robot_arg(args):
    """The robot the --robot option names (a ConfigError naming the file and field when it does not load)."""
    from arplace_drake.robot import load_robot

    return load_robot(args.robot)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of every experiment run: profile, seed, output folder, workers, robot, task, output."""
    p.add_argument(
        "--profile",
        choices=["tiny", "demo", "full"],
        default="demo",
        help="scale: tiny (tests, about 2 minutes), demo (the main job), full (the paper's: hours)",
    )
    p.add_argument("--seed", type=seed, default=0, help="seed of the samples, the trials and the human data")
    p.add_argument(
        "--out",
        type=pathlib.Path,
        default=pathlib.Path("out"),
        help="artefact folder (trials.sqlite, figures, report; created if missing)",
    )
    p.add_argument("--workers", type=workers, default=0, help="trial processes (0: one per core; 1: this process)")
    add_cache_dir(p)
    add_trial_cache_arg(p)
    add_robot_arg(p)
    add_task_arg(p)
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
    return RunSettings(
        profile=args.profile,
        seed=args.seed,
        out_dir=args.out,
        workers=args.workers,
        quiet=args.quiet or args.json,
        meshcat_host=args.meshcat_host,
        robot=robot,
        cache_dir=args.cache_dir,
        trial_cache=not args.no_trial_cache,
        stages=planned_stages(command, robot),
        task=task_of(args),
    )


def add_cache_dir(p: argparse.ArgumentParser) -> None:
    """The --cache-dir option: where maps, trials and compiled code outlive one output folder."""
    p.add_argument(
        "--cache-dir",
        type=cache_dir,
        default=None,
        help="capability maps by their hash and trials by the code's hash, shared by all output folders "
        "(default: $ARPLACE_CACHE_DIR, else $XDG_CACHE_HOME/arplace, else ~/.cache/arplace)",
    )


def add_trial_cache_arg(p: argparse.ArgumentParser) -> None:
    """The --no-trial-cache option."""
    p.add_argument(
        "--no-trial-cache",
        action="store_true",
        help="run every trial not in the output folder's store, even those kept in the cache folder by "
        "earlier runs of this code (the stores end the same either way)",
    )


def cache_dir(text: str) -> pathlib.Path:
    """An argparse type: a folder that is, or can be made, a writable cache folder."""
    from arplace_drake.files import FileError, check_writable_folder

    try:
        return check_writable_folder(pathlib.Path(text).expanduser(), f"the cache folder {shown(text)}")
    except FileError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def resolve_cache_dir(args) -> None:
    """Fills in --cache-dir's default (the environment's cache folder, checked like a given one)."""
    if getattr(args, "cache_dir", False) is None:
        from arplace_drake.cache import default_cache_dir

        try:
            args.cache_dir = cache_dir(str(default_cache_dir()))
        except argparse.ArgumentTypeError as e:
            raise CliError(
                f"{e} (the default, from ARPLACE_CACHE_DIR, XDG_CACHE_HOME or ~/.cache/arplace); give --cache-dir"
            ) from None


class CliError(ArplaceError, ValueError):
    """A command line that cannot run; the message names the option."""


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


# Seeds are unsigned 32-bit integers (Drake's RandomGenerator takes no more).
MAX_SEED = 2**32 - 1


def seed(text: str) -> int:
    """An argparse type: a seed, an integer from 0 to MAX_SEED."""
    value = _number(text[:40], int, "an integer")
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: seeds are integers from 0 to {MAX_SEED}")
    return value


def seed_range(text: str) -> list[int]:
    """An argparse type: seeds as A-B (inclusive) or A,B,... (at most 100, each a seed)."""
    text = text.strip()
    try:
        if "-" in text and "," not in text:
            lo, hi = (seed(t) for t in text.split("-", 1))
            values = list(range(lo, hi + 1))
        else:
            values = [seed(t) for t in text.split(",") if t.strip()]
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: {e}") from None
    if not 1 <= len(values) <= 100 or len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: give 1 to 100 different seeds, as A-B or A,B,...")
    return values


def bounded_float(lo: float, hi: float):
    """An argparse type: a finite number from lo to hi."""

    def parse(text: str) -> float:
        value = _number(text, float, "a number")
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} must be from {lo:g} to {hi:g}")
        return value

    parse.__name__ = f"number from {lo:g} to {hi:g}"
    return parse


def workers(text: str) -> int:
    """An argparse type: 0 (one per core) to WORKERS_PER_CORE workers per core."""
    from arplace_drake.config import WORKERS_PER_CORE

    value = _number(text, int, "an integer")
    most = WORKERS_PER_CORE * (os.cpu_count() or 1)
    if not 0 <= value <= most:
        raise argparse.ArgumentTypeError(
            f"{text!r}: workers must be from 0 (one per core) to {most} ({WORKERS_PER_CORE} per core on this machine)"
        )
    return value


def timeout(text: str) -> float | None:
    """An argparse type: seconds > 0, or 0 for no limit (None)."""
    value = _number(text, float, "a number of seconds")
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative; give seconds, or 0 for no limit")
    return None if value == 0 else value


def add_meshcat_host(p: argparse.ArgumentParser) -> None:
    """The --meshcat-host option of commands that start a Meshcat server."""
    p.add_argument(
        "--meshcat-host",
        type=meshcat_host,
        default="localhost",
        metavar="HOST",
        help="interface the Meshcat server listens on: localhost (this machine only) or '*' (every "
        "interface, reachable from other machines)",
    )


def meshcat_host(text: str) -> str:
    """An argparse type: a host Meshcat can listen on, resolved now (a typo must not hang Drake later)."""
    from arplace_drake.hosts import HostError, check_host

    try:
        return check_host(text)
    except HostError as e:
        raise argparse.ArgumentTypeError(
            str(e).removeprefix(f"--meshcat-host {shown(text)}").lstrip(" :") or str(e)
        ) from None
