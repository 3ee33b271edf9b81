"""Property-based tests (hypothesis) of the pure parts: correspondence, map, hull distance, capability map."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from arplace_drake import capability_map as cm
from arplace_drake import kinematics
from arplace_drake import probability_map as arplace
from arplace_drake.grid import Grid2D
from arplace_drake.humans import hull_distance
from arplace_drake.learning.pdm import align, resample_closed

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def star_polygons(draw, n_min=5, n_max=30):
    """Closed, simple (star-shaped) polygons: sorted angles, positive radii, a centre."""
    n = draw(st.integers(n_min, n_max))
    gaps = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n)))  # angular steps
    ang = draw(st.floats(0, 2 * np.pi)) + 2 * np.pi * np.cumsum(gaps) / gaps.sum()
    r = np.array(draw(st.lists(st.floats(0.05, 0.5), min_size=n, max_size=n)))
    c = np.array(draw(st.tuples(st.floats(-1, 1), st.floats(-1, 1))))
    return c + np.column_stack([r * np.cos(ang), r * np.sin(ang)])


def _is_cyclic_shift_or_reversal(a, b):
    n = len(a)
    return any(np.array_equal(np.roll(seq, -k, axis=0), b) for seq in (a, a[::-1]) for k in range(n))


@SETTINGS
@given(star_polygons(), st.integers(0, 100), st.booleans(), st.integers(8, 24))
def test_correspondence_round_trips_without_reordering(poly, shift, reverse, n):
    ref = resample_closed(poly, n)
    moved = np.roll(ref[::-1] if reverse else ref, shift % n, axis=0)
    out = align(ref, moved)
    assert _is_cyclic_shift_or_reversal(moved, out)  # order along the boundary is kept
    np.testing.assert_array_equal(out, ref)  # and the shift and direction undone


@SETTINGS
@given(star_polygons(n_min=8), st.integers(0, 100))
def test_resampled_points_lie_on_the_boundary_in_order(poly, shift):
    pts = resample_closed(np.roll(poly, shift % len(poly), axis=0), 20)
    ring = np.vstack([poly, poly[:1]])
    a, b = ring[:-1], ring[1:]
    t = np.clip(np.einsum("nmk,mk->nm", pts[:, None] - a[None], b - a) / np.sum((b - a) ** 2, axis=1), 0, 1)
    d = np.linalg.norm(pts[:, None] - (a[None] + t[..., None] * (b - a)[None]), axis=2).min(axis=1)
    assert d.max() < 1e-9


@SETTINGS
@given(st.lists(star_polygons(), min_size=1, max_size=12))
def test_map_counts_are_shares_in_0_1_deep_inside_all_is_1_far_outside_is_0(polys):
    M = max(len(p) for p in polys)
    P = np.array([resample_closed(p, M) for p in polys])
    grid = Grid2D.covering((-2.0, -2.0), (2.0, 2.0), 0.05)
    share = arplace.rasterise_polygons(P, grid) / len(P)
    assert share.min() >= 0.0 and share.max() <= 1.0
    centres = grid.centres().reshape(-1, 2)
    # Inside every polygon, farther than a cell from every edge: 1. Beyond every polygon's box: 0.
    from matplotlib.path import Path

    inside_all = np.all([Path(p).contains_points(centres) for p in P], axis=0)
    deep = inside_all & np.all([hull_edge_distance(centres, p) > 0.05 for p in P], axis=0)
    lo, hi = P.reshape(-1, 2).min(axis=0), P.reshape(-1, 2).max(axis=0)
    far = np.any((centres < lo - 0.05) | (centres > hi + 0.05), axis=1)
    assert np.all(share.reshape(-1)[deep] == 1.0)
    assert np.all(share.reshape(-1)[far] == 0.0)


def hull_edge_distance(points, poly):
    """Distance of points to a polygon's edges (inside or outside)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    w = points[:, None] - a[None]
    t = np.clip(np.sum(w * (b - a)[None], axis=2) / np.sum((b - a) ** 2, axis=1), 0, 1)
    return np.linalg.norm(w - t[..., None] * (b - a)[None], axis=2).min(axis=1)


@st.composite
def convex_hulls(draw):
    """Counter-clockwise convex polygons (the convex hull of random points)."""
    from scipy.spatial import ConvexHull

    pts = np.array(draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=3, max_size=20)))
    try:
        h = ConvexHull(pts)
    except Exception:  # collinear or repeated points
        assume(False)
    assume(h.volume > 1e-3)
    return pts[h.vertices]  # scipy: counter-clockwise in 2-D


@SETTINGS
@given(
    convex_hulls(),
    st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=1, max_size=30),
    st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)),
)
def test_hull_distance_is_0_inside_positive_outside_and_1_lipschitz(hull, points, step):
    from matplotlib.path import Path

    P = np.array(points)
    d = hull_distance(P, hull)
    inside = Path(hull).contains_points(P, radius=-1e-9) | Path(hull).contains_points(P, radius=1e-9)
    edge = hull_edge_distance(P, hull)
    assert np.all(d >= 0.0)
    assert np.all(d[~inside & (edge > 1e-7)] > 0.0)
    np.testing.assert_allclose(d[~inside & (edge > 1e-7)], edge[~inside & (edge > 1e-7)], atol=1e-9)
    assert np.all(d[inside & (edge > 1e-7)] == 0.0)
    moved = hull_distance(P + np.array(step), hull)  # continuous: never more than the step
    assert np.all(np.abs(moved - d) <= np.linalg.norm(step) + 1e-9)


@pytest.fixture(scope="module")
def small_map():
    return cm.build(cm.CapabilityMapConfig(voxel_size=0.1, n_points=50, n_rolls=8))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_a_frame_ik_solves_within_limits_is_reachable_at_its_voxel(small_map, data):
    L = small_map._layout
    v = data.draw(st.integers(0, L.n_voxels - 1))
    p = data.draw(st.integers(0, small_map.config.n_points - 1))
    k = data.draw(st.integers(0, small_map.config.n_rolls - 1))
    X = L.frames(np.array([v]))[0, p, k]
    _, ok = kinematics.inverse_kinematics(X[None])
    assert bool(small_map.is_reachable(X[None], interpolate=False)[0]) == bool(ok[0].any())
