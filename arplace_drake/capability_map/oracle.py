"""Validation of a map against an independent oracle: Drake IK with many random starts.

For a map with ``self_collision``, a solution counts only when the arm's model is clear of itself
in it (:mod:`arplace_drake.capability_map.self_collision`), checked on every random start's solution.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from arplace_drake.capability_map.drake_ik import DrakeIk, worker_ik
from arplace_drake.capability_map.map import CapabilityMap
from arplace_drake.capability_map.pool import run_jobs
from arplace_drake.capability_map.self_collision import clear_solution, self_collision
from arplace_drake.progress import Progress


def random_workspace_poses(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    """Random workspace poses.

    (n, 4, 4) poses with positions uniform in the ball of the given radius and
    orientations uniform on SO(3).
    """
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    X = np.zeros((n, 4, 4))
    X[:, :3, :3] = Rotation.random(n, random_state=rng).as_matrix()
    X[:, :3, 3] = d * radius * rng.uniform(size=(n, 1)) ** (1.0 / 3.0)
    X[:, 3, 3] = 1.0
    return X


def confusion(truth: np.ndarray, answer: np.ndarray) -> dict:
    """Counts of true/false positives and negatives of answer against truth, and the agreement."""
    tp, tn = int(np.sum(truth & answer)), int(np.sum(~truth & ~answer))
    fp, fn = int(np.sum(~truth & answer)), int(np.sum(truth & ~answer))
    return {"tp": tp, "tn": tn, "fp": fp, "fn": fn, "agreement": (tp + tn) / max(len(truth), 1)}


def oracle_chunk(config_dict: dict, X: np.ndarray, restarts: int, seed: int):
    """Drake IK oracle for poses X: (pose reachable, position reachable), in a worker."""
    config, ik = worker_ik(config_dict)
    clear = self_collision(config)  # a solution must be clear of the arm's own links
    rng = np.random.default_rng(seed)
    pos_ik = ik.arm.inverse_kinematics()
    pos_c = pos_ik.AddPositionConstraint(ik.arm.tcp_frame, np.zeros(3), ik.arm.mount_frame, np.zeros(3), np.zeros(3))
    pose, position = np.zeros(len(X), bool), np.zeros(len(X), bool)
    for i, Xi in enumerate(X):
        pose[i] = any(clear_solution(clear, *ik.solve(Xi, rng.uniform(ik.lower, ik.upper))) for _ in range(restarts))
        pos_c.evaluator().set_bounds(Xi[:3, 3] - ik.tol, Xi[:3, 3] + ik.tol)
        results = (ik._solver.Solve(pos_ik.prog(), rng.uniform(ik.lower, ik.upper), None) for _ in range(restarts))
        position[i] = pose[i] or any(clear_solution(clear, r.is_success(), r.GetSolution(pos_ik.q())) for r in results)
    return pose, position


def compare_with_ik_oracle(
    cmap: CapabilityMap,
    *,
    n_samples: int = 2000,
    restarts: int = 30,
    seed: int = 0,
    workers: int = 0,
    quiet: bool = True,
    radius: float | None = None,
    poses: np.ndarray | None = None,
    interpolate: bool = True,
) -> dict:
    """Compares the map's pose and position queries with Drake IK on random poses.

    The oracle solves each random workspace pose (positions uniform in the ball of
    ``radius``, by default the arm's reach bound from its link lengths; orientations uniform
    on SO(3)) with :class:`DrakeIk` from ``restarts`` random starts; for the position query,
    a position-only IK from as many starts. With 30 starts the oracle itself agrees with the
    closed form on 99.7 % of poses (10 starts: 97.8 %), so it is the default. ``poses``
    (N, 4, 4) replaces the random ones (the map's own frames, say, with ``interpolate=False``).

    Returns:
        ``{"pose": {tp, tn, fp, fn, agreement}, "position": {...}, "n_samples": ...}``.
    """
    rng = np.random.default_rng(seed)
    config = dataclasses.replace(cmap.config, backend="drake")
    if poses is not None:
        X = np.asarray(poses, float).reshape(-1, 4, 4)
        n_samples = len(X)
    else:
        X = random_workspace_poses(n_samples, radius or DrakeIk(config).reach_bound, rng)
    cfg = dataclasses.asdict(config)
    parts = np.array_split(np.arange(n_samples), max(1, min(n_samples // 50, 64)))
    pose, position = np.zeros(n_samples, bool), np.zeros(n_samples, bool)
    with Progress("Drake IK oracle", n_samples, unit="poses", quiet=quiet) as bar:

        def finish(i, answer):
            pose[parts[i]], position[parts[i]] = answer
            bar.update(len(parts[i]))

        run_jobs(
            oracle_chunk, {i: (cfg, X[idx], restarts, seed * 1000 + i) for i, idx in enumerate(parts)}, finish, workers
        )
    return {
        "n_samples": n_samples,
        "restarts": restarts,
        "pose": confusion(pose, cmap.is_reachable(X, interpolate=interpolate)),
        "position": confusion(position, cmap.is_position_reachable(X[:, :3, 3])),
    }
