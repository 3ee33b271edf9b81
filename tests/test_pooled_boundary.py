"""The pooled SVM (arplace_drake.learning.pooled_boundary): a boundary regressed on the cup position."""

import numpy as np
import pytest
from matplotlib.path import Path

from arplace_drake.learning.pooled_boundary import PooledBoundary
from arplace_drake.learning.rbf import BoundaryError

# Twelve cups on the paper's grid; the success region of base positions relative to a cup is a
# disc whose centre and radius change with the cup (the hand-computed truth).
CUPS = np.array([[x, y] for y in (-0.3, -0.2, -0.1) for x in (-0.3, -0.1, 0.1, 0.3)])


def _truth(t):
    return np.array([0.5 * t[0], -0.8]), 0.25 + 0.4 * (t[1] + 0.3)


def _trials(t, n, rng):
    X = rng.uniform([-0.8, -1.4], [0.8, -0.2], size=(n, 2))
    c, r = _truth(t)
    return X, np.linalg.norm(X - c, axis=1) < r


def test_a_left_out_cups_boundary_is_the_true_disc():
    rng = np.random.default_rng(0)
    data = [_trials(t, 250, rng) for t in CUPS]
    for k in (1, 6, 11):  # an edge, a middle and a corner cup left out
        rest = [i for i in range(len(CUPS)) if i != k]
        model = PooledBoundary(sigma=0.12, C=20.0).fit(
            [data[i][0] for i in rest], [data[i][1] for i in rest], CUPS[rest]
        )
        assert model.cup_scale_ in model.cup_scales and set(model.cv_hits_) == set(model.cup_scales)
        poly = model.boundary(CUPS[k])
        c, r = _truth(CUPS[k])
        x, y = poly[:, 0], poly[:, 1]
        area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        assert area == pytest.approx(np.pi * r**2, rel=0.15)  # counter-clockwise, the disc's area
        assert np.linalg.norm(poly.mean(axis=0) - c) < 0.04
        X, ok = _trials(CUPS[k], 2000, rng)
        assert np.mean(Path(poly).contains_points(X) == ok) > 0.95


def test_the_boundary_follows_the_cup_and_a_cup_without_successes_says_so():
    rng = np.random.default_rng(1)
    data = [_trials(t, 250, rng) for t in CUPS]
    model = PooledBoundary().fit([d[0] for d in data], [d[1] for d in data], CUPS)
    left, right = model.boundary([-0.3, -0.2]).mean(axis=0), model.boundary([0.3, -0.2]).mean(axis=0)
    assert right[0] - left[0] == pytest.approx(0.5 * 0.6, abs=0.05)  # the disc's centre moves 0.5 x the cup's
    # Successes only at cups right of the middle: cross-validation keeps the cups apart, and a
    # left cup has no region.
    split = [(X, ok & (t[0] > 0)) for (X, ok), t in zip(data, CUPS)]
    apart = PooledBoundary().fit([d[0] for d in split], [d[1] for d in split], CUPS)
    assert apart.cup_scale_ >= 0.5, apart.cv_hits_
    with pytest.raises(BoundaryError, match=r"cup \[-0.3, -0.2\]"):
        apart.boundary([-0.3, -0.2])


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="two or more cups"):
        PooledBoundary().fit([np.zeros((3, 2))], [np.ones(3, bool)], [[0.0, 0.0]])
    with pytest.raises(BoundaryError, match="successes and failures"):
        PooledBoundary().fit([np.zeros((3, 2))] * 2, [np.ones(3, bool)] * 2, [[0.0, 0.0], [0.1, 0.0]])
