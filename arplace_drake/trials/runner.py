"""Running navigate-reach-grasp trials (§V): a spec in, success or a failure cause out.

:meth:`TrialRunner.run` is a pure function of the spec (which carries its seed). Its six
stages, each a method, in order:

1. :meth:`~TrialRunner.draw_cup`: the true cup, given or drawn from the belief with the seed
   (on the table top), and the belief at navigation time (given, or the localiser's after
   watching from the start pose);
2. :meth:`~TrialRunner.choose_goal`: the base goal faces the *believed* cup (plus an
   optional heading offset); a goal in collision is ``base_goal_in_collision``;
3. :meth:`~TrialRunner.navigate`: an OMPL SE(2) path with tucked arms (``no_base_path``),
   followed exactly;
4. :meth:`~TrialRunner.look_and_turn`: the head camera observes the true cup from close
   range and the Kalman filter tightens the belief; the base turns in place to face the
   estimate (``turn_on_arrival``), so what the arm meets depends on where the base stands,
   not on how wrong the belief was when it chose the goal;
5. :meth:`~TrialRunner.reach`: IK of the pre-grasp and grasp poses at the *estimated* cup
   (closed form for the PowerCube arm, numeric and warm-started along the approach for any
   other), in one IK solution family, collision free with the table (``unreachable``), and
   an OMPL joint-space path from the tuck configuration to the pre-grasp (``no_arm_path``);
6. :meth:`~TrialRunner.judge`: against the *true* cup, by the
   :class:`~arplace_drake.trials.judges.KinematicJudge` or the
   :class:`~arplace_drake.trials.physics.PhysicsJudge`.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.errors import ConfigError
from arplace_drake.localization import CameraConfig, estimate_on_arrival
from arplace_drake.robot import Robot, load_robot
from arplace_drake.scenario import ArplaceScenario
from arplace_drake.scene import SceneChecker
from arplace_drake.task import Task, load_task
from arplace_drake.trials.judges import KinematicJudge
from arplace_drake.trials.physics import PhysicsJudge
from arplace_drake.trials.planner import Failure, FetchPlanner, Reach
from arplace_drake.trials.spec import Outcome, TrialResult, TrialSpec, draw_true_cup


class _Stop(Exception):
    """A stage ended the trial with a failure."""

    def __init__(self, outcome: Outcome, detail: str, **fields):
        super().__init__(detail)
        self.outcome, self.detail, self.fields = outcome, detail, fields


@dataclasses.dataclass
class _Trial:
    """What the stages of one trial know so far."""

    spec: TrialSpec
    rng: np.random.Generator
    timings: dict
    result: dict  # fields of the TrialResult collected so far
    cup_true: np.ndarray = None
    belief_mean: np.ndarray = None
    belief_cov: np.ndarray = None
    goal: np.ndarray = None  # the base pose (x, y, theta) aimed at, then reached
    base_path: np.ndarray = None
    estimate: np.ndarray = None  # the cup position the reach aims at, after looking again


class TrialRunner:
    """Runs trials; builds its collision checker and planners once (per process).

    Args:
        camera: the cup detector used on arrival.
        table: the furniture's pose (a runner serves one).
        robot: the robot (anything :func:`arplace_drake.robot.load_robot` takes; None: the
            B21); a runner serves one robot, and a spec naming another is refused.
        task: the task (anything :func:`arplace_drake.task.load_task` takes; None: the cup);
            a runner serves one task, and a spec naming another is refused.

    Raises:
        ConfigError: the robot's hand cannot hold the task's object by any of its grasps.
    """

    def __init__(
        self,
        camera: CameraConfig | None = None,
        table: TablePose | None = None,
        robot: Robot | str | None = None,
        task: Task | str | None = None,
    ):
        self.camera = camera or CameraConfig()
        self.table = table or TablePose()
        self.robot = load_robot(robot)
        self.task = load_task(task)
        for arm in self.robot.arms.values():
            if not np.any(self.task.grip_half_width < arm.gripper.half_width()):
                raise ConfigError(
                    f"robot {self.robot.name}'s arm {arm.name} opens its pads {arm.gripper.half_width() * 100:.1f} cm "
                    f"from the TCP's axis; the {self.task.name} task's object is at least "
                    f"{self.task.grip_half_width.min() * 100:.1f} cm across the jaws by every grasp"
                )
        self.checker = SceneChecker(ArplaceScenario(table=self.table), self.robot, self.task)
        self.planner = FetchPlanner(self.robot, self.table, self.checker, self.task)
        self.kinematic_judge = KinematicJudge(self.checker, self.task)
        self._physics = None

    @property
    def physics(self) -> PhysicsJudge:
        """The contact-simulation judge, built on first use (it is a whole Drake diagram)."""
        if self._physics is None:
            self._physics = PhysicsJudge(self.table, robot=self.robot, task=self.task)
        return self._physics

    # -- the trial ----------------------------------------------------------------------

    def run(self, spec: TrialSpec) -> TrialResult:
        """Runs one trial (see the module docstring)."""
        spec.validate()
        if (spec.table.x, spec.table.y, spec.table.yaw) != (self.table.x, self.table.y, self.table.yaw):
            raise ConfigError("this runner was built for another table pose; make one per table")
        if (spec.robot or "b21") != self.robot.spec_name:
            raise ConfigError(
                f"this runner was built for robot {self.robot.spec_name}, not {spec.robot or 'b21'}; make one per robot"
            )
        if spec.task != self.task.spec_name:
            raise ConfigError(
                f"this runner was built for task {self.task.spec_name or 'cup'}, not {spec.task or 'cup'}; "
                "make one per task"
            )
        if spec.arm != "either":
            self.robot.arm(spec.arm)
        self.robot.check_start(spec.table, spec.start, "trial spec start", task=self.task)
        t0 = time.perf_counter()
        trial = _Trial(spec=spec, rng=np.random.default_rng(spec.seed), timings={}, result={})
        try:
            self.draw_cup(trial)
            self.choose_goal(trial)
            self.navigate(trial)
            self.look_and_turn(trial)
            reach = self.reach(trial)
            outcome, detail = self.judge(trial, reach)
            fields = dict(base_path=trial.base_path.tolist(), arm_path=reach.path.tolist())
        except _Stop as stop:
            outcome, detail, fields = stop.outcome, stop.detail, stop.fields
        trial.timings["total_wall"] = time.perf_counter() - t0
        return TrialResult(
            trial_id=spec.trial_id, outcome=outcome, detail=detail, timings=trial.timings, **trial.result, **fields
        )

    def draw_cup(self, trial: _Trial) -> None:
        """Stage 1: the true cup and the belief the goal is chosen from."""
        spec = trial.spec
        trial.cup_true = draw_true_cup(spec, trial.rng)
        trial.belief_mean, trial.belief_cov = np.asarray(spec.cup_mean, float), np.reshape(spec.cup_cov, (2, 2))
        if spec.belief == "localizer":
            trial.belief_mean, trial.belief_cov = estimate_on_arrival(
                trial.belief_mean,
                trial.belief_cov,
                trial.cup_true,
                self.camera_distance(spec.start, spec.table, trial.cup_true),
                self.camera,
                trial.rng,
            )
        trial.result.update(cup_true=trial.cup_true.tolist(), cup_estimate=trial.belief_mean.tolist())

    def choose_goal(self, trial: _Trial) -> None:
        """Stage 2: the base goal, facing the believed cup, must be clear of the table."""
        spec = trial.spec
        trial.goal = self.planner.goal_pose(spec.base_goal, trial.belief_mean, spec.heading_offset)
        trial.result["base_pose"] = trial.goal.tolist()
        # The true cup is on the table; the base cannot reach it.
        failure = self.planner.check_goal(trial.goal, trial.cup_true)
        if failure is not None:
            raise _Stop(failure.outcome, failure.detail)

    def navigate(self, trial: _Trial) -> None:
        """Stage 3: an OMPL path from the start to the goal, followed exactly."""
        t = time.perf_counter()
        base_path = self.planner.plan_base(trial.spec.start, trial.goal, seed=trial.spec.seed)
        trial.timings["base_plan_wall"] = time.perf_counter() - t
        if isinstance(base_path, Failure):
            raise _Stop(base_path.outcome, base_path.detail)
        trial.timings["base_exec_sim"] = (
            float(np.sum(np.linalg.norm(np.diff(base_path[:, :2], axis=0), axis=1))) / self.robot.description.base.speed
        )
        trial.base_path, trial.goal = base_path, base_path[-1]
        trial.result["base_pose"] = trial.goal.tolist()

    def look_and_turn(self, trial: _Trial) -> None:
        """Stage 4: look at the cup from close range, then turn in place to face the estimate."""
        spec, goal = trial.spec, trial.goal
        trial.estimate, _ = estimate_on_arrival(
            trial.belief_mean,
            trial.belief_cov,
            trial.cup_true,
            self.camera_distance(goal, spec.table, trial.cup_true),
            self.camera,
            trial.rng,
        )
        trial.result["cup_estimate"] = trial.estimate.tolist()
        if not spec.turn_on_arrival:
            return
        turned = self.planner.turn_to_face(goal, trial.estimate, spec.heading_offset)
        if turned is not None:
            trial.base_path = np.vstack([trial.base_path, turned])
            trial.goal = turned
            trial.result["base_pose"] = turned.tolist()

    def reach(self, trial: _Trial) -> Reach:
        """Stage 5: IK at the estimated cup and an arm path to the pre-grasp (:meth:`FetchPlanner.plan_reach`).

        With ``arm: either``, the robot's arms are tried in its description's order (the B21:
        right, then left).
        """
        spec = trial.spec
        arms = self.robot.arm_names() if spec.arm == "either" else (spec.arm,)
        reached = self.planner.plan_reach(trial.goal, trial.estimate, arms, spec.seed, trial.timings)
        if isinstance(reached, Failure):
            raise _Stop(reached.outcome, reached.detail, base_path=trial.base_path.tolist())
        trial.result["arm"] = reached.arm
        number = int(self.task.grasp_numbers[reached.grasp])
        if number:
            trial.result["grasp"] = number
        return reached

    def judge(self, trial: _Trial, reach: Reach):
        """Stage 6: the spec's judge decides against the true cup; returns (Outcome, detail)."""
        judge = self.physics if trial.spec.judge == "physics" else self.kinematic_judge
        t = time.perf_counter()
        outcome, detail = judge.judge(
            trial.base_path,
            reach.arm,
            reach.path,
            reach.i_pregrasp,
            trial.cup_true,
            trial.spec.table,
            grasp=reach.grasp,
        )
        trial.timings["judge_wall"] = time.perf_counter() - t
        return outcome, detail

    # -- helpers ------------------------------------------------------------------------

    def camera_distance(self, base, table: TablePose, cup_xy) -> float:
        """Distance from the robot's camera (at base pose (x, y, theta)) to the cup's centre."""
        p_camera = frames.point_in_world(base, self.robot.camera_in_base)
        p_cup = self.task.X_WO(table, cup_xy)[:3, 3] + [0.0, 0.0, self.task.object_height / 2]
        return float(np.linalg.norm(p_cup - p_camera))


_RUNNER: dict = {}


def run_trial(spec: TrialSpec) -> TrialResult:
    """Runs a trial with this process's runner (built on first use for the spec's table, robot and task)."""
    spec.validate()  # before its robot is loaded: the spec may be someone else's
    key = (spec.table.x, spec.table.y, spec.table.yaw, spec.robot or "b21", spec.task)
    if key not in _RUNNER:
        _RUNNER.clear()
        _RUNNER[key] = TrialRunner(table=spec.table, robot=spec.robot or None, task=spec.task)
    return _RUNNER[key].run(spec)
