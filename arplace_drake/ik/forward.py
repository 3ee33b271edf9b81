"""Forward kinematics and the geometric Jacobian of a :class:`~arplace_drake.ik.chain.KinematicChain`, in numba.

The kernels take the chain's arrays (:attr:`KinematicChain.args`): each moving joint i's fixed
transform, axis and kind, and its value ``scale[i] * q[source[i]] + shift[i]`` from the chain's
variables q (a joint that mimics another follows its driver's variable).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from arplace_drake.ik.chain import PRISMATIC


@numba.njit(cache=True, inline="always")
def _rot(axis, q, R):
    """R = rotation about a unit axis by q (Rodrigues), in place."""
    c, s = math.cos(q), math.sin(q)
    x, y, z = axis[0], axis[1], axis[2]
    C = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * C, x * y * C - z * s, x * z * C + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * C + z * s, c + y * y * C, y * z * C - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * C - y * s, z * y * C + x * s, c + z * z * C


@numba.njit(cache=True, inline="always")
def _compose(R, p, R2, p2):
    """(R, p) <- (R, p) (R2, p2), in place.

    Written without BLAS calls: at this size small loops are far faster than a call's overhead.
    """
    t0 = R[0, 0] * p2[0] + R[0, 1] * p2[1] + R[0, 2] * p2[2] + p[0]
    t1 = R[1, 0] * p2[0] + R[1, 1] * p2[1] + R[1, 2] * p2[2] + p[1]
    t2 = R[2, 0] * p2[0] + R[2, 1] * p2[1] + R[2, 2] * p2[2] + p[2]
    p[0], p[1], p[2] = t0, t1, t2
    for r in range(3):
        a0, a1, a2 = R[r, 0], R[r, 1], R[r, 2]
        for c in range(3):
            R[r, c] = a0 * R2[0, c] + a1 * R2[1, c] + a2 * R2[2, c]


@numba.njit(cache=True)
def fk_jacobian(q, X_pre, axes, kinds, source, scale, shift, X_post, J):
    """X_AT at variables q, and its geometric Jacobian (6, n) in A (rows: linear, then angular).

    Moving joint i takes the value scale[i] * q[source[i]] + shift[i] (a follower of a mimic
    coupling; 1, i and 0 for a joint of its own), so its column adds scale[i] times its motion
    to its variable's.
    """
    m = len(kinds)
    R, p = np.eye(3), np.zeros(3)
    M, zero = np.empty((3, 3)), np.zeros(3)
    origins = np.empty((m, 3))
    zs = np.empty((m, 3))
    for i in range(m):
        _compose(R, p, X_pre[i, :3, :3], X_pre[i, :3, 3])
        a = axes[i]
        for r in range(3):
            origins[i, r] = p[r]
            zs[i, r] = R[r, 0] * a[0] + R[r, 1] * a[1] + R[r, 2] * a[2]
        value = scale[i] * q[source[i]] + shift[i]
        if kinds[i] == PRISMATIC:
            for r in range(3):
                p[r] += zs[i, r] * value
        else:
            _rot(a, value, M)
            _compose(R, p, M, zero)
    _compose(R, p, X_post[:3, :3], X_post[:3, 3])
    J[:, :] = 0.0
    for i in range(m):
        z, c, k = zs[i], scale[i], source[i]
        if kinds[i] == PRISMATIC:
            J[0, k] += c * z[0]
            J[1, k] += c * z[1]
            J[2, k] += c * z[2]
        else:
            d0, d1, d2 = p[0] - origins[i, 0], p[1] - origins[i, 1], p[2] - origins[i, 2]
            J[0, k] += c * (z[1] * d2 - z[2] * d1)
            J[1, k] += c * (z[2] * d0 - z[0] * d2)
            J[2, k] += c * (z[0] * d1 - z[1] * d0)
            J[3, k] += c * z[0]
            J[4, k] += c * z[1]
            J[5, k] += c * z[2]
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, p
    return X


@numba.njit(cache=True)
def _fk(q, X_pre, axes, kinds, source, scale, shift, X_post):
    J = np.empty((6, len(q)))
    return fk_jacobian(q, X_pre, axes, kinds, source, scale, shift, X_post, J)


@numba.njit(parallel=True, cache=True)
def fk_batch(Q, X_pre, axes, kinds, source, scale, shift, X_post):
    """(N, 4, 4) TCP poses in A of variables Q (N, n) (the arrays: :attr:`KinematicChain.args`)."""
    out = np.empty((Q.shape[0], 4, 4))
    for k in numba.prange(Q.shape[0]):
        out[k] = _fk(Q[k], X_pre, axes, kinds, source, scale, shift, X_post)
    return out
