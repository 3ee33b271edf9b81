"""A regular 2-D grid of values over positions in the world's floor plane.

Used for the inverse capability map (Fig. 7) and the ARPLACE probability map (Fig. 12):
``values[i, j]`` belongs to the cell whose centre is
``origin + ((i + 0.5) * cell_size, (j + 0.5) * cell_size)``.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class Grid2D:
    """Values on square cells; x along the first index, y along the second."""

    # World (x, y) of the corner of cell (0, 0), metres.
    origin: tuple[float, float]
    # Side of a cell, metres.
    cell_size: float
    # (nx, ny) array of values.
    values: np.ndarray

    @classmethod
    def covering(cls, lower, upper, cell_size: float, fill=0.0, dtype=float) -> "Grid2D":
        """An empty grid covering the box [lower, upper] (x, y)."""
        if not cell_size > 0:
            raise ValueError(f"cell size must be positive, not {cell_size}")
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        n = np.maximum(np.ceil((upper - lower) / cell_size - 1e-9).astype(int), 1)
        return cls(tuple(lower), float(cell_size), np.full(tuple(n), fill, dtype=dtype))

    @property
    def shape(self) -> tuple[int, int]:
        """(nx, ny), the number of cells along x and y."""
        return self.values.shape

    def centres(self) -> np.ndarray:
        """(nx, ny, 2) cell centres in the world."""
        nx, ny = self.shape
        x = self.origin[0] + (np.arange(nx) + 0.5) * self.cell_size
        y = self.origin[1] + (np.arange(ny) + 0.5) * self.cell_size
        return np.stack(np.meshgrid(x, y, indexing="ij"), -1)

    def index_of(self, xy: np.ndarray):
        """Cell indices (N, 2) of points and a mask of those inside the grid."""
        xy = np.atleast_2d(np.asarray(xy, float))
        ij = np.floor((xy - np.asarray(self.origin)) / self.cell_size).astype(int)
        inside = np.all((ij >= 0) & (ij < np.asarray(self.shape)), axis=1)
        return ij, inside

    def value_at(self, xy: np.ndarray, outside=0.0) -> np.ndarray:
        """Values of the cells holding the points (``outside`` for points off the grid)."""
        ij, inside = self.index_of(xy)
        out = np.full(len(ij), outside, dtype=self.values.dtype)
        out[inside] = self.values[ij[inside, 0], ij[inside, 1]]
        return out
