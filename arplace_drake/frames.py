"""Frames and poses, in monogram notation: ``X_WB`` is the pose of frame B in frame W.

Frames: world W (z up, on the floor), base B (on the floor at the base's centre, x
forward), arm mount A, tool centre point T (z along the approach), cup O (centre of its
bottom face, upright), table top S (centre of the top surface, x along the long edge).
Planar base poses are ``(x, y, theta)`` in W; cup positions are ``(x, y)`` in S.

The helpers work on plain 4x4 (or batched ``(..., 4, 4)``) numpy arrays, which the batched
math of the capability map and the trials needs; :func:`rigid` wraps one as a Drake
``RigidTransform`` at the edges where Drake takes poses.
"""

from __future__ import annotations

import math

import numpy as np

from arplace_drake.config import TablePose
from arplace_drake.table import TABLE_HEIGHT


def wrap(a):
    """Angles wrapped to [-pi, pi) (scalars or arrays)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def rotz(a) -> np.ndarray:
    """Rotations about z by angles a: (3, 3) for a scalar, (..., 3, 3) for an array."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def roty(a) -> np.ndarray:
    """Rotations about y by angles a: (3, 3) for a scalar, (..., 3, 3) for an array."""
    a = np.asarray(a, float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 2, 0], R[..., 2, 2], R[..., 1, 1] = c, s, -s, c, 1.0
    return R


def pose(R: np.ndarray, p) -> np.ndarray:
    """The 4x4 homogeneous transform of rotation R and translation p."""
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, p
    return X


def X_WB(base) -> np.ndarray:
    """Pose of the base from its planar pose (x, y, theta)."""
    return pose(rotz(base[2]), [base[0], base[1], 0.0])


def X_WS(table: TablePose, X_FS: np.ndarray | None = None) -> np.ndarray:
    """Pose of the support frame S of furniture standing at ``table`` (its model frame F on the floor).

    X_FS is the support frame in F (a task's, :attr:`arplace_drake.task.Task.X_FS`); None: the
    cup task's table, whose top's centre is TABLE_HEIGHT above F.
    """
    if X_FS is None:
        return pose(rotz(table.yaw), [table.x, table.y, TABLE_HEIGHT])
    return pose(rotz(table.yaw), [table.x, table.y, 0.0]) @ X_FS


def X_WO(table: TablePose, cup_xy, X_FS: np.ndarray | None = None) -> np.ndarray:
    """Pose of an upright object (the cup) standing at (x, y) of the support surface S."""
    return X_WS(table, X_FS) @ pose(np.eye(3), [cup_xy[0], cup_xy[1], 0.0])


def table_to_world(table: TablePose, xy, X_FS: np.ndarray | None = None) -> np.ndarray:
    """Points (N, 2) of the support surface's plane, in the floor plane of W."""
    X = X_WS(table, X_FS)
    return np.asarray(xy, float) @ X[:2, :2].T + X[:2, 3]


def world_to_table(table: TablePose, xy, X_FS: np.ndarray | None = None) -> np.ndarray:
    """Points (N, 2) of the floor plane of W, in the support frame S."""
    X = X_WS(table, X_FS)
    return (np.asarray(xy, float) - X[:2, 3]) @ X[:2, :2]


def facing(xy, target_xy, heading_offset: float = 0.0) -> np.ndarray:
    """The base pose facing a point.

    The base pose (x, y, theta) at xy facing the point target_xy (both in W), turned by
    heading_offset (radians, counter-clockwise).
    """
    x, y = map(float, xy)
    return np.array([x, y, math.atan2(target_xy[1] - y, target_xy[0] - x) + heading_offset])


def point_in_world(base, p_B) -> np.ndarray:
    """A point fixed in the base frame (e.g. the camera), in W, for a base pose (x, y, theta)."""
    X = X_WB(base)
    return X[:3, :3] @ np.asarray(p_B, float) + X[:3, 3]


def rigid(X: np.ndarray):
    """A Drake ``RigidTransform`` of a 4x4 pose."""
    from pydrake.math import RigidTransform

    return RigidTransform(np.asarray(X, float))
