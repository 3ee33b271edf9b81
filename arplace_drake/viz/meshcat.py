"""Drawing the project's artefacts in Drake's Meshcat."""

from __future__ import annotations

import matplotlib
import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud


def AddCapabilityMapToMeshcat(meshcat: Meshcat, cmap, *, X_WA: RigidTransform | None = None,
                              path: str = "capability_map", min_index: float = 1e-9,
                              point_size: float = 0.03) -> None:
    """Draws the reachability spheres as points coloured by D (Fig. 5/6), as the PNG
    slices: red high, blue low.

    Args:
        meshcat: where to draw.
        cmap: a CapabilityMap.
        X_WA: the arm mount's pose in the world (identity when None).
        path: the Meshcat path.
        min_index: leave out voxels with D below this (percent).
        point_size: drawn size of a sphere, metres.
    """
    D = cmap.reachability_index
    keep = D >= min_index
    p = cmap.voxel_centres()[keep]
    if X_WA is not None:
        p = p @ X_WA.rotation().matrix().T + X_WA.translation()
    colours = matplotlib.colormaps["jet"](D[keep] / 100.0)[:, :3]
    cloud = PointCloud(len(p), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = p.T
    cloud.mutable_rgbs()[:] = (255 * colours.T).astype(np.uint8)
    meshcat.SetObject(path, cloud, point_size=point_size)
