"""Judges of a trial's manipulation: given what the robot executes, did the grasp succeed?

Both judges take the same arguments: the base path the robot drove (its last pose is where
it stands), the arm that reaches, that arm's joint path (tuck, pre-grasp, the straight
approach, the grasp), the index of the pre-grasp in it, the *true* cup (the task's object)
position on its support surface, the furniture's pose and the grasp reached (its index in the
task's grasp set). :class:`KinematicJudge` decides geometrically (fast);
:class:`arplace_drake.trials.physics.PhysicsJudge` by contact simulation.
"""

from __future__ import annotations

import math

import numpy as np

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.scene import SceneChecker
from arplace_drake.task import Task
from arplace_drake.trials.spec import Outcome


class KinematicJudge:
    """Geometric judge: no contact on the way, and a pinch that holds the true cup.

    The arm path is swept against the scene with the cup at its true position; a contact
    with the table or the robot is ``collision_during_execution``, one with the cup on the
    way to the pre-grasp knocks it over, one on the approach pushes it away. At the grasp the
    true object's grasp point must lie between the jaws (each pad ``gripper.half_width()`` from
    the TCP's axis) with the object's extent across them (``task.grip_half_width``: the cup's
    radius), within the pads' reach along the approach (``pad_half_length`` about
    ``pad_center``, the object's extent ``task.grip_half_depth``), and the pinch within the
    friction cone (``gripper.friction``); when the TCP's x axis is horizontal (a grasp from
    above), the jaws must also close across the object's middle, within the same cone. The
    gripper is the arm's, from the robot's description; the friction rule is a round object's.

    Args:
        checker: collision checks of the scene (the object sliding on its surface) and its robot.
        task: the task (its grasp set and the object's extents).
    """

    def __init__(self, checker: SceneChecker, task: Task):
        self.checker, self.task = checker, task

    def judge(self, base_path, arm: str, arm_path, i_pregrasp: int, cup_xy, table: TablePose, grasp: int = 0):
        """Returns (Outcome, detail) of executing arm_path from the last pose of base_path."""
        base = np.asarray(base_path, float)[-1]
        check, task = self.checker, self.task
        # Where is the true object's grasp point in the TCP frame at the grasp pose?
        limb = check.robot.arms[arm]
        gripper = limb.gripper
        X_WT = frames.X_WB(base) @ limb.X_BA @ limb.fk(arm_path[-1])
        X_WO = task.X_WO(table, cup_xy)
        X_OT = task.X_OT[grasp]
        c_T = np.linalg.inv(X_WT) @ (X_WO @ X_OT[:, 3])
        lateral, depth = abs(c_T[1]), abs(c_T[2] - gripper.pad_center)
        radius, reach = task.grip_half_width[grasp], task.grip_half_depth[grasp]
        cone = math.sin(math.atan(gripper.friction))
        qs = [check.q(base, arm, qa, cup_xy=cup_xy) for qa in arm_path]
        for i, (a, b) in enumerate(zip(qs, qs[1:])):
            if not check.edge_free(a, b):
                # Did the arm hit the cup, or something else?
                a0, b0 = check.without_cup(a), check.without_cup(b)
                if not check.edge_free(a0, b0):
                    return (
                        Outcome.COLLISION,
                        f"the arm hit {task.obstacle_words.replace(' or an obstacle', ', an obstacle')} or the robot",
                    )
                if i < i_pregrasp:
                    return Outcome.CUP_KNOCKED_OVER, "the arm hit the cup on its way to the pre-grasp"
                # On the slow straight approach a jaw or the palm pushes the cup away (the
                # contact simulation agrees: it slides rather than tips).
                return Outcome.GRASP_MISSED, "a jaw or the palm pushed the cup away on the approach"
        # The pinch.
        if lateral + radius > gripper.half_width():
            return Outcome.GRASP_MISSED, f"the cup is {lateral * 100:.1f} cm off the jaws' centre"
        beyond = depth - gripper.pad_half_length  # how far the cup's axis lies beyond a pad's end
        if beyond >= reach:
            return Outcome.GRASP_MISSED, f"the jaws close {depth * 100:.1f} cm from the cup's axis"
        if beyond > reach * cone:
            return Outcome.CUP_DROPPED, "the pads pinch the cup outside the friction cone"
        if abs(X_OT[2, 0]) < 0.5:  # the TCP's x axis is horizontal: the jaws may close off the object's middle
            off = abs(c_T[0])
            if off >= radius:
                return Outcome.GRASP_MISSED, f"the jaws close {off * 100:.1f} cm beside the object's axis"
            if off > radius * cone:
                return Outcome.CUP_DROPPED, "the jaws pinch the object off its middle, outside the friction cone"
        return Outcome.SUCCESS, (
            f"kinematic check passed: a collision-free path, the cup's axis "
            f"{lateral * 100:.1f} cm off the jaws' centre and within the pads, the pinch "
            f"inside the friction cone (no contact simulated)"
        )
