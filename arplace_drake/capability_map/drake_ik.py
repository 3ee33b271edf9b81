"""The drake backend: Drake's ``InverseKinematics`` for any arm model, grown from seed frames."""

from __future__ import annotations

import collections
import json
import time

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.solvers import IpoptSolver, SnoptSolver
from scipy.spatial import cKDTree

from arplace_drake.capability_map.config import CapabilityMapConfig
from arplace_drake.capability_map.layout import Layout, resolve_extent
from arplace_drake.capability_map.model_key import arm_plant
from arplace_drake.errors import ConfigError


class DrakeIk:
    """A reusable Drake IK program for one arm: the TCP at a target frame in A.

    The target frame is imposed by three position constraints (the TCP origin and points
    0.1 m along its x and z axes), whose bounds are updated per solve, so the program is
    built once. Joint limits are enforced.
    """

    def __init__(self, config: CapabilityMapConfig):
        self.config = config
        self.arm = arm_plant(config)
        plant = self.arm.plant
        self.tol = config.drake_tolerance
        self._ik = self.arm.inverse_kinematics()
        self._pts = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.1]])
        self._bindings = [
            self._ik.AddPositionConstraint(self.arm.tcp_frame, p, self.arm.mount_frame, np.zeros(3), np.zeros(3))
            for p in self._pts
        ]
        self._solver = SnoptSolver()
        if not self._solver.available():
            self._solver = IpoptSolver()
        self.lower = plant.GetPositionLowerLimits()
        self.upper = plant.GetPositionUpperLimits()
        self.reach_bound = self._reach_bound()

    def _reach_bound(self) -> float:
        """An upper bound of |p_AT| over all joint values: the chain's link lengths summed.

        Each revolute joint keeps the distance between the frames on either side of it;
        a prismatic one adds at most its travel. The triangle inequality does the rest.
        """
        plant, ctx = self.arm.plant, self.arm.plant.CreateDefaultContext()
        body, total, point = self.arm.tcp_frame.body(), 0.0, self.arm.tcp_frame
        mount_body = self.arm.mount_frame.body()
        while body.index() != mount_body.index():
            joints = [
                plant.get_joint(j)
                for j in plant.GetJointIndices()
                if plant.get_joint(j).child_body().index() == body.index()
            ]
            if not joints:
                raise ConfigError(
                    f"the TCP frame {self.arm.tcp_frame.name()} is not below the mount "
                    f"frame {self.arm.mount_frame.name()} in the arm's tree"
                )
            j = joints[0]
            total += np.linalg.norm(plant.CalcRelativeTransform(ctx, j.frame_on_child(), point).translation())
            if j.type_name() == "prismatic":
                total += float(max(abs(j.position_lower_limits()[0]), abs(j.position_upper_limits()[0])))
            point, body = j.frame_on_parent(), j.parent_body()
        return total + float(
            np.linalg.norm(plant.CalcRelativeTransform(ctx, self.arm.mount_frame, point).translation())
        )

    def solve(self, X_AT: np.ndarray, q0: np.ndarray):
        """One solve from q0; returns (success, q)."""
        for b, p in zip(self._bindings, self._pts):
            w = X_AT[:3, :3] @ p + X_AT[:3, 3]
            b.evaluator().set_bounds(w - self.tol, w + self.tol)
        r = self._solver.Solve(self._ik.prog(), q0, None)
        return r.is_success(), r.GetSolution(self._ik.q())

    def solve_cold(self, X_AT: np.ndarray) -> bool:
        """The baseline: a fresh InverseKinematics (position and orientation) from q = 0."""
        ik = self.arm.inverse_kinematics()
        ik.AddPositionConstraint(
            self.arm.tcp_frame, np.zeros(3), self.arm.mount_frame, X_AT[:3, 3] - self.tol, X_AT[:3, 3] + self.tol
        )
        ik.AddOrientationConstraint(
            self.arm.mount_frame, RotationMatrix(X_AT[:3, :3]), self.arm.tcp_frame, RotationMatrix(), 10 * self.tol
        )
        return self._solver.Solve(ik.prog(), np.zeros(len(self.lower)), None).is_success()

    def solve_voxels(
        self,
        X: np.ndarray,
        neighbours: np.ndarray,
        rng: np.random.Generator,
        restarts: int,
        seed_fraction: float,
        max_tries: int = 3,
    ) -> np.ndarray:
        """Reachability of the frames of a run of adjacent voxels, by growing from seeds.

        Frames are nodes of a graph whose edges join the neighbouring rolls at a point, the
        same frame in the neighbouring voxels of the run, and the same roll at nearby
        sphere points. A random share ``seed_fraction`` of the frames (and every frame
        of the first voxel) is tried from a random start. From each frame found reachable
        the search grows to its neighbours: a frame is tried from the solution of the
        neighbour that reached it (the first time also from ``restarts`` random starts), up
        to ``max_tries`` times as more of its neighbours turn out reachable. Frames the growth
        never reaches are unreachable. IK thus runs on the reachable frames, on the frames
        next to them and on the seeds, not on every frame deep in the unreachable region;
        a reachable region smaller than the seed spacing can be missed.

        Args:
            X: (V, P, K, 4, 4) frames of V voxels in a row, their points and rolls.
            neighbours: (P, m) nearby sphere points of each point.
            rng: for the seeds and random starts.
            restarts: random starts after the warm starts fail.
            seed_fraction: share of frames tried from a random start.
            max_tries: tries of a frame from newly reachable neighbours.

        Returns:
            (V, P, K) bool.
        """
        V, P, K = X.shape[:3]
        sol = np.full((V, P, K, len(self.lower)), np.nan)
        ok = np.zeros((V, P, K), bool)
        far = np.linalg.norm(X[..., :3, 3], axis=-1) > self.reach_bound + 1e-9  # provably out of reach
        tries = np.zeros((V, P, K), np.int8)
        queue = collections.deque()  # (frame, the reachable neighbour that queued it)

        def adjacent(v, p, k):
            yield v, p, (k - 1) % K
            yield v, p, (k + 1) % K
            if v > 0:
                yield v - 1, p, k
            if v + 1 < V:
                yield v + 1, p, k
            for pp in neighbours[p]:
                yield v, pp, k

        def attempt(f, guesses):
            tries[f] += 1
            for q0 in guesses:
                success, q = self.solve(X[f], q0)
                if success:
                    ok[f], sol[f] = True, q
                    queue.extend((g, f) for g in adjacent(*f) if not ok[g] and not far[g])
                    return

        seeds = rng.random((V, P, K)) < seed_fraction
        seeds[0] = True
        for f in zip(*np.nonzero(seeds & ~far)):
            if not ok[f] and tries[f] == 0:
                attempt(f, [rng.uniform(self.lower, self.upper)])
            while queue:
                g, source = queue.popleft()
                if ok[g] or tries[g] >= max_tries:
                    continue
                # The first try also gets random starts; later ones only the new neighbour.
                guesses = [sol[source]]
                if tries[g] == 0:
                    guesses += [rng.uniform(self.lower, self.upper) for _ in range(restarts)]
                attempt(g, guesses)
        return ok


_WORKER_IK: dict = {}


def worker_ik(config_dict: dict) -> tuple[CapabilityMapConfig, DrakeIk]:
    """The worker process's IK program for a config, built on first use."""
    key = json.dumps(config_dict, sort_keys=True)
    if key not in _WORKER_IK:
        _WORKER_IK.clear()
        _WORKER_IK[key] = DrakeIk(CapabilityMapConfig(**config_dict))
    return _WORKER_IK[key].config, _WORKER_IK[key]


def drake_chunk(config_dict: dict, idx: np.ndarray, seed: int) -> np.ndarray:
    """Bits (V, P, K) of the adjacent voxels idx with the drake backend (in a worker)."""
    config, ik = worker_ik(config_dict)
    layout = Layout(config, resolve_extent(config, ik.reach_bound))
    normals = layout.normals
    m = min(6, config.n_points)
    neighbours = cKDTree(normals).query(normals, k=m)[1].reshape(config.n_points, m)[:, 1:]
    return ik.solve_voxels(
        layout.frames(idx), neighbours, np.random.default_rng(seed), config.drake_restarts, config.drake_seed_fraction
    )


def warm_worker(config_dict: dict, hold: float) -> None:
    """Builds this worker's IK program, then stays busy a moment so the next warm-up lands on another."""
    worker_ik(config_dict)
    time.sleep(hold)
