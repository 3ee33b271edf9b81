"""The decisions of a fetch, in one place: the trial runner and the episode supervisor both compose it.

:class:`FetchPlanner` holds a robot's collision checker of one table's scene and decides, for
either the imperative trial runner (:class:`arplace_drake.trials.TrialRunner`) or the closed-loop
episode (:class:`arplace_drake.systems.episode.EpisodeSupervisor`):

* :meth:`~FetchPlanner.goal_pose`: the base pose at a goal, facing the believed cup;
* :meth:`~FetchPlanner.check_goal`: is that pose clear of the table (with the cup where it is)?
* :meth:`~FetchPlanner.plan_base`: an OMPL SE(2) path there with tucked arms;
* :meth:`~FetchPlanner.turn_to_face`: the turn in place to face a new estimate, if it is free;
* :meth:`~FetchPlanner.plan_reach`: IK at the estimated cup and an OMPL arm path to the
  pre-grasp, for the first arm that has both.

Each returns its answer or a :class:`Failure` (an :class:`~arplace_drake.trials.spec.Outcome` and
a detail); nothing here raises for a failed plan.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.planning import ArmPlanner, BasePlanner
from arplace_drake.robot import Robot
from arplace_drake.scene import SceneChecker
from arplace_drake.task import Task
from arplace_drake.trials.spec import MAP_HALF_SIZE, Outcome


@dataclasses.dataclass(frozen=True)
class Failure:
    """Why a plan failed: the trial's outcome and a sentence."""

    outcome: Outcome
    detail: str


@dataclasses.dataclass(frozen=True)
class Reach:
    """A planned reach: the arm, its joint path from the tuck to the grasp, the pre-grasp's index, the grasp's."""

    arm: str
    path: np.ndarray
    i_pregrasp: int
    # The grasp reached: its index in the task's grasp set.
    grasp: int = 0


class FetchPlanner:
    """Goal, base path, turn and reach of one robot at one piece of furniture (see the module docstring).

    Args:
        robot: the robot.
        table: the furniture's pose.
        checker: collision checks of the robot in the task's scene.
        task: the task (its grasp set and support frame).
    """

    def __init__(self, robot: Robot, table: TablePose, checker: SceneChecker, task: Task):
        self.robot, self.table, self.checker, self.task = robot, table, checker, task

    def goal_pose(self, base_goal, belief, heading_offset: float = 0.0) -> np.ndarray:
        """The base pose (x, y, theta) in W at ``base_goal`` (x, y in W) facing the believed cup (x, y in S)."""
        return frames.facing(base_goal, self.task.X_WO(self.table, belief)[:2, 3], heading_offset)

    def check_goal(self, goal, cup_xy) -> Failure | None:
        """A failure when the base (or its tucked arms) at ``goal`` overlaps the table, the cup at ``cup_xy`` (S)."""
        if not self.checker.free(self.checker.q(goal, cup_xy=cup_xy)):
            return Failure(
                Outcome.BASE_GOAL_IN_COLLISION,
                f"the base or tucked arms overlap {self.task.obstacle_words} at the goal",
            )
        return None

    def plan_base(self, start, goal, seed: int) -> np.ndarray | Failure:
        """An OMPL path (n, 3) from ``start`` to ``goal`` with tucked arms, or a failure."""
        check, t = self.checker, self.table
        bounds = ((t.x - MAP_HALF_SIZE, t.y - MAP_HALF_SIZE), (t.x + MAP_HALF_SIZE, t.y + MAP_HALF_SIZE))
        planner = BasePlanner(
            lambda x, y, th: check.free(check.q((x, y, th))),
            lambda a, b: check.edge_free(check.q(a), check.q(b)),
            bounds,
        )
        path = planner.plan(start, goal, seed=seed)
        return Failure(Outcome.NO_BASE_PATH, "OMPL found no collision-free base path") if path is None else path

    def turn_to_face(self, goal, estimate, heading_offset: float = 0.0) -> np.ndarray | None:
        """The pose at ``goal`` turned in place to face the estimated cup (S), or None (no turn, or not free).

        The turn is the short way round from ``goal``'s heading, and it is skipped when it is
        nil or when the tucked arms would touch the table during it.
        """
        turned = self.goal_pose(goal[:2], estimate, heading_offset)
        turned[2] = goal[2] + math.remainder(turned[2] - goal[2], 2 * math.pi)
        if abs(turned[2] - goal[2]) > 1e-9 and self.checker.edge_free(self.checker.q(goal), self.checker.q(turned)):
            return turned
        return None

    def plan_reach(self, goal, estimate, arms, seed: int, timings: dict | None = None) -> Reach | Failure:
        """IK at the estimated cup and an arm path to the pre-grasp, for the first arm that has both.

        Args:
            goal: the base pose (x, y, theta) the arm reaches from.
            estimate: the cup (x, y) in the table-top frame the reach aims at.
            arms: the arms to try, in order.
            seed: the OMPL arm planner's seed.
            timings: where to add ``ik_wall``, ``arm_plan_wall`` and ``arm_exec_sim`` (None: nowhere).

        Returns:
            The reach, or the last failure (``unreachable``, ``no_arm_path``).
        """
        timings = {} if timings is None else timings
        X_WO_est = self.task.X_WO(self.table, estimate)
        failure = None
        for arm in arms:
            t = time.perf_counter()
            plan = self.solve_reach(goal, arm, X_WO_est, estimate)
            timings["ik_wall"] = timings.get("ik_wall", 0.0) + time.perf_counter() - t
            if plan is None:
                failure = failure or Failure(
                    Outcome.UNREACHABLE, "no collision-free IK solution for pre-grasp, approach and grasp"
                )
                continue
            q_pre, approach, grasp = plan
            t = time.perf_counter()
            arm_path = self.arm_planner(goal, arm, estimate).plan(self.robot.arms[arm].tuck, q_pre, seed=seed)
            timings["arm_plan_wall"] = timings.get("arm_plan_wall", 0.0) + time.perf_counter() - t
            if arm_path is not None:
                break
            failure = Failure(Outcome.NO_ARM_PATH, "OMPL found no collision-free arm path to the pre-grasp")
        else:
            return failure
        full_arm = np.concatenate([arm_path, approach[1:]])
        timings["arm_exec_sim"] = (
            float(np.sum(np.abs(np.diff(full_arm, axis=0)).max(axis=1))) / self.robot.arms[arm].speed
        )
        return Reach(arm, full_arm, len(arm_path) - 1, grasp)

    def arm_planner(self, base, arm: str, cup_xy) -> ArmPlanner:
        """Joint-space planner of one arm avoiding the table and the cup where it is believed."""
        check, limits = self.checker, self.robot.arms[arm]
        return ArmPlanner(
            lambda qa: check.free(check.q(base, arm, qa, cup_xy)),
            lambda a, b: check.edge_free(check.q(base, arm, a, cup_xy), check.q(base, arm, b, cup_xy)),
            limits.lower,
            limits.upper,
        )

    def solve_reach(self, base, arm: str, X_WO: np.ndarray, cup_xy, n_approach: int = 6):
        """Pre-grasp joint angles, the approach (n_approach, dof) to the grasp and the grasp's index, or None.

        IK over the task's grasp set: for each grasp, the approach is a straight line of the TCP
        from its pre-grasp to its grasp pose, solved at n_approach points in one IK solution
        family (:meth:`Arm.approach_paths`: the closed form's branches, or numeric solutions
        continued along the line); the solution whose pre-grasp is nearest the tuck
        configuration in joint space, among those collision free with the scene and with the
        object at cup_xy (where it is believed to be), wins (ties: the grasp listed first).
        """
        check, limb = self.checker, self.robot.arms[arm]
        X_AW = np.linalg.inv(frames.X_WB(base) @ limb.X_BA)
        s = np.linspace(0.0, 1.0, n_approach)
        candidates = []
        for g, (X_OT, standoff) in enumerate(zip(self.task.X_OT, self.task.standoffs)):
            X_AT = X_AW @ X_WO @ X_OT
            poses = np.repeat(X_AT[None], n_approach, axis=0)
            poses[:, :3, 3] -= ((1.0 - s) * standoff)[:, None] * X_AT[:3, 2]
            candidates += [(*c, g) for c in limb.approach_paths(poses)]
        for _, _, path, g in sorted(candidates, key=lambda c: (c[0], c[1])):
            qs = [check.q(base, arm, qa, cup_xy) for qa in path]
            if all(check.free(qq) for qq in qs) and all(check.edge_free(a, b) for a, b in zip(qs, qs[1:])):
                return path[0], path, g
        return None
