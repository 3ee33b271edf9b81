"""An arm's kinematic chain read from its Drake MultibodyPlant, for batched numeric kinematics.

The chain runs from the arm-mount frame A to the TCP frame T through the joints between their
bodies. Each moving joint i is a fixed transform ``X_pre[i]`` (from the previous joint's moving
frame, or from A, to this joint's frame F_i), then the joint's motion about (revolute) or along
(prismatic) ``axes[i]`` in F_i; ``X_post`` takes the last moving frame to T. Welds on the way
are folded into the fixed transforms. The model file stays the one source of truth: nothing
here is written by hand, and ``tests/test_ik.py`` checks the forward kinematics against
Drake's to 1e-9.

A joint that mimics another (URDF's ``<mimic>``: a telescoping arm's segments all following one)
is not a variable of its own: the chain's variables q are its independent joints, and each moving
joint i takes ``scale[i] * q[source[i]] + shift[i]`` (1, its own index and 0 for an independent
joint). :meth:`KinematicChain.joint_values` gives every moving joint's value.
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

    # Names of the independent moving joints (the chain's variables), from A towards T.
    joint_names: list
    # (m, 4, 4) fixed transforms before each of the m moving joints, (m, 3) unit axes, (m,) REVOLUTE
    # or PRISMATIC.
    X_pre: np.ndarray
    axes: np.ndarray
    kinds: np.ndarray
    # (4, 4) from the last joint's moving frame to T.
    X_post: np.ndarray
    # (n,) limits of the variables (a follower's limits narrow its driver's).
    lower: np.ndarray
    upper: np.ndarray
    # (m,) moving joint i takes scale[i] * q[source[i]] + shift[i]; None: every joint its own variable.
    source: np.ndarray = None
    scale: np.ndarray = None
    shift: np.ndarray = None
    # Names of all m moving joints, from A towards T (None: joint_names).
    moving_names: list = None

    def __post_init__(self):
        m = len(self.kinds)
        if self.source is None:
            self.source = np.arange(m, dtype=np.int64)
            self.scale, self.shift = np.ones(m), np.zeros(m)
        if self.moving_names is None:
            self.moving_names = list(self.joint_names)

    @property
    def n(self) -> int:
        """The number of variables (independent moving joints)."""
        return len(self.joint_names)

    @property
    def coupled(self) -> bool:
        """Does any moving joint follow another?"""
        return len(self.kinds) != self.n

    @property
    def args(self) -> tuple:
        """The arrays the numba kernels of :mod:`arplace_drake.ik.solver` take, in their order."""
        return (self.X_pre, self.axes, self.kinds, self.source, self.scale, self.shift, self.X_post)

    def joint_values(self, q) -> np.ndarray:
        """(..., m) values of every moving joint at variables q (..., n)."""
        q = np.asarray(q, float)
        return q[..., self.source] * self.scale + self.shift

    def last_axis_is_tool_axis(self, tol: float = 1e-9) -> bool:
        """Is the last joint revolute about the TCP's z axis, through the TCP?

        Then turning the TCP about its approach axis (the capability map's rolls) moves only
        that joint, and one solve of position and approach serves every roll.
        """
        if self.kinds[-1] != REVOLUTE or self.scale[-1] != 1.0 or self.shift[-1] != 0.0:
            return False
        if self.source[-1] != self.n - 1 or np.count_nonzero(self.source == self.n - 1) != 1:
            return False
        R, p = self.X_post[:3, :3], self.X_post[:3, 3]
        axis_in_T = R.T @ self.axes[-1]
        on_axis = np.linalg.norm(np.cross(self.axes[-1], p)) < tol
        return bool(abs(abs(axis_in_T[2]) - 1.0) < tol and on_axis)


def _pose(X) -> np.ndarray:
    return np.asarray(X.GetAsMatrix4(), float)


def chain_from_plant(plant, mount_frame, tcp_frame, joint_names=None, mimic=None) -> KinematicChain:
    """The chain from ``mount_frame`` to ``tcp_frame`` of a finalized plant.

    Args:
        plant: a finalized MultibodyPlant.
        mount_frame: the frame A (on the chain's first body).
        tcp_frame: the frame T.
        joint_names: the independent moving joints expected, in order (checked); None takes the path's.
        mimic: {follower: (driver, multiplier, offset)} of joints that follow another on the path
            (a description's ``arms[i].mimic``); None or empty: none do.

    Raises:
        ChainError: T is not below A, a joint on the path is neither revolute, prismatic nor a
            weld, or a follower's driver is not on the path (or itself follows).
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
    lower, upper = np.array(lower), np.array(upper)
    # Unlimited revolute joints get one turn each way: IK needs a box to sample starts in.
    lower = np.where(np.isfinite(lower), lower, -2 * np.pi)
    upper = np.where(np.isfinite(upper), upper, 2 * np.pi)
    mimic = dict(mimic or {})
    free = [k for k, name in enumerate(names) if name not in mimic]
    free_names = [names[k] for k in free]
    if joint_names is not None and list(joint_names) != free_names:
        followers = (
            f" (besides the joints that mimic them: {', '.join(n for n in names if n in mimic)})" if mimic else ""
        )
        raise ChainError(
            f"the joints between {mount_frame.name()} and {tcp_frame.name()} are {free_names}{followers}, "
            f"not {list(joint_names)}"
        )
    source, scale, shift = np.arange(len(names), dtype=np.int64), np.ones(len(names)), np.zeros(len(names))
    lo, hi = lower[free].copy(), upper[free].copy()
    for k, name in enumerate(names):
        if name in mimic:
            driver, multiplier, offset = mimic[name][0], float(mimic[name][1]), float(mimic[name][2])
            if driver not in free_names or multiplier == 0.0:
                raise ChainError(
                    f"joint {name} mimics {driver}, which is not an independent joint between "
                    f"{mount_frame.name()} and {tcp_frame.name()}"
                    if multiplier != 0.0
                    else f"joint {name} mimics {driver} with multiplier 0"
                )
            d = free_names.index(driver)
            source[k], scale[k], shift[k] = d, multiplier, offset
            # The follower's own limits bound its driver: lower <= multiplier q + offset <= upper.
            a, b = sorted(((lower[k] - offset) / multiplier, (upper[k] - offset) / multiplier))
            lo[d], hi[d] = max(lo[d], a), min(hi[d], b)
        else:
            source[k] = free_names.index(name)
    if np.any(lo > hi):
        raise ChainError(
            f"the limits of the joints that mimic others leave no motion between {mount_frame.name()} "
            f"and {tcp_frame.name()}"
        )
    return KinematicChain(
        free_names,
        np.array(X_pre),
        np.array(axes),
        np.array(kinds, np.int64),
        X_post,
        lo,
        hi,
        source,
        scale,
        shift,
        names,
    )
