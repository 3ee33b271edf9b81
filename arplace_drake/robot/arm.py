"""One arm of a loaded robot: where it is mounted, its limits, and its kinematics.

An arm with ``turn_base`` (fewer than six joints of its own) reaches with the base's turn in place
as its first variable: its chain starts in the frame the base turns in, and a configuration is
(turn, joints), the turn relative to the goal's heading (:meth:`Arm.split`).

Forward and inverse kinematics go through the closed form for the project's PowerCube arm
(``ik: closed_form``; checked against the model's chain when the robot loads) and through the
batched numeric solver of :mod:`arplace_drake.ik` otherwise. Both serve the trial runner the
same way: :meth:`Arm.approach_paths` gives every solution of a straight approach that stays in
one IK solution family, :meth:`Arm.ik_near` the solution nearest a configuration.
"""

from __future__ import annotations

import numpy as np

from arplace_drake import kinematics
from arplace_drake.ik import POSE, KinematicChain, NumericIk, fk_batch
from arplace_drake.robot.arm_description import ArmDescription

# Forward-kinematics samples of a numeric arm's IK starts (and reach bound), and its seed.
NUMERIC_SAMPLES = 200_000
# Starts of a numeric pre-grasp solve besides the tuck: samples nearest the target.
NUMERIC_STARTS = 16
# Iterations of a numeric pre-grasp solve from one start (the capability map's budget is smaller).
NUMERIC_ITERATIONS = 200
# Two numeric solutions closer than this in every joint are one solution, radians.
SAME_SOLUTION = 0.05
# A step of more than this in one joint along a straight approach leaves the solution family.
MAX_JOINT_STEP = 0.5


class Arm:
    """One arm of a robot (see the module docstring).

    Args:
        description: the arm's part of the robot description.
        chain: its kinematic chain from the mount frame A to the TCP frame T, read from the plant.
        X_BA: 4x4 pose of the mount frame A in the base frame B.
    """

    def __init__(self, description: ArmDescription, chain: KinematicChain, X_BA: np.ndarray):
        self.description = description
        self.name = description.name
        self.chain = chain
        self.X_BA = np.asarray(X_BA, float)
        self.closed_form = description.ik == "closed_form"
        if self.closed_form:
            # The closed form's limits, bit for bit (the model file's are rounded to print).
            self.lower = np.asarray(kinematics.POWERCUBE_ARM.lower, float)
            self.upper = np.asarray(kinematics.POWERCUBE_ARM.upper, float)
        else:
            self.lower, self.upper = chain.lower.copy(), chain.upper.copy()
        self.turns_base = description.turn_base
        self.tuck = np.asarray(description.tuck, float)
        if self.turns_base:  # the first variable: the base's turn from the goal's heading, within a half turn
            self.tuck = np.concatenate([[0.0], self.tuck])
            self.lower[0], self.upper[0] = -np.pi, np.pi
            chain.lower, chain.upper = self.lower.copy(), self.upper.copy()
        self.speed = description.speed
        self.gripper = description.gripper
        self._numeric = None

    @property
    def dof(self) -> int:
        """The arm's variables: its joints (and first the base's turn, with ``turns_base``)."""
        return self.chain.n

    def split(self, q) -> tuple[float, np.ndarray]:
        """(the base's turn from the goal's heading, the arm's joints) of a configuration (dof,)."""
        q = np.asarray(q, float)
        return (float(q[0]), q[1:]) if self.turns_base else (0.0, q)

    @property
    def numeric(self) -> NumericIk:
        """The numeric IK of the arm's chain (its forward-kinematics samples drawn on first use)."""
        if self._numeric is None:
            self._numeric = NumericIk(self.chain, NUMERIC_SAMPLES, seed=0)
        return self._numeric

    @property
    def reach(self) -> float:
        """The farthest the TCP gets from the mount frame's origin, metres (closed form or samples)."""
        if self.closed_form:
            return kinematics.POWERCUBE_ARM.reach
        return float(np.linalg.norm(self.numeric.sample_positions, axis=1).max())

    def fk(self, q) -> np.ndarray:
        """TCP poses X_AT (..., 4, 4) of joint vectors q (..., dof)."""
        return kinematics.forward_kinematics(q) if self.closed_form else self.fk_of_chain(q)

    def fk_of_chain(self, q) -> np.ndarray:
        """TCP poses X_AT (..., 4, 4) by the chain read from the model (numerically)."""
        q = np.asarray(q, float)
        X = fk_batch(np.ascontiguousarray(q.reshape(-1, self.dof)), *self.chain.args)
        return X.reshape(q.shape[:-1] + (4, 4))

    def approach_paths(self, poses: np.ndarray) -> list[tuple[float, int, np.ndarray]]:
        """Joint paths through TCP poses (n, 4, 4) in A, one per IK solution family.

        Returns:
            (cost, key, path (n, dof)) per family: cost is the pre-grasp's L1 distance from the
            tuck, key orders equal costs (the closed form's branch index). A family is left out
            when a pose has no solution in it or a joint steps more than MAX_JOINT_STEP.
        """
        poses = np.asarray(poses, float)
        if self.closed_form:
            q, ok = kinematics.inverse_kinematics(poses)  # (n, 8, 6)
            families = [q[:, b] for b in range(8) if ok[:, b].all()]
            keys = [b for b in range(8) if ok[:, b].all()]
        else:
            families, keys = self._numeric_families(poses), None
        out = []
        for k, path in enumerate(families):
            if np.abs(np.diff(path, axis=0)).max(initial=0.0) > MAX_JOINT_STEP:
                continue
            out.append((float(np.abs(path[0] - self.tuck).sum()), keys[k] if keys else k, path))
        return out

    def _numeric_families(self, poses: np.ndarray) -> list[np.ndarray]:
        ik = self.numeric
        if np.linalg.norm(poses[:, :3, 3], axis=1).max() > self.reach + 0.01:
            return []  # beyond the arm's reach
        starts = np.vstack([self.tuck[None], ik.sample_starts(poses[:1], NUMERIC_STARTS)[0]])
        Q, _, ok = ik.solve(np.repeat(poses[:1], len(starts), axis=0), starts[:, None], POSE, NUMERIC_ITERATIONS)
        first = []
        for q in Q[ok]:
            if all(np.abs(q - f).max() > SAME_SOLUTION for f in first):
                first.append(q)
        if not first:
            return []
        cur, steps, alive = np.array(first), [np.array(first)], np.ones(len(first), bool)
        for pose in poses[1:]:  # continue each family along the approach, warm-started
            cur, _, ok = ik.solve(np.repeat(pose[None], len(cur), axis=0), cur[:, None], POSE)
            alive &= ok
            steps.append(cur)
        paths = np.stack(steps, axis=1)  # (families, n, dof)
        return [p for p, a in zip(paths, alive) if a]

    def ik_near(self, X_AT: np.ndarray, q_near: np.ndarray) -> np.ndarray | None:
        """The IK solution of one pose X_AT nearest q_near (L1), or None when it has none."""
        q_near = np.asarray(q_near, float)
        if self.closed_form:
            q, ok = kinematics.inverse_kinematics(np.asarray(X_AT, float)[None])
            if not ok[0].any():
                return None
            cand = q[0][ok[0]]
            return cand[np.argmin(np.abs(cand - q_near).sum(axis=1))]
        Q, _, ok = self.numeric.solve(np.asarray(X_AT, float)[None], q_near[None, None], POSE)
        return Q[0] if ok[0] else None
