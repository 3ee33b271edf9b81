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
from arplace_drake.task import Task, load_task
from arplace_drake.trials.cache import open_trial_cache
from arplace_drake.trials.executor import run_trials
from arplace_drake.trials.parking import parked_cpu_seconds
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
    # The task (anything arplace_drake.task.load_task takes; None: the paper's cup on its table).
    task: Task | str | None = None

    def __post_init__(self):
        self.out_dir = pathlib.Path(self.out_dir)
        self.robot = load_robot(self.robot)
        self.task = load_task(self.task)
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
        """A store tag for the run's robot and task: the name itself for the B21 and the cup, else with theirs."""
        name = name if self.robot.is_default else f"{name}-{self.robot.name}"
        return name if self.task.spec_name == "" else f"{name}-{self.task.name}"

    @property
    def task_positions(self) -> list[list[float]]:
        """The task's training positions of the object (the paper's 12 cups for the cup)."""
        return [list(map(float, p)) for p in self.task.description.positions]

    @property
    def test_positions(self) -> list[list[float]]:
        """The task's Table II positions of the object, off the training grid."""
        return [list(map(float, p)) for p in self.task.description.test_positions]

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


def fisher(a: tuple, b: tuple) -> float:
    """Two-sided Fisher's exact test of (successes, trials) a against b."""
    return float(fisher_exact([[a[0], a[1] - a[0]], [b[0], b[1] - b[0]]])[1])


def cpu_seconds() -> float:
    """User and system CPU-seconds of this process, its children that have ended and its parked trial workers."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime + parked_cpu_seconds()
