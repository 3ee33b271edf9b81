"""The capability map: reachability bits of TCP frames around the arm mount, and their queries."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import pathlib

import numpy as np

from arplace_drake.capability_map.config import (
    FORMAT_VERSION,
    MAX_EXTENT,
    CapabilityMapConfig,
    CapabilityMapError,
    map_hash,
)
from arplace_drake.capability_map.kernel import DirectionLookup, interpolated_kernel
from arplace_drake.capability_map.layout import Layout, point_frames
from arplace_drake.errors import ConfigError, reason, shown
from arplace_drake.files import FileError, atomic_write, read_npz
from arplace_drake.frames import rotz
from arplace_drake.grid import Grid2D

# The metadata member of a map file is at most this large, bytes.
MAX_META_BYTES = 1_000_000


class CapabilityMap:
    """Reachability of TCP frames around the arm mount; see the module docstring.

    Build with :func:`arplace_drake.capability_map.builder.build`, or read with :meth:`load`. Bits are stored packed,
    ``bits[voxel, point, roll]`` in C order.
    """

    def __init__(
        self, config: CapabilityMapConfig, packed: np.ndarray, *, digest: str, build_seconds: float, extent: float
    ):
        self.config = config
        self._layout = Layout(config, extent)
        self._packed = packed
        self.hash = digest
        self.build_seconds = float(build_seconds)
        n = self._layout.n_voxels * config.n_points * config.n_rolls
        if packed.dtype != np.uint8 or packed.size != (n + 7) // 8:
            raise CapabilityMapError(f"bit array has {packed.size} bytes, expected {(n + 7) // 8}")
        self._R_ref = point_frames(self._layout.normals)
        bits = self._bits()
        if config.n_rolls > 16:
            raise CapabilityMapError(f"n_rolls = {config.n_rolls}: queries support at most 16 rolls")
        # Bits of all rolls of a sphere point in one word, for fast queries.
        self._roll_masks = np.zeros(bits.shape[:2], np.uint16)
        for k in range(config.n_rolls):
            self._roll_masks |= bits[:, :, k].astype(np.uint16) << np.uint16(k)
        self._roll_masks2 = self._roll_masks.astype(np.uint32) * np.uint32(1 + (1 << config.n_rolls))
        self.reachability_index = 100.0 * bits.any(axis=2).mean(axis=1)
        del bits
        self._normals = self._layout.normals
        self._roll_masks2 = self._roll_masks2.reshape(-1)
        self._lut = DirectionLookup(self._layout.normals)

    # -- persistence ----------------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> None:
        """Writes the map to one .npz file, atomically (a temporary file, then a rename)."""
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "format_version": FORMAT_VERSION,
            "config": dataclasses.asdict(self.config),
            "hash": self.hash,
            "build_seconds": self.build_seconds,
            "extent": self._layout.extent,
        }
        buf = io.BytesIO()
        np.savez_compressed(buf, packed=self._packed, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
        atomic_write(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike, *, check_hash: bool = True) -> "CapabilityMap":
        """Reads a map written by :meth:`save`.

        Args:
            path: the .npz file.
            check_hash: refuse a map whose arm model or config no longer matches the files
                on disk (the map would answer for another arm).

        Raises:
            CapabilityMapError: the file is missing, corrupted, truncated, of another format
                version, or (with check_hash) for another model.
        """
        path = pathlib.Path(path)
        try:
            meta = json.loads(read_npz(path, "capability map", {"meta": MAX_META_BYTES})["meta"].tobytes().decode())
            config = CapabilityMapConfig(**meta["config"]).validate()
            version, digest = meta["format_version"], meta["hash"]
            build_seconds, extent = float(meta["build_seconds"]), float(meta["extent"])
            if not 0 < extent <= MAX_EXTENT:
                raise ValueError(f"extent {shown(extent)} is out of range")
            n_bits = Layout(config, extent).n_voxels * config.n_points * config.n_rolls
            packed = read_npz(path, "capability map", {"packed": (n_bits + 7) // 8 + 1024})["packed"]
        except FileError as e:
            raise CapabilityMapError(str(e)) from None
        except Exception as e:  # zipfile, zlib and numpy raise many kinds on damaged bytes
            raise CapabilityMapError(
                f"{path} is not a readable capability map (corrupted or truncated?): {type(e).__name__}: {reason(e)}"
            ) from None
        if version != FORMAT_VERSION:
            raise CapabilityMapError(f"{path} has format version {shown(version)}; this code reads {FORMAT_VERSION}")
        if check_hash:
            try:
                current = map_hash(config, trusted=False)
            except ConfigError as e:
                raise CapabilityMapError(f"{path}: {e}") from None
            if current != digest:
                raise CapabilityMapError(
                    f"{path} was built for another arm model or config (hash {shown(digest)[:14]}, the current "
                    f"files give {current[:12]}); rebuild it with `arplace capmap build`"
                )
        return cls(config, packed, digest=digest, build_seconds=build_seconds, extent=extent)

    def use_config(self, config: CapabilityMapConfig) -> "CapabilityMap":
        """This map under config, a config of the same map (same hash) naming its model's files elsewhere."""
        self.config, self._layout = config, Layout(config, self._layout.extent)
        return self

    # -- queries ----------------------------------------------------------------------------

    def _bits(self) -> np.ndarray:
        L = self._layout
        n = L.n_voxels * self.config.n_points * self.config.n_rolls
        return (
            np.unpackbits(self._packed, count=n)
            .astype(bool)
            .reshape(L.n_voxels, self.config.n_points, self.config.n_rolls)
        )

    def is_reachable(self, X_AT: np.ndarray, *, interpolate: bool = True) -> np.ndarray:
        """Reachability of TCP poses in A, read off the map.

        The sphere whose frames match a pose best has its centre at c = p + r z_T (a frame
        sits on its sphere with its z axis pointing to the centre). With ``interpolate``
        (the default) the answer is the map's bits interpolated at the pose and thresholded
        at 1/2: trilinear over the 8 voxels around c, inverse-distance over the 4 sphere
        points nearest the direction -z_T, linear over the 2 nearest rolls. Without it, the
        bit of the nearest voxel, sphere point and roll. Interpolating places the boundary
        of the reachable set between the map's samples; on random workspace poses it agrees
        with exact IK on 98.0 % of poses at 5 cm, against 95.1 % for the nearest frame
        (``scripts/bench_capability_map.py``).

        Args:
            X_AT: (N, 4, 4) poses (or one 4x4).
            interpolate: interpolate between the map's frames.

        Returns:
            (N,) bool; False outside the map's cube.
        """
        X = np.asarray(X_AT, float).reshape(-1, 4, 4)
        if interpolate:
            return self._query_interpolated(X)
        out = np.empty(len(X), bool)
        step = 1 << 15
        for s in range(0, len(X), step):
            out[s : s + step] = self._query_nearest(X[s : s + step])
        return out

    def _roll_coordinate(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Roll of TCP x axes about sphere points p, in units of the roll step."""
        R = self._R_ref[p]
        roll = np.arctan2(np.einsum("...i,...i->...", x, R[..., :, 1]), np.einsum("...i,...i->...", x, R[..., :, 0]))
        return roll * (self.config.n_rolls / (2.0 * math.pi))

    def _query_nearest(self, X: np.ndarray) -> np.ndarray:
        z = X[:, :3, 2]
        v, inside = self._layout.voxel_of(X[:, :3, 3] + self._layout.radius * z)
        p = self._lut(-z)[:, 0]
        k = np.rint(self._roll_coordinate(X[:, :3, 0], p)).astype(np.int64) % self.config.n_rolls
        return inside & ((self._roll_masks[v, p] >> k.astype(np.uint16)) & 1 == 1)

    def _query_interpolated(self, X: np.ndarray) -> np.ndarray:
        L = self._layout
        return interpolated_kernel(
            np.ascontiguousarray(X, dtype=np.float64),
            L.lower,
            L.config.voxel_size,
            L.n_side,
            L.radius,
            self._roll_masks2,
            self.config.n_points,
            self.config.n_rolls,
            self._lut.table,
            self._normals,
            self._R_ref[:, :, 0].copy(),
            self._R_ref[:, :, 1].copy(),
        )

    def is_position_reachable(self, p_AT: np.ndarray) -> np.ndarray:
        """§V-A's query: does the voxel holding each position have a reachable sphere point?

        Args:
            p_AT: (N, 3) positions in A (or one 3-vector).
        """
        p = np.asarray(p_AT, float).reshape(-1, 3)
        v, inside = self._layout.voxel_of(p)
        return inside & (self.reachability_index[v] > 0)

    def index_at(self, p_AT: np.ndarray) -> np.ndarray:
        """The reachability index D (percent) at positions in A.

        The reachability index D (percent) at positions (N, 3) in A, trilinear between voxel
        centres (0 outside the cube).
        """
        L = self._layout
        p = np.asarray(p_AT, float).reshape(-1, 3)
        D = self.reachability_index.reshape((L.n_side,) * 3)
        g = (p - L.lower) / L.config.voxel_size - 0.5
        i0 = np.floor(g).astype(int)
        f = g - i0
        out = np.zeros(len(p))
        for corner in np.ndindex(2, 2, 2):
            ijk = i0 + corner
            w = np.prod(np.where(corner, f, 1.0 - f), axis=1)
            inside = np.all((ijk >= 0) & (ijk < L.n_side), axis=1)
            out[inside] += w[inside] * D[tuple(ijk[inside].T)]
        return out

    def voxel_centres(self) -> np.ndarray:
        """(V, 3) voxel centres in A, in the order of :attr:`reachability_index`."""
        return self._layout.centres()

    def base_placements(
        self,
        X_WO: np.ndarray,
        X_BA: np.ndarray,
        X_OT: np.ndarray,
        *,
        lower=(-1.2, -1.2),
        upper=(1.2, 1.2),
        cell_size: float = 0.025,
        mode: str = "pose",
        base_radius: float = 0.0,
    ) -> Grid2D:
        """Fig. 7: from which base positions, facing the cup, is a grasp reachable?

        Args:
            X_WO: 4x4 pose of the cup in the world.
            X_BA: 4x4 pose of the arm mount in the base frame.
            X_OT: (G, 4, 4) equivalent grasp poses of the TCP in the cup frame; a base
                position counts when any of them is reachable.
            lower: the grid box's lower corner relative to the cup (x, y), metres.
            upper: its upper corner.
            cell_size: grid resolution, metres.
            mode: "pose" (the full grasp frame) or "position" (§V-A: the grasp position only).
            base_radius: leave out cells closer to the cup than this (the base would stand on it).

        Returns:
            A grid in world coordinates with 1.0 where the grasp is reachable.
        """
        if mode not in ("pose", "position"):
            raise ValueError(f"mode must be 'pose' or 'position', not {mode!r}")
        X_WO = np.asarray(X_WO, float)
        o = X_WO[:2, 3]
        grid = Grid2D.covering(o + np.asarray(lower), o + np.asarray(upper), cell_size)
        xy = grid.centres().reshape(-1, 2)
        reach = self.reachable_from_bases(xy, X_WO, X_BA, X_OT, mode=mode)
        reach &= np.linalg.norm(xy - o, axis=1) >= base_radius
        grid.values = reach.reshape(grid.shape).astype(float)
        return grid

    def reachable_from_bases(
        self,
        xy: np.ndarray,
        X_WO: np.ndarray,
        X_BA: np.ndarray,
        X_OT: np.ndarray,
        *,
        mode: str = "pose",
        heading_offset: np.ndarray | float = 0.0,
        per_pose: bool = False,
    ) -> np.ndarray:
        """Reachability of a grasp from base positions xy (N, 2) facing the cup.

        (N,): any of the G poses X_OT reachable from each position; with ``per_pose``, (N, G): each.
        """
        xy = np.atleast_2d(np.asarray(xy, float))
        X_WT = np.asarray(X_WO, float) @ np.asarray(X_OT, float).reshape(-1, 4, 4)  # (G, 4, 4)
        d = X_WO[:2, 3] - xy
        theta = np.arctan2(d[:, 1], d[:, 0]) + heading_offset
        X_WB = np.zeros((len(xy), 4, 4))
        X_WB[:, :3, :3] = rotz(theta)
        X_WB[:, :2, 3] = xy
        X_WB[:, 3, 3] = 1.0
        X_AW = np.linalg.inv(X_WB @ np.asarray(X_BA, float))
        X_AT = X_AW[:, None] @ X_WT[None]  # (N, G, 4, 4)
        if mode == "position":
            bits = self.is_position_reachable(X_AT[..., :3, 3].reshape(-1, 3)).reshape(len(xy), -1)
        else:
            bits = self.is_reachable(X_AT.reshape(-1, 4, 4)).reshape(len(xy), -1)
        return bits if per_pose else bits.any(1)

    def info(self) -> dict:
        """Size, D_max and where the best voxels are."""
        D = self.reachability_index
        best = self.voxel_centres()[D >= D.max() - 1e-9]
        return {
            "voxels": int(self._layout.n_voxels),
            "voxels_reachable": int((D > 0).sum()),
            "voxel_size": self.config.voxel_size,
            "n_points": self.config.n_points,
            "n_rolls": self.config.n_rolls,
            "backend": self.config.backend,
            "d_max": float(D.max()),
            "d_mean_reachable": float(D[D > 0].mean()) if (D > 0).any() else 0.0,
            "d_max_region_centre": [round(float(v), 3) for v in best.mean(axis=0)],
            "d_max_region_distance": round(float(np.linalg.norm(best, axis=1).mean()), 3),
            "build_seconds": round(self.build_seconds, 2),
            "hash": self.hash,
        }
