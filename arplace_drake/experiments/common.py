"""What every experiment shares: its run settings, its trials' seeds, the store, Fisher's test."""

from __future__ import annotations

import contextlib
import dataclasses
import pathlib
import resource
import time

from scipy.stats import fisher_exact

from arplace_drake.capability_map import CapabilityMap, build_or_load, config_for_arm
from arplace_drake.errors import ArplaceError, ConfigError
from arplace_drake.exploration import ExplorationConfig
from arplace_drake.files import child_path
from arplace_drake.robot import Robot, load_robot
from arplace_drake.trials.cache import open_trial_cache
from arplace_drake.trials.executor import run_trials
from arplace_drake.trials.spec import Outcome, TrialResult, TrialSpec
from arplace_drake.trials.store import TrialStore


class ExperimentError(ArplaceError, RuntimeError):
    """An experiment that cannot give its result from the trials it has."""


@dataclasses.dataclass
class RunSettings:
    """How an experiment runs: its scale, seed, where its artefacts go and how many workers."""

    # "tiny" (tests), "demo" (the main job) or "full" (the paper's scale).
    profile: str = "demo"
    # Seeds the samples, the trials and the human demonstrations.
    seed: int = 0
    # The artefact folder; trials go to its trials.sqlite unless ``store`` is given.
    out_dir: pathlib.Path = pathlib.Path("out")
    # Trial processes (0: one per core; 1: this process).
    workers: int = 0
    # No progress output.
    quiet: bool = True
    # An open TrialStore to use instead of the output folder's.
    store: TrialStore | None = None
    # The interface Meshcat servers listen on ("localhost": this machine only; "*": all).
    meshcat_host: str = "localhost"
    # The robot (anything arplace_drake.robot.load_robot takes; None: the paper's B21).
    robot: Robot | str | None = None
    # Capability maps by their hash, shared by every output folder (None: only the output folder's).
    cache_dir: pathlib.Path | None = None
    # Reuse trials kept in the cache folder by earlier runs (arplace_drake.trials.cache); new
    # results go there too. Needs cache_dir.
    trial_cache: bool = True
    # The stages the command runs (planned_stages), for "[k/n]" on each progress line; 0: uncounted.
    stages: int = 0

    def __post_init__(self):
        self.out_dir = pathlib.Path(self.out_dir)
        self.robot = load_robot(self.robot)
        self._stage, self._map_stage = 0, None
        self._marks: list = []  # (stage label, wall clock, CPU-seconds) at each stage's start

    def stage(self, name: str) -> str:
        """The next stage's progress label: "[k/n] name" when the stages are counted."""
        self._stage += 1
        label = f"[{self._stage}/{self.stages}] {name}" if self.stages else name
        self._marks.append((label, time.perf_counter(), cpu_seconds()))
        return label

    def stage_times(self) -> list[dict]:
        """Each stage so far with its wall and CPU-seconds (this process and its finished workers).

        A stage lasts until the next one starts (the last until now), so the fits, figures and
        recordings after a stage's trials count towards it.
        """
        ends = [*self._marks[1:], (None, time.perf_counter(), cpu_seconds())]
        return [
            {"stage": label, "wall_seconds": round(t1 - t0, 1), "cpu_seconds": round(c1 - c0, 1)}
            for (label, t0, c0), (_, t1, c1) in zip(self._marks, ends)
        ]

    def tag(self, name: str) -> str:
        """A store tag for the run's robot: the name itself for the B21, else with the robot's name."""
        return name if self.robot.is_default else f"{name}-{self.robot.name}"

    def capmap_path(self, arm: str = "") -> pathlib.Path:
        """Where the capability map of the robot's arm lives in the output folder.

        ``capmap.npz`` for the B21 (its two arms are alike), else ``capmap-<robot>-<arm>.npz``.
        """
        if self.robot.is_default:
            return self.out_dir / "capmap.npz"
        return child_path(self.out_dir, f"capmap-{self.robot.name}-{self.robot.default_arm(arm)}.npz")

    def capmap(self, arm: str = "") -> CapabilityMap:
        """The capability map of the robot's arm (first arm by default), built or loaded."""
        if self._map_stage is None:  # one stage, however many experiments ask for the map
            self._map_stage = self.stage("capability map")
        return build_or_load(
            self.capmap_path(arm),
            config_for_arm(self.robot, arm),
            quiet=self.quiet,
            workers=self.workers,
            cache_dir=self.cache_dir,
            stage=self._map_stage,
        )

    def exploration(self, **fields) -> ExplorationConfig:
        """The exploration config of the robot: its rectangle (:meth:`Robot.exploration_box`), and fields."""
        lower, upper = self.robot.exploration_box()
        return ExplorationConfig(lower=lower, upper=upper, **fields)

    def check_profile(self, profiles: dict) -> None:
        """Refuses a profile the experiment does not have."""
        if self.profile not in profiles:
            raise ConfigError(f"profile must be one of {sorted(profiles)}, not {self.profile!r}")


def run_stored(specs: list[TrialSpec], run: RunSettings, tag: str) -> list[TrialResult]:
    """Runs specs through a store.

    Runs specs through the run's store, or the output folder's (opened and closed here);
    trials stored already are read back, not run again.

    Raises:
        ExperimentError: some trials gave no result within the executor's timeout; they are
            stored as retryable, and learning from them as failures would be wrong.
    """
    stage = run.stage(f"{tag} trials")
    with contextlib.ExitStack() as stack:
        store = run.store or stack.enter_context(TrialStore(pathlib.Path(run.out_dir) / "trials.sqlite"))
        cache = stack.enter_context(open_trial_cache(run.cache_dir)) if run.cache_dir and run.trial_cache else None
        results = run_trials(
            specs, store=store, tag=tag, workers=run.workers, quiet=run.quiet, stage=stage, cache=cache
        )
    timeouts = sum(r.outcome == Outcome.TIMEOUT for r in results)
    if timeouts:
        raise ExperimentError(
            f"{timeouts} of {len(results)} {tag} trials gave no result within the timeout (a "
            f"loaded machine?); the others are stored: run the same command again to retry them"
        )
    return results


def planned_stages(command: str, robot: Robot) -> int:
    """How many stages (the map, each batch of trials) a command runs, for the "[k/n]" labels."""
    two_arms = len(robot.arm_names()) > 1
    table2 = 1 + 1 + 1 + int(two_arms) + 1 + 1 + 1 + 1  # map, table1, fit, [left], turn, turned, table2, offgrid
    counts = {
        "table1": 2,
        "table2": table2,
        "calibration": 3 + 3,
        "fixed-sweep": 3 + 1,
        "heading": 3,
        "demo": table2 + 3 + 1 + 3,
    }
    return counts[command]


# The bases of each experiment's seed formula (see trial_seeds).
_TASK_STRIDE, _PART_STRIDE = 1_000_000, 7919


def trial_seeds(experiment: str, seed: int, n: int, *, block: int = 0, part: int = 0) -> list[int]:
    """The seeds of n trials of an experiment.

    The seeds of n trials, one documented formula per experiment (trial ids depend on them,
    so they never change; ``i`` runs over the n trials).

    * ``table1``: ``block`` is the task (cup) index k, ``part`` 1 for training and 2 for test
      trials: ``1_000_000 k + seed + 7919 part + i``;
    * ``turn`` (the heading offset candidates of Table II): ``block`` is the candidate j:
      ``8_000_000 + 100_000 j + seed + 7919 * 3 + i``;
    * ``offgrid`` (the PDM's generalisation): ``block`` is the cup k, ``part`` 1 or 2:
      ``5_000_000 + 1_000_000 k + seed + 7919 part + i``;
    * ``table2``: ``block`` is the cell (cup index * 3 + covariance index):
      ``10_000_019 seed + 100_003 block + i``;
    * ``heading``: ``block`` is the model (0 facing the cup, 1 free heading), ``part`` 0 for
      training and 1 for evaluation: ``1_000_003 seed + 9_000_000 + 500_000 part + 100_000 block + i``;
    * ``collect`` (``arplace collect --random``): ``1_000_003 seed + i``;
    * ``calibration`` (the map's calibration and its measurement): ``block`` is the set:
      ``100_000_007 seed + 20_000_000 + 100_000 block + i``;
    * ``sweep`` (FIXED at a grid of offsets): ``block`` is the (cup, covariance) cell:
      ``100_000_007 seed + 40_000_000 + 100_000 block + i``;
    * ``episode`` (closed-loop episodes, scripts/bench_episode.py's online row): ``block`` is
      the (cup, covariance) cell: ``100_000_007 seed + 60_000_000 + 100_000 block + i``.
    """
    if experiment == "table1":
        first = _TASK_STRIDE * block + seed + _PART_STRIDE * part
    elif experiment == "turn":
        first = 8_000_000 + 100_000 * block + seed + _PART_STRIDE * 3
    elif experiment == "offgrid":
        first = 5_000_000 + _TASK_STRIDE * block + seed + _PART_STRIDE * part
    elif experiment == "table2":
        first = seed * 10_000_019 + block * 100_003
    elif experiment == "heading":
        first = seed * 1_000_003 + 9_000_000 + 500_000 * part + 100_000 * block
    elif experiment == "collect":
        first = seed * 1_000_003
    elif experiment == "calibration":
        first = seed * 100_000_007 + 20_000_000 + 100_000 * block
    elif experiment == "sweep":
        first = seed * 100_000_007 + 40_000_000 + 100_000 * block
    elif experiment == "episode":
        first = seed * 100_000_007 + 60_000_000 + 100_000 * block
    else:
        raise ValueError(f"no seed formula for experiment {experiment!r}")
    return [first + i for i in range(n)]


def fisher(a: tuple, b: tuple) -> float:
    """Two-sided Fisher's exact test of (successes, trials) a against b."""
    return float(fisher_exact([[a[0], a[1] - a[0]], [b[0], b[1] - b[0]]])[1])


def cpu_seconds() -> float:
    """User and system CPU-seconds of this process and of its children that have ended."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime
