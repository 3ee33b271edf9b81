"""Where a capability map's frames are: the voxel grid, the sphere points and the rolls."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from arplace_drake.capability_map.config import CapabilityMapConfig
from arplace_drake.frames import rotz


def sphere_points(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly on the sphere (Fibonacci spiral)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)


def point_frames(normals: np.ndarray) -> np.ndarray:
    """(n, 3, 3) reference TCP orientations (roll 0): z along -normal (to the centre)."""
    z = -normals
    a = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = a - np.sum(a * z, axis=1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


@dataclasses.dataclass(frozen=True)
class Layout:
    """Voxel grid and sphere frames of a config."""

    config: CapabilityMapConfig
    extent: float

    @property
    def n_side(self) -> int:
        """Voxels along each edge of the cube."""
        return int(math.ceil(2.0 * self.extent / self.config.voxel_size - 1e-9))

    @property
    def n_voxels(self) -> int:
        """Voxels in the cube."""
        return self.n_side**3

    @property
    def lower(self) -> float:
        """Coordinate of the cube's lower corner along each axis, metres."""
        return -0.5 * self.n_side * self.config.voxel_size

    def centres(self, idx: np.ndarray | None = None) -> np.ndarray:
        """(V, 3) voxel centres in A (all, or those with flat indices idx)."""
        if idx is None:
            idx = np.arange(self.n_voxels)
        ijk = np.stack(np.unravel_index(idx, (self.n_side,) * 3), -1)
        return self.lower + (ijk + 0.5) * self.config.voxel_size

    def voxel_of(self, p: np.ndarray):
        """Flat voxel indices of positions and a mask of those inside the cube."""
        ijk = np.floor((p - self.lower) / self.config.voxel_size).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < self.n_side), axis=-1)
        ijk = np.clip(ijk, 0, self.n_side - 1)
        return (ijk[..., 0] * self.n_side + ijk[..., 1]) * self.n_side + ijk[..., 2], inside

    @property
    def radius(self) -> float:
        """Radius of each voxel's sphere, metres."""
        return 0.5 * self.config.voxel_size

    @property
    def normals(self) -> np.ndarray:
        """(P, 3) unit vectors of the sphere points."""
        return sphere_points(self.config.n_points)

    @property
    def rolls(self) -> np.ndarray:
        """(K,) roll angles about the approach axis, radians."""
        return np.arange(self.config.n_rolls) * (2.0 * math.pi / self.config.n_rolls)

    def frames(self, idx: np.ndarray) -> np.ndarray:
        """(V, P, K, 4, 4) TCP frames in A of the voxels with flat indices idx."""
        c = self.centres(idx)
        n = self.normals
        R = point_frames(n)[:, None] @ rotz(self.rolls)[None]  # (P, K, 3, 3)
        X = np.zeros((len(c), len(n), len(self.rolls), 4, 4))
        X[..., :3, :3] = R[None]
        X[..., :3, 3] = (c[:, None] + self.radius * n[None])[:, :, None]
        X[..., 3, 3] = 1.0
        return X


def resolve_extent(config: CapabilityMapConfig, reach: float) -> float:
    """The half-edge of the map's cube: the config's, or the arm's reach plus a voxel."""
    return config.extent if config.extent > 0 else reach + config.voxel_size
