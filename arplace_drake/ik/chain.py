"""An arm's kinematic chain read from its Drake MultibodyPlant, for batched numeric kinematics.

The chain runs from the arm-mount frame A to the TCP frame T through the joints between their
bodies. Each moving joint i is a fixed transform ``X_pre[i]`` (from the previous joint's moving
frame, or from A, to this joint's frame F_i), then the joint's motion about (revolute) or along
(prismatic) ``axes[i]`` in F_i; ``X_post`` takes the last moving frame to T. Welds on the way
are folded into the fixed transforms. The model file stays the one source of truth: nothing
here is written by hand, and ``tests/test_ik.py`` checks the forward kinematics against
Drake's to 1e-9.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, WeldJoint

from arplace_drake.errors import ArplaceError

REVOLUTE, PRISMATIC = 0, 1


class ChainError(ArplaceError, ValueError):
    """A model whose frames do not make a serial chain of revolute and prismatic joints."""


@dataclasses.dataclass
class KinematicChain:
    """A serial chain from the mount frame A to the TCP frame T (see the module docstring)."""

    # Names of the moving joints, from A towards T.
    joint_names: list
    # (n, 4, 4) fixed transforms before each joint, (n, 3) unit axes, (n,) REVOLUTE or PRISMATIC.
    X_pre: np.ndarray
    axes: np.ndarray
    kinds: np.ndarray
    # (4, 4) from the last joint's moving frame to T.
    X_post: np.ndarray
    # (n,) joint limits.
    lower: np.ndarray
    upper: np.ndarray

    @property
    def n(self) -> int:
        """The number of moving joints."""
        return len(self.joint_names)

    def last_axis_is_tool_axis(self, tol: float = 1e-9) -> bool:
        """Is the last joint revolute about the TCP's z axis, through the TCP?

        Then turning the TCP about its approach axis (the capability map's rolls) moves only
        that joint, and one solve of position and approach serves every roll.
        """
        if self.kinds[-1] != REVOLUTE:
            return False
        R, p = self.X_post[:3, :3], self.X_post[:3, 3]
        axis_in_T = R.T @ self.axes[-1]
        on_axis = np.linalg.norm(np.cross(self.axes[-1], p)) < tol
        return bool(abs(abs(axis_in_T[2]) - 1.0) < tol and on_axis)


def _pose(X) -> np.ndarray:
    return np.asarray(X.GetAsMatrix4(), float)


def chain_from_plant(plant, mount_frame, tcp_frame, joint_names=None) -> KinematicChain:
    """The chain from ``mount_frame`` to ``tcp_frame`` of a finalized plant.

    Args:
        plant: a finalized MultibodyPlant.
        mount_frame: the frame A (on the chain's first body).
        tcp_frame: the frame T.
        joint_names: the moving joints expected, in order (checked); None takes the path's.

    Raises:
        ChainError: T is not below A, or a joint on the path is neither revolute, prismatic nor a weld.
    """
    path = []  # joints from T's body up to A's body
    body = tcp_frame.body()
    while body.index() != mount_frame.body().index():
        joints = [
            plant.get_joint(j)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).child_body().index() == body.index()
        ]
        if not joints:  # the world, or a free body: A was not on the way up
            raise ChainError(f"the TCP frame {tcp_frame.name()} is not below the mount frame {mount_frame.name()}")
        path.append(joints[0])
        body = joints[0].parent_body()
    path.reverse()
    fixed = np.linalg.inv(_pose(mount_frame.GetFixedPoseInBodyFrame()))  # A -> its body
    X_pre, axes, kinds, names, lower, upper = [], [], [], [], [], []
    for j in path:
        X_PF = _pose(j.frame_on_parent().GetFixedPoseInBodyFrame())
        X_CM = _pose(j.frame_on_child().GetFixedPoseInBodyFrame())
        if isinstance(j, WeldJoint):
            fixed = fixed @ X_PF @ _pose(j.X_FM()) @ np.linalg.inv(X_CM)
            continue
        if isinstance(j, RevoluteJoint):
            axis, kind = np.asarray(j.revolute_axis(), float), REVOLUTE
        elif isinstance(j, PrismaticJoint):
            axis, kind = np.asarray(j.translation_axis(), float), PRISMATIC
        else:
            raise ChainError(
                f"joint {j.name()} on the arm's chain is a {j.type_name()} joint; only revolute, "
                f"prismatic and weld joints are supported"
            )
        X_pre.append(fixed @ X_PF)
        axes.append(axis / np.linalg.norm(axis))
        kinds.append(kind)
        names.append(j.name())
        lower.append(float(j.position_lower_limits()[0]))
        upper.append(float(j.position_upper_limits()[0]))
        fixed = np.linalg.inv(X_CM)
    if not names:
        raise ChainError(f"no moving joint between {mount_frame.name()} and {tcp_frame.name()}")
    X_post = fixed @ _pose(tcp_frame.GetFixedPoseInBodyFrame())
    if joint_names is not None and list(joint_names) != names:
        raise ChainError(
            f"the joints between {mount_frame.name()} and {tcp_frame.name()} are {names}, not {list(joint_names)}"
        )
    lower, upper = np.array(lower), np.array(upper)
    # Unlimited revolute joints get one turn each way: IK needs a box to sample starts in.
    lower = np.where(np.isfinite(lower), lower, -2 * np.pi)
    upper = np.where(np.isfinite(upper), upper, 2 * np.pi)
    return KinematicChain(names, np.array(X_pre), np.array(axes), np.array(kinds, np.int64), X_post, lower, upper)
