"""Judges of a trial's manipulation: given what the robot executes, did the grasp succeed?

Both judges take the same arguments: the base path the robot drove (its last pose is where
it stands), the arm that reaches, that arm's joint path (tuck, pre-grasp, the straight
approach, the grasp), the index of the pre-grasp in it, the *true* cup position on the table
top and the table's pose. :class:`KinematicJudge` decides geometrically (fast);
:class:`arplace_drake.trials.physics.PhysicsJudge` by contact simulation.
"""

from __future__ import annotations

import math

import numpy as np

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.grasp import SideGrasp
from arplace_drake.scene import SceneChecker
from arplace_drake.table import CUP_RADIUS
from arplace_drake.trials.spec import Outcome


class KinematicJudge:
    """Geometric judge: no contact on the way, and a pinch that holds the true cup.

    The arm path is swept against the scene with the cup at its true position; a contact
    with the table or the robot is ``collision_during_execution``, one with the cup on the
    way to the pre-grasp knocks it over, one on the approach pushes it away. At the grasp the
    cup's axis must lie between the jaws (each pad ``gripper.half_width()`` from the TCP's axis) and within the pads'
    reach along the approach (``pad_half_length`` about ``pad_center``), and the pinch within
    the friction cone (``gripper.friction``); the gripper is the arm's, from the robot's
    description.

    Args:
        checker: collision checks of the scene (the cup sliding on the table) and its robot.
        grasp: the grasp (its height above the cup's bottom).
    """

    def __init__(self, checker: SceneChecker, grasp: SideGrasp):
        self.checker, self.grasp = checker, grasp

    def judge(self, base_path, arm: str, arm_path, i_pregrasp: int, cup_xy, table: TablePose):
        """Returns (Outcome, detail) of executing arm_path from the last pose of base_path."""
        base = np.asarray(base_path, float)[-1]
        check = self.checker
        # Where is the true cup's axis in the TCP frame at the grasp pose?
        limb = check.robot.arms[arm]
        gripper = limb.gripper
        X_WT = frames.X_WB(base) @ limb.X_BA @ limb.fk(arm_path[-1])
        X_WO = frames.X_WO(table, cup_xy)
        c_T = np.linalg.inv(X_WT) @ np.append(X_WO[:3, 3] + [0.0, 0.0, self.grasp.height], 1.0)
        lateral, depth = abs(c_T[1]), abs(c_T[2] - gripper.pad_center)
        qs = [check.q(base, arm, qa, cup_xy=cup_xy) for qa in arm_path]
        for i, (a, b) in enumerate(zip(qs, qs[1:])):
            if not check.edge_free(a, b):
                # Did the arm hit the cup, or something else?
                a0, b0 = check.q(base, arm, check.arm_of(a, arm)), check.q(base, arm, check.arm_of(b, arm))
                if not check.edge_free(a0, b0):
                    return Outcome.COLLISION, "the arm hit the table or the robot"
                if i < i_pregrasp:
                    return Outcome.CUP_KNOCKED_OVER, "the arm hit the cup on its way to the pre-grasp"
                # On the slow straight approach a jaw or the palm pushes the cup away (the
                # contact simulation agrees: it slides rather than tips).
                return Outcome.GRASP_MISSED, "a jaw or the palm pushed the cup away on the approach"
        # The pinch.
        if lateral + CUP_RADIUS > gripper.half_width():
            return Outcome.GRASP_MISSED, f"the cup is {lateral * 100:.1f} cm off the jaws' centre"
        beyond = depth - gripper.pad_half_length  # how far the cup's axis lies beyond a pad's end
        if beyond >= CUP_RADIUS:
            return Outcome.GRASP_MISSED, f"the jaws close {depth * 100:.1f} cm from the cup's axis"
        if beyond > CUP_RADIUS * math.sin(math.atan(gripper.friction)):
            return Outcome.CUP_DROPPED, "the pads pinch the cup outside the friction cone"
        return Outcome.SUCCESS, (
            f"kinematic check passed: a collision-free path, the cup's axis "
            f"{lateral * 100:.1f} cm off the jaws' centre and within the pads, the pinch "
            f"inside the friction cone (no contact simulated)"
        )
