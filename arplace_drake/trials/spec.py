"""What a trial is: its spec (inputs and seed), its result, and the outcome enum (§V).

A trial is a pure function of its :class:`TrialSpec` (which carries its seed): the same spec
gives the same :class:`TrialResult` in any process, and the spec's hash is its id in the
store. :mod:`arplace_drake.trials.runner` runs one.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math

import numpy as np

from arplace_drake import frames
from arplace_drake.config import TablePose, check_finite, is_name
from arplace_drake.errors import ConfigError, shown
from arplace_drake.localization import check_covariance
from arplace_drake.model_files import ModelFileError, check_trusted_path
from arplace_drake.robot.description import BUILTIN
from arplace_drake.robot.loaded import SPEC_NAME
from arplace_drake.task import BUILTIN_TASKS, load_task
from arplace_drake.task.loaded import TASK_SPEC_NAME
from arplace_drake.yaml_io import check_types

# How far from the table's centre a base goal may be, metres.
MAP_HALF_SIZE = 3.0


class Outcome(str, enum.Enum):
    """Outcome of a trial: success or the cause of the failure."""

    SUCCESS = "success"
    BASE_GOAL_IN_COLLISION = "base_goal_in_collision"
    NO_BASE_PATH = "no_base_path"
    UNREACHABLE = "unreachable"
    NO_ARM_PATH = "no_arm_path"
    COLLISION = "collision_during_execution"
    GRASP_MISSED = "grasp_missed"
    CUP_KNOCKED_OVER = "cup_knocked_over"
    CUP_DROPPED = "cup_dropped"
    # The trial gave no result within the executor's per-trial timeout (its worker was stopped).
    TIMEOUT = "timeout"


@dataclasses.dataclass
class TrialSpec:
    """Everything a trial depends on. Positions of the cup are in the table-top frame S."""

    # The robot's belief about the cup when it chooses where to go: mean (x, y) ...
    cup_mean: list[float] = dataclasses.field(default_factory=lambda: [0.0, -0.2])
    # ... and covariance, row-major 2x2, m^2.
    cup_cov: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])
    # The true cup (x, y); empty: drawn from the belief with the seed.
    cup_true: list[float] = dataclasses.field(default_factory=list)
    # "given": cup_mean and cup_cov are the belief at navigation time (Table II sets them).
    # "localizer": they are the localiser's prior; the belief at navigation time is the
    # Kalman filter's after the camera has watched the true cup from the start pose.
    belief: str = "given"
    # Base goal (x, y) in the world, metres.
    base_goal: list[float] = dataclasses.field(default_factory=lambda: [0.0, -0.9])
    # Heading of the base relative to facing the believed cup, radians.
    heading_offset: float = 0.0
    # On arrival, after looking at the cup, turn in place to face the estimate (plus the
    # offset). The round base turns without sweeping new floor; the turn is skipped when
    # the tucked arms would touch the table during it.
    turn_on_arrival: bool = True
    # The arm that grasps: one of the robot's arms (the B21's: "right", "left"), or "either"
    # (on arrival, the first of the robot's arms for which a collision-free reach and arm path
    # are found).
    arm: str = "right"
    # Start pose of the base (x, y, theta) in the world.
    start: list[float] = dataclasses.field(default_factory=lambda: [0.0, -1.6, math.pi / 2])
    # The table's pose in the world.
    table: TablePose = dataclasses.field(default_factory=TablePose)
    # "kinematic" (geometric judge) or "physics" (contact simulation).
    judge: str = "kinematic"
    # Seed of every random choice of the trial.
    seed: int = 0
    # The robot: "" (the paper's B21), a built-in's name ("ridgeback_panda") or NAME@HASH, a
    # robot by the hash of its description and model files (Robot.spec_name; older specs named
    # a description file's absolute path). Left out of the id when "", so that the B21's ids
    # stay those stored before robots could be named.
    robot: str = ""
    # The task: "" (the paper's cup on its table, whose ids predate tasks: left out of the id),
    # a built-in's name ("bottle_counter") or NAME@HASH, a task file by its content
    # (:attr:`arplace_drake.task.Task.spec_name`). Cup positions are then the object's, in its
    # support frame S, and ``table`` is the furniture's pose.
    task: str = ""

    def validate(self) -> "TrialSpec":
        """Refuses specs that cannot describe a trial; returns self."""
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ConfigError(f"trial spec seed must be a non-negative integer, not {shown(self.seed)}")
        check_finite(self, "trial spec")
        for name, n in (("cup_mean", 2), ("cup_cov", 4), ("base_goal", 2), ("start", 3)):
            v = getattr(self, name)
            if len(v) != n or not all(math.isfinite(float(x)) for x in v):
                raise ConfigError(f"trial spec {name} must hold {n} finite numbers, not {shown(v)}")
        check_covariance(self.cup_cov, "trial spec cup_cov")
        if not isinstance(self.task, str) or not (
            self.task == "" or self.task in BUILTIN_TASKS[1:] or TASK_SPEC_NAME.fullmatch(self.task)
        ):
            raise ConfigError(
                f"trial spec task must be '' (the cup), a built-in task's name or NAME@HASH, not {shown(self.task)}"
            )
        task = load_task(self.task)
        task.check_on_surface(*self.cup_mean, "trial spec cup_mean")
        if self.cup_true:
            if len(self.cup_true) != 2:
                raise ConfigError(f"trial spec cup_true must be empty or (x, y), not {shown(self.cup_true)}")
            task.check_on_surface(*self.cup_true, "trial spec cup_true")
        for name in ("base_goal", "start"):
            p = getattr(self, name)
            if max(abs(p[0] - self.table.x), abs(p[1] - self.table.y)) > MAP_HALF_SIZE:
                raise ConfigError(
                    f"trial spec {name} ({p[0]:.3f}, {p[1]:.3f}) is off the map: it must lie "
                    f"within {MAP_HALF_SIZE} m of the table's centre"
                )
        if not is_name(self.arm):
            raise ConfigError(f"trial spec arm must name one of the robot's arms or be 'either', not {shown(self.arm)}")
        if not isinstance(self.robot, str) or self.robot == "b21":
            raise ConfigError(
                f"trial spec robot must be '' (the B21), a built-in's name or NAME@HASH, not {shown(self.robot)}"
            )
        if self.robot and self.robot not in BUILTIN and not SPEC_NAME.fullmatch(self.robot):
            # Specs stored before robots were named by content name a description's absolute path;
            # a spec may come from someone else's file, so the path is confined before anything reads it.
            if not self.robot.endswith((".yaml", ".yml")):
                raise ConfigError(
                    f"trial spec robot must be a built-in's name, NAME@HASH (a robot by its content) or a "
                    f"robot description's absolute path (.yaml), not {shown(self.robot)}"
                )
            try:
                check_trusted_path(self.robot, "trial spec robot")
            except ModelFileError as e:
                raise ConfigError(str(e)) from None
        if self.belief not in ("given", "localizer"):
            raise ConfigError(f"trial spec belief must be 'given' or 'localizer', not {shown(self.belief)}")
        if self.judge not in ("kinematic", "physics"):
            raise ConfigError(f"trial spec judge must be 'kinematic' or 'physics', not {shown(self.judge)}")
        return self

    def to_json(self) -> str:
        """Canonical JSON of the spec (sorted keys; no robot key for the B21), the basis of its id."""
        # dataclasses.asdict's deep copy took most of the time; the JSON is the same.
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["table"] = dataclasses.asdict(self.table)
        if not d["robot"]:
            del d["robot"]
        if not d["task"]:
            del d["task"]
        return json.dumps(d, sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str, what: str = "trial spec") -> "TrialSpec":
        """The spec of :meth:`to_json`; keys and value types are checked (ConfigError naming them)."""
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ConfigError(f"{what}: not JSON ({e.msg} at column {e.colno})") from None
        except RecursionError:
            raise ConfigError(f"{what}: its values are nested too deeply") from None
        check_types(cls, d, what)
        if "table" in d:
            d["table"] = TablePose(**d["table"])
        return cls(**d).validate()

    @property
    def trial_id(self) -> str:
        """A hash of the spec: equal specs have equal ids, so a trial is stored once."""
        return id_of_json(self.to_json())


def id_of_json(text: str) -> str:
    """The trial id of a spec's canonical JSON (:meth:`TrialSpec.to_json`)."""
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@dataclasses.dataclass
class TrialResult:
    """What a trial did and how it ended."""

    trial_id: str
    outcome: Outcome
    # The true cup and the estimate the reach used, (x, y) in S.
    cup_true: list[float]
    cup_estimate: list[float]
    # The base pose reached (x, y, theta) in W.
    base_pose: list[float]
    # Seconds spent planning (wall clock) and executing (simulated), per stage.
    timings: dict
    # The base path (N, 3) and arm path (M, 6), as lists.
    base_path: list = dataclasses.field(default_factory=list)
    arm_path: list = dataclasses.field(default_factory=list)
    # A human-readable detail of the outcome.
    detail: str = ""
    # The arm that reached ("" when none got as far as an arm path).
    arm: str = ""
    # The grasp reached: its number in the task's grasp set (Task.grasp_numbers: a side grasp's two
    # poses, x axis up and down, are one grasp); left out of to_dict when 0, so that results
    # stored before grasp sets read the same.
    grasp: int = 0

    @property
    def success(self) -> bool:
        """Did the grasp succeed?"""
        return self.outcome == Outcome.SUCCESS

    def to_dict(self) -> dict:
        """The result as JSON-able data (the store's ``result`` column)."""
        d = dataclasses.asdict(self)
        d["outcome"] = self.outcome.value
        if not d["grasp"]:
            del d["grasp"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrialResult":
        """The result of :meth:`to_dict`."""
        d = dict(d)
        d["outcome"] = Outcome(d["outcome"])
        return cls(**d)

    def same_outcome(self, other: "TrialResult") -> bool:
        """Equal in everything but the wall-clock timings."""
        a, b = self.to_dict(), other.to_dict()
        a.pop("timings"), b.pop("timings")
        return a == b


def specs_around(
    cup,
    offsets,
    seeds,
    *,
    cov: float = 0.0,
    judge: str = "kinematic",
    table: TablePose | None = None,
    arm: str = "right",
    robot: str = "",
    task: str = "",
) -> list[TrialSpec]:
    """Trial specs at offsets from a believed cup.

    Trial specs whose base goals are offsets (N, 2) from a believed cup (x, y) on the table
    top, with an isotropic belief variance cov (m^2), one seed per spec, the arm, the robot
    (a spec's ``robot`` field) and the task (its ``task``).
    """
    table = table or TablePose()
    X_WS = load_task(task).X_WS(table)
    o = (X_WS @ frames.pose(np.eye(3), [cup[0], cup[1], 0.0]))[:2, 3]
    R = X_WS[:2, :2]
    goals = o + np.asarray(offsets, float).reshape(-1, 2) @ R.T
    return [
        TrialSpec(
            cup_mean=[float(cup[0]), float(cup[1])],
            cup_cov=[cov, 0.0, 0.0, cov],
            base_goal=[float(g[0]), float(g[1])],
            judge=judge,
            table=table,
            arm=arm,
            seed=int(s),
            robot=robot,
            task=task,
        )
        for g, s in zip(goals, seeds, strict=True)
    ]


def draw_true_cup(spec: TrialSpec, rng: np.random.Generator) -> np.ndarray:
    """The true cup (object) position: given, or drawn from the belief and kept on the support surface."""
    if spec.cup_true:
        return np.asarray(spec.cup_true, float)
    mean, cov = np.asarray(spec.cup_mean, float), check_covariance(spec.cup_cov)
    task = load_task(spec.task)
    for _ in range(1000):
        xy = rng.multivariate_normal(mean, cov, method="eigh")
        if task.on_surface(xy)[0]:
            return xy
    raise ConfigError(f"the belief N({mean.tolist()}, {cov.tolist()}) puts the cup off the table in 1000 of 1000 draws")


def timed_out(spec: TrialSpec, seconds: float) -> TrialResult:
    """The result recorded for a trial stopped after ``seconds`` without a result."""
    cup_true = draw_true_cup(spec, np.random.default_rng(spec.seed))  # the trial's own first draw
    goal = frames.facing(spec.base_goal, frames.X_WO(spec.table, spec.cup_mean)[:2, 3], spec.heading_offset)
    return TrialResult(
        trial_id=spec.trial_id,
        outcome=Outcome.TIMEOUT,
        cup_true=cup_true.tolist(),
        cup_estimate=list(spec.cup_mean),
        base_pose=goal.tolist(),
        timings={"total_wall": float(seconds)},
        detail=f"no result within {seconds:g} s; the worker was stopped",
    )
