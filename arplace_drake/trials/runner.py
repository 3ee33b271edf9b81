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
import math
import time

import numpy as np

from arplace_drake import frames
from arplace_drake.config import CUP_HEIGHT, ConfigError, Scenario, TablePose
from arplace_drake.grasp import SideGrasp
from arplace_drake.localization import CameraConfig, estimate_on_arrival
from arplace_drake.planning import ArmPlanner, BasePlanner
from arplace_drake.robot import Robot, load_robot
from arplace_drake.scene import SceneChecker
from arplace_drake.trials.judges import KinematicJudge
from arplace_drake.trials.physics import PhysicsJudge
from arplace_drake.trials.spec import MAP_HALF_SIZE, Outcome, TrialResult, TrialSpec, draw_true_cup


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
    result: dict                       # fields of the TrialResult collected so far
    cup_true: np.ndarray = None
    belief_mean: np.ndarray = None
    belief_cov: np.ndarray = None
    goal: np.ndarray = None            # the base pose (x, y, theta) aimed at, then reached
    base_path: np.ndarray = None
    estimate: np.ndarray = None        # the cup position the reach aims at, after looking again


class TrialRunner:
    """Runs trials; builds its collision checker and planners once (per process).

    Args:
        camera: the cup detector used on arrival.
        grasp: the grasp.
        table: the table's pose (a runner serves one table).
        robot: the robot (anything :func:`arplace_drake.robot.load_robot` takes; None: the
            B21); a runner serves one robot, and a spec naming another is refused.
    """

    def __init__(self, camera: CameraConfig | None = None, grasp: SideGrasp | None = None,
                 table: TablePose | None = None, robot: Robot | str | None = None):
        self.camera = camera or CameraConfig()
        self.grasp = grasp or SideGrasp()
        self.table = table or TablePose()
        self.robot = load_robot(robot)
        self.checker = SceneChecker(Scenario(table=self.table), self.robot)
        self.kinematic_judge = KinematicJudge(self.checker, self.grasp)
        self._physics = None

    @property
    def physics(self) -> PhysicsJudge:
        """The contact-simulation judge, built on first use (it is a whole Drake diagram)."""
        if self._physics is None:
            self._physics = PhysicsJudge(self.table, robot=self.robot)
        return self._physics

    # -- the trial ----------------------------------------------------------------------

    def run(self, spec: TrialSpec) -> TrialResult:
        """Runs one trial (see the module docstring)."""
        spec.validate()
        if (spec.table.x, spec.table.y, spec.table.yaw) != (self.table.x, self.table.y, self.table.yaw):
            raise ConfigError("this runner was built for another table pose; make one per table")
        if (spec.robot or "b21") != self.robot.spec_name:
            raise ConfigError(f"this runner was built for robot {self.robot.spec_name}, not {spec.robot or 'b21'}; "
                              f"make one per robot")
        if spec.arm != "either":
            self.robot.arm(spec.arm)
        self.robot.check_start(spec.table, spec.start, "trial spec start")
        t0 = time.perf_counter()
        trial = _Trial(spec=spec, rng=np.random.default_rng(spec.seed), timings={}, result={})
        try:
            self.draw_cup(trial)
            self.choose_goal(trial)
            self.navigate(trial)
            self.look_and_turn(trial)
            arm, arm_path, i_pregrasp = self.reach(trial)
            outcome, detail = self.judge(trial, arm, arm_path, i_pregrasp)
            fields = dict(base_path=trial.base_path.tolist(), arm_path=arm_path.tolist())
        except _Stop as stop:
            outcome, detail, fields = stop.outcome, stop.detail, stop.fields
        trial.timings["total_wall"] = time.perf_counter() - t0
        return TrialResult(trial_id=spec.trial_id, outcome=outcome, detail=detail, timings=trial.timings,
                           **trial.result, **fields)

    def draw_cup(self, trial: _Trial) -> None:
        """Stage 1: the true cup and the belief the goal is chosen from."""
        spec = trial.spec
        trial.cup_true = draw_true_cup(spec, trial.rng)
        trial.belief_mean, trial.belief_cov = np.asarray(spec.cup_mean, float), np.reshape(spec.cup_cov, (2, 2))
        if spec.belief == "localizer":
            trial.belief_mean, trial.belief_cov = estimate_on_arrival(
                trial.belief_mean, trial.belief_cov, trial.cup_true,
                self.camera_distance(spec.start, spec.table, trial.cup_true), self.camera, trial.rng)
        trial.result.update(cup_true=trial.cup_true.tolist(), cup_estimate=trial.belief_mean.tolist())

    def choose_goal(self, trial: _Trial) -> None:
        """Stage 2: the base goal, facing the believed cup, must be clear of the table."""
        spec = trial.spec
        trial.goal = frames.facing(spec.base_goal, frames.X_WO(spec.table, trial.belief_mean)[:2, 3],
                                   spec.heading_offset)
        trial.result["base_pose"] = trial.goal.tolist()
        # The true cup is on the table; the base cannot reach it.
        if not self.checker.free(self.checker.q(trial.goal, cup_xy=trial.cup_true)):
            raise _Stop(Outcome.BASE_GOAL_IN_COLLISION, "the base or tucked arms overlap the table at the goal")

    def navigate(self, trial: _Trial) -> None:
        """Stage 3: an OMPL path from the start to the goal, followed exactly."""
        t = time.perf_counter()
        base_path = self.base_planner.plan(trial.spec.start, trial.goal, seed=trial.spec.seed)
        trial.timings["base_plan_wall"] = time.perf_counter() - t
        if base_path is None:
            raise _Stop(Outcome.NO_BASE_PATH, "OMPL found no collision-free base path")
        trial.timings["base_exec_sim"] = float(
            np.sum(np.linalg.norm(np.diff(base_path[:, :2], axis=0), axis=1))) / self.robot.description.base.speed
        trial.base_path, trial.goal = base_path, base_path[-1]
        trial.result["base_pose"] = trial.goal.tolist()

    def look_and_turn(self, trial: _Trial) -> None:
        """Stage 4: look at the cup from close range, then turn in place to face the estimate."""
        spec, goal = trial.spec, trial.goal
        trial.estimate, _ = estimate_on_arrival(
            trial.belief_mean, trial.belief_cov, trial.cup_true,
            self.camera_distance(goal, spec.table, trial.cup_true), self.camera, trial.rng)
        trial.result["cup_estimate"] = trial.estimate.tolist()
        if not spec.turn_on_arrival:
            return
        turned = frames.facing(goal[:2], frames.X_WO(spec.table, trial.estimate)[:2, 3], spec.heading_offset)
        turned[2] = goal[2] + math.remainder(turned[2] - goal[2], 2 * math.pi)
        if abs(turned[2] - goal[2]) > 1e-9 and self.checker.edge_free(self.checker.q(goal), self.checker.q(turned)):
            trial.base_path = np.vstack([trial.base_path, turned])
            trial.goal = turned
            trial.result["base_pose"] = turned.tolist()

    def reach(self, trial: _Trial) -> tuple[str, np.ndarray, int]:
        """Stage 5: IK at the estimated cup and an arm path to the pre-grasp.

        With ``arm: either``, the robot's arms are tried in its description's order (the B21:
        right, then left).

        Returns:
            (the arm, its whole joint path from the tuck to the grasp, the pre-grasp's index).
        """
        spec = trial.spec
        arms = self.robot.arm_names() if spec.arm == "either" else (spec.arm,)
        reached = self.plan_arm(trial.goal, trial.estimate, arms, spec.seed, trial.timings)
        if isinstance(reached[0], Outcome):
            raise _Stop(*reached, base_path=trial.base_path.tolist())
        trial.result["arm"] = reached[0]
        return reached

    def plan_arm(self, goal, estimate, arms, seed: int, timings: dict | None = None):
        """IK at the estimated cup and an arm path to the pre-grasp, for the first arm that has both.

        Args:
            goal: the base pose (x, y, theta) the arm reaches from.
            estimate: the cup (x, y) in the table-top frame the reach aims at.
            arms: the arms to try, in order.
            seed: the OMPL arm planner's seed.
            timings: where to add ``ik_wall``, ``arm_plan_wall`` and ``arm_exec_sim`` (None: nowhere).

        Returns:
            (the arm, its whole joint path from the tuck to the grasp, the pre-grasp's index),
            or (Outcome, detail) of the last failure (``unreachable``, ``no_arm_path``).
        """
        timings = {} if timings is None else timings
        X_WO_est = frames.X_WO(self.table, estimate)
        failure = None
        for arm in arms:
            t = time.perf_counter()
            plan = self.plan_reach(goal, arm, X_WO_est, estimate)
            timings["ik_wall"] = timings.get("ik_wall", 0.0) + time.perf_counter() - t
            if plan is None:
                failure = failure or (Outcome.UNREACHABLE, "no collision-free IK solution for pre-grasp, "
                                                           "approach and grasp")
                continue
            q_pre, approach = plan
            t = time.perf_counter()
            arm_path = self.arm_planner(goal, arm, estimate).plan(self.robot.arms[arm].tuck, q_pre, seed=seed)
            timings["arm_plan_wall"] = timings.get("arm_plan_wall", 0.0) + time.perf_counter() - t
            if arm_path is not None:
                break
            failure = (Outcome.NO_ARM_PATH, "OMPL found no collision-free arm path to the pre-grasp")
        else:
            return failure
        full_arm = np.concatenate([arm_path, approach[1:]])
        timings["arm_exec_sim"] = float(np.sum(np.abs(np.diff(full_arm, axis=0)).max(axis=1))) / \
            self.robot.arms[arm].speed
        return arm, full_arm, len(arm_path) - 1

    def judge(self, trial: _Trial, arm: str, arm_path: np.ndarray, i_pregrasp: int):
        """Stage 6: the spec's judge decides against the true cup; returns (Outcome, detail)."""
        judge = self.physics if trial.spec.judge == "physics" else self.kinematic_judge
        t = time.perf_counter()
        outcome, detail = judge.judge(trial.base_path, arm, arm_path, i_pregrasp, trial.cup_true, trial.spec.table)
        trial.timings["judge_wall"] = time.perf_counter() - t
        return outcome, detail

    # -- helpers ------------------------------------------------------------------------

    def camera_distance(self, base, table: TablePose, cup_xy) -> float:
        """Distance from the robot's camera (at base pose (x, y, theta)) to the cup's centre."""
        p_camera = frames.point_in_world(base, self.robot.camera_in_base)
        p_cup = frames.X_WO(table, cup_xy)[:3, 3] + [0.0, 0.0, CUP_HEIGHT / 2]
        return float(np.linalg.norm(p_cup - p_camera))

    @property
    def base_planner(self) -> BasePlanner:
        """SE(2) planner of the base with tucked arms (the cup on the table cannot be hit)."""
        t, check = self.table, self.checker
        bounds = ((t.x - MAP_HALF_SIZE, t.y - MAP_HALF_SIZE), (t.x + MAP_HALF_SIZE, t.y + MAP_HALF_SIZE))
        return BasePlanner(lambda x, y, th: check.free(check.q((x, y, th))),
                           lambda a, b: check.edge_free(check.q(a), check.q(b)), bounds)

    def arm_planner(self, base, arm: str, cup_xy) -> ArmPlanner:
        """Joint-space planner of one arm avoiding the table and the cup where it is believed."""
        check, limits = self.checker, self.robot.arms[arm]
        return ArmPlanner(
            lambda qa: check.free(check.q(base, arm, qa, cup_xy)),
            lambda a, b: check.edge_free(check.q(base, arm, a, cup_xy), check.q(base, arm, b, cup_xy)),
            limits.lower, limits.upper)

    def plan_reach(self, base, arm: str, X_WO: np.ndarray, cup_xy, n_approach: int = 6):
        """Pre-grasp joint angles and the approach (n_approach, dof) to the grasp, or None.

        The approach is a straight line of the TCP from the pre-grasp to the grasp pose,
        solved at n_approach points in one IK solution family (:meth:`Arm.approach_paths`:
        the closed form's branches, or numeric solutions continued along the line); the
        solution whose pre-grasp is nearest the tuck configuration in joint space, among those
        collision free with the table and with the cup at cup_xy (where it is believed to be),
        wins.
        """
        check, limb = self.checker, self.robot.arms[arm]
        X_AW = np.linalg.inv(frames.X_WB(base) @ limb.X_BA)
        s = np.linspace(0.0, 1.0, n_approach)
        candidates = []
        for X_OT in self.grasp.X_OT():
            X_AT = X_AW @ X_WO @ X_OT
            poses = np.repeat(X_AT[None], n_approach, axis=0)
            poses[:, :3, 3] -= ((1.0 - s) * self.grasp.standoff)[:, None] * X_AT[:3, 2]
            candidates += limb.approach_paths(poses)
        for _, _, path in sorted(candidates, key=lambda c: (c[0], c[1])):
            qs = [check.q(base, arm, qa, cup_xy) for qa in path]
            if all(check.free(qq) for qq in qs) and all(check.edge_free(a, b) for a, b in zip(qs, qs[1:])):
                return path[0], path
        return None


_RUNNER: dict = {}


def run_trial(spec: TrialSpec) -> TrialResult:
    """Runs a trial with this process's runner (built on first use for the spec's table and robot)."""
    spec.validate()                         # before its robot is loaded: the spec may be someone else's
    key = (spec.table.x, spec.table.y, spec.table.yaw, spec.robot or "b21")
    if key not in _RUNNER:
        _RUNNER.clear()
        _RUNNER[key] = TrialRunner(table=spec.table, robot=spec.robot or None)
    return _RUNNER[key].run(spec)
