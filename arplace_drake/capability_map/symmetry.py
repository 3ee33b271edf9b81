"""A turning arm's map from one row of voxel columns: its reach is the same at every turn of the base.

An arm that turns its base as it reaches (a config's ``turn_frame``) has the turn about A's z
axis, through A's origin and over a full circle, as its first joint, and its whole model turns
with it. So a frame X is reachable, and clear of the model itself, exactly when Rz(a) X is, for
every angle a: the map is a function of a voxel's distance from the axis and height alone.

The builder then solves only the slab (:func:`slab`): the row of voxel columns whose centres lie
on the line y = y0, x >= 0 (y0 the centre nearest the axis, half a voxel from it). Every other
voxel's frames are turned about the axis until the voxel's centre lies on that line, at its own
distance from the axis, and read there by the map's interpolated pose query
(:func:`fill_by_turn`): between the two columns either side in x (the distance), the four sphere
points and two rolls nearest in orientation, but not across rows, so no frame is blurred along
the turn. A filled frame is that interpolation, not a solve of its own; README compares such a
map with one that solves every voxel.
"""

from __future__ import annotations

import numpy as np

from arplace_drake.capability_map.layout import Layout
from arplace_drake.capability_map.map import CapabilityMap
from arplace_drake.frames import rotz

# Voxels whose frames are turned and queried at once (their frames take about 0.3 MB each).
BATCH_VOXELS = 256


def _row(layout: Layout) -> tuple[int, float]:
    """The slab's row index in y and its centres' y, metres: the row nearest the axis, y >= 0."""
    j = layout.n_side // 2
    return j, layout.lower + (j + 0.5) * layout.config.voxel_size


def slab(layout: Layout) -> np.ndarray:
    """(V,) bool: the voxels a turned frame's interpolation reads (the row y = y0, from the axis out)."""
    n = layout.n_side
    j0, _ = _row(layout)
    i, j, _ = np.unravel_index(np.arange(layout.n_voxels), (n,) * 3)
    return (j == j0) & (i >= (n - 1) // 2)  # a column nearer the axis than any turned centre, for rounding


def slab_chunks(layout: Layout, chunk_voxels: int) -> list[np.ndarray]:
    """The slab as runs of adjacent voxels (along z), at most ``chunk_voxels`` long."""
    n = layout.n_side
    columns = np.flatnonzero(slab(layout)[::n]) * n  # the first voxel of each slab column
    step = max(1, min(chunk_voxels, n))
    return [np.arange(c + s, c + min(s + step, n)) for c in columns for s in range(0, n, step)]


def _slab_x(layout: Layout, centres: np.ndarray) -> np.ndarray:
    """(N,) x of each centre turned onto the slab's line y = y0, x >= 0 (its distance from the axis kept)."""
    _, y0 = _row(layout)
    return np.sqrt(np.maximum(centres[:, 0] ** 2 + centres[:, 1] ** 2 - y0 * y0, 0.0))


def turn_onto_slab(layout: Layout, centres: np.ndarray) -> np.ndarray:
    """(N,) angles about z that bring each centre onto the slab's line y = y0, x >= 0, at its distance."""
    _, y0 = _row(layout)
    y = np.minimum(y0, np.hypot(centres[:, 0], centres[:, 1]))
    return np.arctan2(y, _slab_x(layout, centres)) - np.arctan2(centres[:, 1], centres[:, 0])


def fill_by_turn(config, extent: float, bits: np.ndarray) -> None:
    """Fills the frames of every voxel off the slab (bits (V, P, K), solved on the slab) in place."""
    layout = Layout(config, extent)
    n = layout.n_side
    on_slab = slab(layout)
    query = CapabilityMap(config, np.packbits(bits.reshape(-1)), digest="", build_seconds=0.0, extent=extent)
    # A voxel is filled only when a slab voxel its turned centre reads (the columns either side,
    # a voxel up or down for rounding) holds a reachable frame.
    j0, _ = _row(layout)
    radial = bits.any(axis=(1, 2)).reshape(n, n, n)[:, j0].copy()  # (x index, z index)
    below = radial.copy()
    radial[:, 1:] |= below[:, :-1]
    radial[:, :-1] |= below[:, 1:]
    centres = layout.centres()
    ix = np.floor((_slab_x(layout, centres) - layout.lower) / config.voxel_size - 0.5).astype(np.int64)
    iz = np.unravel_index(np.arange(layout.n_voxels), (n,) * 3)[2]
    near = np.zeros(layout.n_voxels, bool)
    for d in (0, 1):
        near |= (ix + d < n) & radial[np.clip(ix + d, 0, n - 1), iz]
    todo = np.flatnonzero(near & ~on_slab)
    P, K = config.n_points, config.n_rolls
    for s in range(0, len(todo), BATCH_VOXELS):
        idx = todo[s : s + BATCH_VOXELS]
        X = layout.frames(idx)  # (B, P, K, 4, 4)
        X[..., :3, :] = rotz(turn_onto_slab(layout, centres[idx]))[:, None, None] @ X[..., :3, :]
        bits[idx] = query.is_reachable(X.reshape(-1, 4, 4)).reshape(len(idx), P, K)
