"""Kinematics of the PowerCube-style 6-DOF arm: geometry, forward and closed-form inverse.

The arm is a yaw-pitch-pitch-roll-pitch-roll chain. Joints 1 and 2 intersect at the
shoulder (the arm-mount frame A's origin), and joints 4, 5 and 6 intersect at the wrist
centre, so the inverse kinematics decouples into position (joints 1-3) and orientation
(joints 4-6) and has up to 8 closed-form solutions.

With all joints at zero the arm points straight up along z_A. Joint axes:

    q1: z_A at the shoulder          q4: z along the forearm
    q2: y at the shoulder            q5: y at the wrist centre
    q3: y at the elbow               q6: z at the wrist centre

so that R_AT = Rz(q1) Ry(q2 + q3) Rz(q4) Ry(q5) Rz(q6) and the TCP sits ``tcp_offset``
along the last z axis beyond the wrist centre. The URDF in ``models/`` is generated from
:data:`POWERCUBE_ARM` by ``scripts/generate_models.py``; tests check the forward
kinematics here against Drake's on that file.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from arplace_drake.frames import roty, rotz, wrap


@dataclasses.dataclass(frozen=True)
class ArmGeometry:
    """Dimensions and joint limits of the arm (see ``models/README.md`` for sources)."""

    # Shoulder (joint 2 axis) to elbow (joint 3 axis), metres.
    upper_arm: float = 0.31
    # Elbow to wrist centre, metres.
    forearm: float = 0.27
    # Wrist centre to the tool centre point between the finger pads, metres.
    tcp_offset: float = 0.12
    # Where joint 4 sits along the forearm, as a share of the forearm length.
    joint4_fraction: float = 0.5
    # Where joint 6 sits beyond the wrist centre, metres.
    joint6_offset: float = 0.03
    # Lower and upper joint limits, radians; all lie in (-pi, pi] so that an angle
    # has exactly one representative within the limits.
    lower: tuple[float, ...] = tuple(np.deg2rad([-170.0, -115.0, -140.0, -170.0, -115.0, -170.0]))
    upper: tuple[float, ...] = tuple(np.deg2rad([170.0, 115.0, 140.0, 170.0, 115.0, 170.0]))

    @property
    def reach(self) -> float:
        """Farthest distance of the TCP from the shoulder, metres."""
        return self.upper_arm + self.forearm + self.tcp_offset


POWERCUBE_ARM = ArmGeometry()


def forward_kinematics(q: np.ndarray, arm: ArmGeometry = POWERCUBE_ARM) -> np.ndarray:
    """TCP poses X_AT for joint vectors q.

    Args:
        q: (..., 6) joint angles in radians.
        arm: the arm's geometry.

    Returns:
        (..., 4, 4) homogeneous transforms of the TCP in the arm-mount frame A.
    """
    q = np.asarray(q, dtype=float)
    R03 = rotz(q[..., 0]) @ roty(q[..., 1] + q[..., 2])
    R_AT = R03 @ rotz(q[..., 3]) @ roty(q[..., 4]) @ rotz(q[..., 5])
    p_elbow = (rotz(q[..., 0]) @ roty(q[..., 1]))[..., :, 2] * arm.upper_arm
    p_wrist = p_elbow + R03[..., :, 2] * arm.forearm
    X = np.zeros(q.shape[:-1] + (4, 4))
    X[..., :3, :3] = R_AT
    X[..., :3, 3] = p_wrist + R_AT[..., :, 2] * arm.tcp_offset
    X[..., 3, 3] = 1.0
    return X


def position_branches(p_W: np.ndarray, arm: ArmGeometry = POWERCUBE_ARM):
    """Joints 1-3 placing the wrist centre at p_W, for the 4 shoulder/elbow branches.

    Args:
        p_W: (N, 3) wrist-centre positions in A.
        arm: the arm's geometry.

    Returns:
        q123: (N, 4, 3) angles; ok: (N, 4) True where the branch exists and joints 1-3
        lie within their limits.
    """
    p_W = np.asarray(p_W, dtype=float)
    x, y, h = p_W[:, 0], p_W[:, 1], p_W[:, 2]
    rho = np.hypot(x, y)
    L1, L2 = arm.upper_arm, arm.forearm
    c3 = (rho**2 + h**2 - L1**2 - L2**2) / (2.0 * L1 * L2)
    exists = np.abs(c3) <= 1.0 + 1e-9  # tolerance: a fully stretched arm is reachable
    a3 = np.arccos(np.clip(c3, -1.0, 1.0))
    base = np.arctan2(y, x)
    q = np.empty((len(p_W), 4, 3))
    lo, hi = np.asarray(arm.lower[:3]), np.asarray(arm.upper[:3])
    for i, (front, elbow) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        q1 = base if front > 0 else wrap(base + np.pi)
        r = front * rho
        q3 = elbow * a3
        k1, k2 = L1 + L2 * np.cos(q3), L2 * np.sin(q3)
        q2 = wrap(np.arctan2(r, h) - np.arctan2(k2, k1))
        q[:, i] = np.stack([q1, q2, q3], -1)
    ok = exists[:, None] & np.all((q >= lo) & (q <= hi), axis=-1)
    return q, ok


def wrist_branches(R36: np.ndarray):
    """Z-Y-Z angles (q4, q5, q6) with Rz(q4) Ry(q5) Rz(q6) = R36, both branches.

    Args:
        R36: (..., 3, 3) rotations.

    Returns:
        (..., 2, 3) angles; the first branch has q5 >= 0. At the singularity
        (q5 = 0 or pi) q4 is set to 0 and q6 carries the whole rotation about z.
    """
    r13, r23, r33 = R36[..., 0, 2], R36[..., 1, 2], R36[..., 2, 2]
    r31, r32 = R36[..., 2, 0], R36[..., 2, 1]
    s5 = np.hypot(r13, r23)
    q5 = np.arctan2(s5, r33)
    singular = s5 < 1e-9
    q4 = np.where(singular, 0.0, np.arctan2(r23, r13))
    # At the singularity R36 = Rz(q4 + q6) (q5 = 0) or Rz(q4 - q6) Ry(pi) (q5 = pi).
    q6_sing = np.where(r33 > 0, np.arctan2(R36[..., 1, 0], R36[..., 0, 0]), np.arctan2(R36[..., 1, 0], -R36[..., 0, 0]))
    q6 = np.where(singular, q6_sing, np.arctan2(r32, -r31))
    first = np.stack([q4, q5, q6], -1)
    second = np.stack([np.where(singular, q4, wrap(q4 + np.pi)), -q5, np.where(singular, q6, wrap(q6 + np.pi))], -1)
    return np.stack([first, second], -2)


def inverse_kinematics(X_AT: np.ndarray, arm: ArmGeometry = POWERCUBE_ARM):
    """All closed-form IK solutions of TCP poses, with joint limits.

    Args:
        X_AT: (N, 4, 4) TCP poses in the arm-mount frame.
        arm: the arm's geometry.

    Returns:
        q: (N, 8, 6) joint angles; ok: (N, 8) True where that branch solves the pose
        within the joint limits.
    """
    X_AT = np.asarray(X_AT, dtype=float).reshape(-1, 4, 4)
    R_AT, p_AT = X_AT[:, :3, :3], X_AT[:, :3, 3]
    p_W = p_AT - R_AT[:, :, 2] * arm.tcp_offset
    q123, ok123 = position_branches(p_W, arm)
    R03 = rotz(q123[..., 0]) @ roty(q123[..., 1] + q123[..., 2])  # (N, 4, 3, 3)
    R36 = np.swapaxes(R03, -1, -2) @ R_AT[:, None]
    q456 = wrist_branches(R36)  # (N, 4, 2, 3)
    q = np.concatenate([np.broadcast_to(q123[:, :, None], q456.shape), q456], -1)
    lo, hi = np.asarray(arm.lower), np.asarray(arm.upper)
    ok = ok123[:, :, None] & np.all((q >= lo) & (q <= hi), axis=-1)
    return q.reshape(-1, 8, 6), ok.reshape(-1, 8)
