"""Goal rules: where the base should go, from an ARPLACE map or by the FIXED rule (§VII)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt

from arplace_drake import frames
from arplace_drake.config import TABLE_SIZE, TablePose
from arplace_drake.grid import Grid2D


def arm_to_use(grid: Grid2D, xy) -> np.ndarray:
    """The arm to use from each position.

    For a map of several arms, the index of the arm most likely to succeed alone from
    each position (N, 2) (ties: the first arm); 0 for a one-arm map.
    """
    ij, inside = grid.index_of(xy)
    if grid.arm_values is None:
        return np.zeros(len(ij), int)
    ij = np.clip(ij, 0, np.array(grid.shape) - 1)
    return np.argmax([v[ij[:, 0], ij[:, 1]] for v in grid.arm_values], axis=0)


def arplace_goal(grid: Grid2D) -> np.ndarray:
    """The most probable cell's centre (x, y).

    Ties (a certain cup gives a whole region of probability 1) go to the tied cell deepest
    inside the tied region, farthest from any less probable cell, and then to the lowest
    flat index: the edge of a region is where a small error of the base turns into failure.
    """
    top = grid.values >= grid.values.max() - 1e-12
    depth = distance_transform_edt(np.pad(top, 1))[1:-1, 1:-1]
    i, j = np.unravel_index(int(np.argmax(np.where(top, depth, -1.0))), grid.shape)
    return grid.centres()[i, j]


# FIXED (§VII): the paper's hand-coded goal, always the same offset from the believed cup
# (table-top frame, metres), moved back so that the base keeps clear of the table edge.
FIXED_OFFSET = (-0.1, -0.55)
FIXED_EDGE_CLEARANCE = 0.30       # base centre to the robot-side table edge, metres


def fixed_goal(cup_mean, table: TablePose | None = None) -> np.ndarray:
    """FIXED's base goal (x, y) in the world for a believed cup (x, y) on the table top."""
    table = table or TablePose()
    x, y = np.asarray(cup_mean, float) + FIXED_OFFSET
    y = min(y, -TABLE_SIZE[1] / 2 - FIXED_EDGE_CLEARANCE)
    return frames.X_WO(table, (x, y))[:2, 3]
