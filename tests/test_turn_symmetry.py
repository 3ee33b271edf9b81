"""A turning arm's map solved on one slab and filled by turning (capability_map/symmetry.py).

References: a brute-force walk of every voxel's interpolation stencil (the slab must hold every
voxel a turned frame reads), and a reachable set written down in closed form that is the same at
every turn (the filled map must agree with it off the slab as well as on it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arplace_drake.capability_map import CapabilityMap, CapabilityMapConfig, Layout
from arplace_drake.capability_map.symmetry import fill_by_turn, slab, slab_chunks, turn_onto_slab
from arplace_drake.frames import rotz


@pytest.mark.parametrize("extent", [0.3, 0.275])  # 12 voxels a side (no centre on the axis), 11 (one on it)
def test_the_slab_holds_every_voxel_a_turned_frame_reads(extent):
    config = CapabilityMapConfig(voxel_size=0.05, n_points=8, n_rolls=2)
    L = Layout(config, extent)
    n = L.n_side
    on = slab(L)
    assert n == round(2 * extent / 0.05)
    # Every voxel's centre turned by turn_onto_slab keeps its distance from the axis and height ...
    c = L.centres()
    a = turn_onto_slab(L, c)
    turned = np.einsum("nij,nj->ni", rotz(a), c)
    assert np.allclose(np.hypot(turned[:, 0], turned[:, 1]), np.hypot(c[:, 0], c[:, 1]))
    assert np.allclose(turned[:, 2], c[:, 2]) and (turned[:, 0] >= 0).all()
    # ... and lands on one row of centres (y = 0 with a centre on the axis, else half a voxel).
    assert np.allclose(turned[:, 1], 0.0 if n % 2 else 0.025)
    # The interpolation there reads only slab voxels: every voxel with a nonzero trilinear weight.
    g = (turned - L.lower) / config.voxel_size - 0.5
    i0 = np.floor(g + 1e-9).astype(int)
    f = np.where(np.abs(g - np.rint(g)) < 1e-9, 0.0, g - i0)
    needed = set()
    for corner in np.ndindex(2, 2, 2):
        ijk = i0 + corner
        w = np.prod(np.where(corner, f, 1.0 - f), axis=1)
        ok = (w > 1e-9) & np.all((ijk >= 0) & (ijk < n), axis=1)
        needed |= set(((ijk[ok, 0] * n + ijk[ok, 1]) * n + ijk[ok, 2]).tolist())
    assert needed <= set(np.flatnonzero(on).tolist())
    # ... a single row of columns from the axis outwards (one column more, for rounding).
    assert on.sum() == (n - (n - 1) // 2) * n
    # Its chunks are runs along z that cover it once.
    chunks = slab_chunks(L, 5)
    assert all(np.all(np.diff(ch) == 1) and len(ch) <= 5 for ch in chunks)
    assert sorted(np.concatenate(chunks).tolist()) == np.flatnonzero(on).tolist()


def _symmetric_truth(X: np.ndarray) -> np.ndarray:
    """A reachable set the same at every turn about z: a ring at mid height, approached from outside."""
    p, approach, x_axis = X[..., :3, 3], X[..., :3, 2], X[..., :3, 0]
    r = np.hypot(p[..., 0], p[..., 1])
    radial = np.stack([p[..., 0], p[..., 1]], -1) / np.maximum(r, 1e-9)[..., None]
    inward = -(approach[..., 0] * radial[..., 0] + approach[..., 1] * radial[..., 1])
    return (0.2 < r) & (r < 0.5) & (np.abs(p[..., 2]) < 0.3) & (inward > 0.3) & (x_axis[..., 2] > -0.5)


def _scores(answer, truth):
    return np.mean(answer == truth), answer[truth].mean(), truth[answer].mean()  # agreement, recall, precision


def test_a_turned_fill_is_as_good_as_a_map_solved_everywhere_read_between_its_frames():
    config = CapabilityMapConfig(voxel_size=0.05, n_points=60, n_rolls=6)
    L = Layout(config, 0.55)
    frames = L.frames(np.arange(L.n_voxels))
    truth = _symmetric_truth(frames)  # (V, P, K)
    on = slab(L)
    bits = np.where(on[:, None, None], truth, False)
    fill_by_turn(config, 0.55, bits)
    assert np.array_equal(bits[on], truth[on])  # the solved slab is kept as it is
    off = ~on
    assert truth[off].sum() > 100_000 and bits[off].sum() > 100_000  # it fills, and there is much to fill
    agree, recall, precision = _scores(bits[off], truth[off])
    # The reference: the map with every voxel's true bits, asked for the same frames turned off its
    # own samples (what a filled frame is: the slab read between its samples).
    full = CapabilityMap(config, np.packbits(truth.reshape(-1)), digest="", build_seconds=0.0, extent=0.55)
    for angle in (0.37, 1.0):
        X = frames[off].copy()
        X[..., :3, :] = rotz(angle) @ X[..., :3, :]
        t = _symmetric_truth(X)
        ref = _scores(full.is_reachable(X.reshape(-1, 4, 4)).reshape(t.shape), t)
        assert agree > ref[0] - 0.003 and recall > ref[1] - 0.02 and precision > ref[2] - 0.05, (angle, ref)
    # ... in every sector of turns alike, not only near the grid's own axes.
    c = L.centres()
    sector = np.floor((np.arctan2(c[:, 1], c[:, 0]) + math.pi) / (math.pi / 4)).astype(int) % 8
    for k in range(8):
        v = off & (sector == k)
        assert bits[v][truth[v]].mean() > 0.8, k


def test_the_symmetry_is_part_of_a_turning_maps_hash_only():
    plain = CapabilityMapConfig(backend="numeric", arm_model="a.urdf", arm_joints=["j"])
    assert "turn_symmetry" not in plain.map_key()
    assert plain.map_key() == CapabilityMapConfig(**{**plain.__dict__, "turn_symmetry": False}).map_key()
    turning = CapabilityMapConfig(**{**plain.__dict__, "turn_frame": "base_link", "arm_joints": ["turn", "j"]})
    assert turning.turns_symmetric and turning.map_key()["turn_symmetry"] is True
    solved = CapabilityMapConfig(**{**turning.__dict__, "turn_symmetry": False})
    assert not solved.turns_symmetric and "turn_symmetry" not in solved.map_key()
