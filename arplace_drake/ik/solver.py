"""Batched numeric inverse kinematics of a :class:`~arplace_drake.ik.chain.KinematicChain`, in numba.

Levenberg-Marquardt on damped least squares with joint limits (each step is clipped to the
limits), from a list of starts per target, the first that converges winning. Two modes:

* ``POSE``: the TCP at a target frame (position and orientation, 6 equations);
* ``APPROACH``: the TCP at a target position with its z axis along a target direction
  (5 equations: the rotation about the approach is free). When the chain's last joint turns
  about the TCP's z axis (``KinematicChain.last_axis_is_tool_axis``), one such solve serves
  every roll about the approach: each roll only moves the last joint, within its limits or not.

Converged means within TOL_POSITION metres and TOL_ANGLE radians. The errors are weighed
as ANGLE_WEIGHT metres per radian when steps are accepted or rejected; a run that stalls (a
local minimum, or a target out of reach) stops early, so that unreachable targets, which
dominate a capability map, cost few iterations.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from arplace_drake.ik.chain import KinematicChain
from arplace_drake.ik.forward import fk_batch, fk_jacobian

POSE, APPROACH = 0, 1
TOL_POSITION, TOL_ANGLE = 5e-4, 5e-3
ANGLE_WEIGHT = 0.2
MAX_ITERATIONS = 80
# A run stops when its cost fell by less than STALL_GAIN (relative) over STALL_ITERATIONS steps.
STALL_ITERATIONS, STALL_GAIN = 15, 0.05


@numba.njit(cache=True)
def _spd_solve(A, b):
    """X with A x = b for a small symmetric positive definite A (Cholesky, no LAPACK call)."""
    m = len(b)
    L = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = math.sqrt(max(acc, 1e-300))
            else:
                L[i, j] = acc / L[j, j]
    y = np.empty(m)
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    x = np.empty(m)
    for i in range(m - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, m):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    return x


@numba.njit(cache=True)
def _errors(X, target, mode):
    """(error vector rows, position error, angle error) of X against the target."""
    e_p = np.ascontiguousarray(target[:3, 3]) - np.ascontiguousarray(X[:3, 3])
    if mode == APPROACH:
        z, zt = np.ascontiguousarray(X[:3, 2]), np.ascontiguousarray(target[:3, 2])
        w = np.cross(z, zt)
        angle = math.atan2(np.linalg.norm(w), z @ zt)
        e = np.empty(5)
        e[:3] = e_p
        # A rotation about the current x turns z towards the target by the y component and so on.
        n = np.linalg.norm(w)
        if n > 1e-12:
            w = w / n * angle
        e[3], e[4] = np.ascontiguousarray(X[:3, 0]) @ w, np.ascontiguousarray(X[:3, 1]) @ w
        return e, np.linalg.norm(e_p), angle
    R, Rt = np.ascontiguousarray(X[:3, :3]), np.ascontiguousarray(target[:3, :3])
    w = 0.5 * (np.cross(R[:, 0], Rt[:, 0]) + np.cross(R[:, 1], Rt[:, 1]) + np.cross(R[:, 2], Rt[:, 2]))
    cos_angle = min(1.0, max(-1.0, 0.5 * (np.trace(np.ascontiguousarray(R.T) @ Rt) - 1.0)))
    angle = math.acos(cos_angle)
    n = np.linalg.norm(w)
    if n > 1e-12:
        w = w / n * angle
    e = np.empty(6)
    e[:3], e[3:] = e_p, w
    return e, np.linalg.norm(e_p), angle


@numba.njit(cache=True)
def _dls_step(A, e, lam, q, lower, upper):
    """The damped least-squares step (W A)^T ((W A)(W A)^T + lambda^2 I)^-1 W e, W = diag(1, 1, 1, w, w, w).

    A joint at a limit that the step would push beyond is frozen (its column dropped) and the
    step solved again, so that the other joints take up the motion instead of the whole step
    being clipped away (the active set of the joint limits, two passes).
    """
    m, n = A.shape
    free = np.ones(n, np.bool_)
    dq = np.zeros(n)
    for _ in range(2):
        G = np.empty((m, m))
        ew = np.empty(m)
        for r in range(m):
            wr = 1.0 if r < 3 else ANGLE_WEIGHT
            ew[r] = e[r] * wr
            for c in range(r + 1):
                wc = 1.0 if c < 3 else ANGLE_WEIGHT
                acc = 0.0
                for k in range(n):
                    if free[k]:
                        acc += A[r, k] * A[c, k]
                G[r, c] = G[c, r] = acc * wr * wc
            G[r, r] += lam * lam
        y = _spd_solve(G, ew)
        dq[:] = 0.0
        for r in range(m):
            wr = 1.0 if r < 3 else ANGLE_WEIGHT
            for k in range(n):
                if free[k]:
                    dq[k] += A[r, k] * wr * y[r]
        blocked = False
        for k in range(n):
            if free[k] and ((q[k] <= lower[k] + 1e-9 and dq[k] < 0.0) or (q[k] >= upper[k] - 1e-9 and dq[k] > 0.0)):
                free[k] = False
                blocked = True
        if not blocked:
            break
    return dq


@numba.njit(cache=True)
def _solve_one(target, q0, mode, X_pre, axes, kinds, source, scale, shift, X_post, lower, upper, max_iterations):
    """One Levenberg-Marquardt run from q0: (q, position error, angle error)."""
    n = len(q0)
    q = np.minimum(np.maximum(q0, lower), upper)
    J = np.empty((6, n))
    X = fk_jacobian(q, X_pre, axes, kinds, source, scale, shift, X_post, J)
    e, ep, ea = _errors(X, target, mode)
    cost = ep + ANGLE_WEIGHT * ea
    lam = 0.05
    mark, mark_cost = 0, cost
    for it in range(max_iterations):
        if ep < TOL_POSITION and ea < TOL_ANGLE:
            break
        if it - mark >= STALL_ITERATIONS:
            if cost > (1.0 - STALL_GAIN) * mark_cost:
                break  # under STALL_GAIN better in STALL_ITERATIONS: stuck
            mark, mark_cost = it, cost
        if mode == APPROACH:
            A = np.empty((5, n))
            A[:3] = J[:3]
            Jw = np.ascontiguousarray(J[3:6])
            A[3] = np.ascontiguousarray(X[:3, 0]) @ Jw
            A[4] = np.ascontiguousarray(X[:3, 1]) @ Jw
        else:
            A = J.copy()
        dq = _dls_step(A, e, lam, q, lower, upper)
        big = np.max(np.abs(dq))
        if big > 0.5:
            dq = dq * (0.5 / big)
        q_new = np.minimum(np.maximum(q + dq, lower), upper)
        J_new = np.empty((6, n))
        X_new = fk_jacobian(q_new, X_pre, axes, kinds, source, scale, shift, X_post, J_new)
        e_new, ep_new, ea_new = _errors(X_new, target, mode)
        cost_new = ep_new + ANGLE_WEIGHT * ea_new
        if cost_new < cost:
            q, J, X, e, ep, ea, cost = q_new, J_new, X_new, e_new, ep_new, ea_new, cost_new
            lam = max(lam * 0.5, 1e-4)
        else:
            lam = min(lam * 4.0, 2.0)
            if lam >= 2.0 and cost - cost_new < 1e-12:
                break  # stuck: no descent even with heavy damping
    return q, ep, ea


@numba.njit(parallel=True, cache=True)
def solve_batch(
    targets,
    seeds,
    n_seeds,
    mode,
    X_pre,
    axes,
    kinds,
    source,
    scale,
    shift,
    X_post,
    lower,
    upper,
    max_iterations,
    give_up_after,
    give_up_cost,
):
    """Each target from its starts in order until one converges.

    Args:
        targets: (N, 4, 4) target frames in A.
        seeds: (N, S, n) starts; only the first n_seeds[k] of target k are used.
        n_seeds: (N,) starts per target.
        mode: POSE or APPROACH.
        X_pre: the chain's fixed transforms (KinematicChain), with axes, kinds and X_post.
        axes: the joints' axes.
        kinds: the joints' kinds.
        source: each moving joint's variable, with scale and shift (KinematicChain).
        scale: see source.
        shift: see source.
        X_post: the transform to the TCP.
        lower: the joint limits, with upper.
        upper: the upper joint limits.
        max_iterations: iterations per start at most.
        give_up_after: after this many starts, a target whose best cost (position error plus
            ANGLE_WEIGHT times the angle error) exceeds give_up_cost is left: it is out of reach.
        give_up_cost: see give_up_after.

    Returns:
        (Q (N, n): the converged or best solution, errors (N, 2): position and angle, ok (N,)).
    """
    N, n = targets.shape[0], seeds.shape[2]
    Q = np.empty((N, n))
    errs = np.empty((N, 2))
    ok = np.zeros(N, np.bool_)
    for k in numba.prange(N):
        best = 1e300
        for s in range(n_seeds[k]):
            q, ep, ea = _solve_one(
                np.ascontiguousarray(targets[k]),
                np.ascontiguousarray(seeds[k, s]),
                mode,
                X_pre,
                axes,
                kinds,
                source,
                scale,
                shift,
                X_post,
                lower,
                upper,
                max_iterations,
            )
            c = ep + ANGLE_WEIGHT * ea
            converged = ep < TOL_POSITION and ea < TOL_ANGLE
            if c < best or converged:  # a converged start wins even over a lower cost that did not
                best = c
                Q[k], errs[k, 0], errs[k, 1] = q, ep, ea
            if converged:
                ok[k] = True
                break
            if s + 1 >= give_up_after and best > give_up_cost:
                break
    return Q, errs, ok


class NumericIk:
    """Numeric IK of one chain: forward kinematics, batches of solves, and starts from samples.

    Args:
        chain: the arm's chain.
        n_samples: random configurations whose TCP poses serve as starts (and bound the reach).
        seed: of those samples.
    """

    def __init__(self, chain: KinematicChain, n_samples: int = 200_000, seed: int = 0):
        from scipy.spatial import cKDTree

        self.chain = chain
        self._args = chain.args
        rng = np.random.default_rng(seed)
        self.samples = rng.uniform(chain.lower, chain.upper, (n_samples, chain.n))
        X = self.fk(self.samples)
        self.sample_positions = X[:, :3, 3].copy()
        self.sample_approaches = X[:, :3, 2].copy()
        self._tree = cKDTree(np.hstack([self.sample_positions, 0.1 * self.sample_approaches]))

    def fk(self, Q) -> np.ndarray:
        """(N, 4, 4) TCP poses in A of joint vectors (N, n)."""
        return fk_batch(np.ascontiguousarray(np.atleast_2d(Q), float), *self._args)

    def sample_starts(self, targets: np.ndarray, k: int = 3) -> np.ndarray:
        """(N, k, n) samples whose TCP position and approach are nearest each target's."""
        return self.nearest_samples(targets, k)[0]

    def nearest_samples(self, targets: np.ndarray, k: int = 3) -> tuple[np.ndarray, np.ndarray]:
        """The k samples nearest each target in (position, 0.1 x approach), (N, k, n); the nearest's distance (N,)."""
        T = np.asarray(targets, float).reshape(-1, 4, 4)
        d, idx = self._tree.query(np.hstack([T[:, :3, 3], 0.1 * T[:, :3, 2]]), k=k)
        d = np.asarray(d).reshape(len(T), k)
        return self.samples[np.asarray(idx).reshape(len(T), k)], d[:, 0]

    def solve(
        self,
        targets,
        starts,
        mode: int = POSE,
        max_iterations: int = MAX_ITERATIONS,
        *,
        give_up_after: int = 1_000_000,
        give_up_cost: float = np.inf,
    ):
        """Solves targets (N, 4, 4) from starts (N, S, n); returns (Q, errors, ok) as :func:`solve_batch`."""
        T = np.ascontiguousarray(np.asarray(targets, float).reshape(-1, 4, 4))
        S = np.ascontiguousarray(np.asarray(starts, float).reshape(len(T), -1, self.chain.n))
        counts = np.full(len(T), S.shape[1], np.int64)
        return solve_batch(
            T,
            S,
            counts,
            mode,
            *self._args,
            self.chain.lower,
            self.chain.upper,
            max_iterations,
            give_up_after,
            give_up_cost,
        )
