"""The query kernel: interpolated reachability of many poses (numba), and the direction table."""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.spatial import cKDTree


@numba.njit(parallel=True, cache=True, fastmath=False)
def interpolated_kernel(X, lower, voxel, n, radius, masks2, P, K, lut, normals, ref_x, ref_y):
    """The interpolated pose query for poses X (N, 4, 4).

    See :meth:`arplace_drake.capability_map.map.CapabilityMap.is_reachable`.
    """
    N = X.shape[0]
    out = np.zeros(N, np.bool_)
    n_z, n_phi, k_nn = lut.shape
    two_pi = 2.0 * math.pi
    for q in numba.prange(N):
        zx, zy, zz = X[q, 0, 2], X[q, 1, 2], X[q, 2, 2]
        xx, xy, xz = X[q, 0, 0], X[q, 1, 0], X[q, 2, 0]
        gx = (X[q, 0, 3] + radius * zx - lower) / voxel - 0.5
        gy = (X[q, 1, 3] + radius * zy - lower) / voxel - 0.5
        gz = (X[q, 2, 3] + radius * zz - lower) / voxel - 0.5
        ix, iy, iz = int(math.floor(gx)), int(math.floor(gy)), int(math.floor(gz))
        fx, fy, fz = gx - ix, gy - iy, gz - iz
        # Nearest sphere points to d = -z (unit), from the table over (cos polar, azimuth).
        dn = math.sqrt(zx * zx + zy * zy + zz * zz)
        dx, dy, dz = -zx / dn, -zy / dn, -zz / dn
        jz = min(max(int((dz + 1.0) * (n_z / 2.0)), 0), n_z - 1)
        jp = min(max(int((math.atan2(dy, dx) + math.pi) * (n_phi / two_pi)), 0), n_phi - 1)
        wsum = 0.0
        value = 0.0
        for j in range(k_nn):
            p = lut[jz, jp, j]
            cx, cy, cz = normals[p, 0] - dx, normals[p, 1] - dy, normals[p, 2] - dz
            w_dir = 1.0 / (math.sqrt(cx * cx + cy * cy + cz * cz) + 1e-3)
            wsum += w_dir
            u = math.atan2(
                xx * ref_y[p, 0] + xy * ref_y[p, 1] + xz * ref_y[p, 2],
                xx * ref_x[p, 0] + xy * ref_x[p, 1] + xz * ref_x[p, 2],
            ) * (K / two_pi)
            k0f = math.floor(u)
            fr = u - k0f
            k0 = int(k0f) % K
            acc = 0.0
            for a in range(2):
                vx = ix + a
                if vx < 0 or vx >= n:
                    continue
                wa = fx if a else 1.0 - fx
                for b in range(2):
                    vy = iy + b
                    if vy < 0 or vy >= n:
                        continue
                    wb = wa * (fy if b else 1.0 - fy)
                    for c in range(2):
                        vz = iz + c
                        if vz < 0 or vz >= n:
                            continue
                        w = wb * (fz if c else 1.0 - fz)
                        pair = (masks2[((vx * n + vy) * n + vz) * P + p] >> k0) & 3
                        acc += w * ((pair & 1) * (1.0 - fr) + (pair >> 1) * fr)
            value += w_dir * acc
        out[q] = value >= 0.5 * wsum
    return out


class DirectionLookup:
    """The k sphere points nearest unit directions, by a table over (cos polar, azimuth).

    Cells of the table hold the points nearest the cell centre, nearest first; near the
    border between two points' regions this can swap neighbours, an error far below the
    points' spacing.
    """

    def __init__(self, normals: np.ndarray, k: int = 4, n_z: int = 256, n_phi: int = 512):
        self.n_z, self.n_phi = n_z, n_phi
        zc = -1.0 + (np.arange(n_z) + 0.5) * (2.0 / n_z)
        pc = -math.pi + (np.arange(n_phi) + 0.5) * (2.0 * math.pi / n_phi)
        Z, PH = np.meshgrid(zc, pc, indexing="ij")
        r = np.sqrt(1.0 - Z * Z)
        dirs = np.stack([r * np.cos(PH), r * np.sin(PH), Z], -1).reshape(-1, 3)
        k = min(k, len(normals))
        nn = cKDTree(normals).query(dirs, k=k)[1]
        self.table = np.asarray(nn, np.int64).reshape(n_z, n_phi, k)

    def __call__(self, d: np.ndarray) -> np.ndarray:
        """Indices (N, k) of the sphere points nearest directions d (N, 3), nearest first."""
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        iz = np.clip(((d[:, 2] + 1.0) * (self.n_z / 2.0)).astype(np.int64), 0, self.n_z - 1)
        ip = np.clip(
            ((np.arctan2(d[:, 1], d[:, 0]) + math.pi) * (self.n_phi / (2 * math.pi))).astype(np.int64),
            0,
            self.n_phi - 1,
        )
        return self.table[iz, ip]
