"""SVM boundaries, the exploration strategies, and Table I on the tiny profile."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from arplace_drake import exploration as dut
from arplace_drake.experiments import RunSettings, run_heading, run_table1
from arplace_drake.learning.svm_boundary import BoundaryError, SvmBoundary


def _disc_data(n=400, r=0.2, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-0.5, 0.5, (n, 2))
    return X, np.linalg.norm(X, axis=1) < r


def test_svm_boundary_of_a_disc_is_a_closed_circle():
    X, y = _disc_data()
    b = SvmBoundary(sigma=0.08, C=20).fit(X, y)
    poly = b.boundary
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    assert area == pytest.approx(math.pi * 0.2**2, rel=0.15)  # counter-clockwise, circle-sized
    assert np.all(np.abs(np.linalg.norm(poly, axis=1) - 0.2) < 0.05)
    test, truth = _disc_data(seed=1)
    assert b.score(test, truth) > 0.95


def test_svm_boundary_refuses_one_class_and_open_regions():
    X, y = _disc_data()
    with pytest.raises(BoundaryError, match="all 400 trials succeeded"):
        SvmBoundary().fit(X, np.ones(len(X), bool))
    with pytest.raises(BoundaryError, match="failed"):
        SvmBoundary().fit(X, np.zeros(len(X), bool))
    with pytest.raises(BoundaryError, match="not closed"):
        SvmBoundary(sigma=0.08).fit(X, X[:, 0] > 0.0).boundary  # a half-plane: no closed contour
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        SvmBoundary().predict(X)


def test_strategies_on_hand_made_samples():
    cfg = dut.ExplorationConfig(ring_step=0.05)
    # Distance to a hull = |x| (a line): rings 0 (x <= 0), 1, 2, ... every 5 cm.
    d = lambda p: np.maximum(np.asarray(p)[:, 0], 0.0)
    x = np.array([-0.1, 0.02, 0.04, 0.07, 0.12, 0.17, 0.22, 0.27])  # rings 0 1 1 2 3 4 5 6
    samples = np.column_stack([x, np.zeros_like(x)])
    success = np.array([False, True, False, True, False, False, True, True])
    hd = dut.HumanDataStrategy(cfg, d)
    # Ring 3 (x = 0.12) holds no success after successes: stop there, ring 3 included.
    assert hd.select(samples, success).tolist() == [0, 1, 2, 3, 4]
    # With no success yet, empty rings do not stop the search.
    late = np.array([False, False, False, False, False, True, False, False])
    assert hd.select(samples, late).tolist() == [0, 1, 2, 3, 4, 5, 6]
    # Patience 2: rings 3 and 4 both empty after successes stop the search at ring 4; an empty
    # ring followed by a success does not.
    patient = dut.HumanDataStrategy(cfg, d, patience=2)
    assert patient.select(samples, success).tolist() == [0, 1, 2, 3, 4, 5]
    gap = np.array([False, True, False, False, True, False, False, True])  # rings 1 hit, 2 empty, 3 hit
    assert hd.select(samples, gap).tolist() == [0, 1, 2, 3]  # the paper's rule stops at ring 2
    assert patient.select(samples, gap).tolist() == [0, 1, 2, 3, 4, 5, 6]  # rings 4 and 5 empty
    with pytest.raises(ValueError, match="patience"):
        dut.HumanDataStrategy(cfg, d, patience=0)
    assert dut.DefaultStrategy(cfg).select(samples, success).tolist() == list(range(8))
    cm = dut.CapabilityMapStrategy(cfg, lambda p: np.asarray(p)[:, 0] < 0.1)
    assert cm.select(samples, success).tolist() == [0, 1, 2, 3]


def test_online_exploration_proposes_its_own_samples():
    cfg = dut.ExplorationConfig(n_train=200)
    rng = np.random.default_rng(0)
    run = lambda xy: np.linalg.norm(xy - [0.0, -0.6], axis=1) < 0.15
    xy, ok = dut.DefaultStrategy(cfg).explore(run, rng)
    assert len(xy) == 200 and ok.any()
    hd = dut.HumanDataStrategy(cfg, lambda p: np.maximum(np.linalg.norm(np.asarray(p) - [0.0, -0.6], axis=1) - 0.05, 0))
    xy, ok = hd.explore(run, rng)
    assert ok.any() and len(xy) < 200  # stops once a ring beyond the successes is empty
    assert np.all(np.linalg.norm(xy - [0.0, -0.6], axis=1) < 0.35)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("t1")
    result = run_table1(RunSettings(profile="tiny", out_dir=out, seed=0))
    return out, result.summary, result.selections


def test_table1_tiny_profile(tiny):
    out, r, selections = tiny
    rows = {row["strategy"]: row for row in r["rows"]}
    assert set(rows) == {
        "default",
        "capability_map",
        "capability_map_grasps",
        "human_data",
        "human_data_patient",
        "active",
    }
    # Looking one ring further tries a superset of the paper's rule's samples.
    assert all(set(a) <= set(b) for a, b in zip(selections["human_data"], selections["human_data_patient"]))
    assert rows["default"]["training_set_size"] == 12 * 40
    assert rows["capability_map"]["training_set_size"] < rows["default"]["training_set_size"]
    assert rows["active"]["training_set_size"] <= rows["capability_map_grasps"]["training_set_size"]
    # The capability map is an upper bound: what it discards fails (at most 1 %), by either query.
    assert r["capability_map_discarded_successes"] <= 0.01 * r["capability_map_discarded"]
    assert r["capability_map_grasps_discarded_successes"] <= 0.01 * r["capability_map_grasps_discarded"]
    # A grasp reachable as a pose has its position in a voxel with a reachable sphere point: the
    # grasp-set query keeps a subset of what the paper's position query keeps, and discards more.
    by_pose, by_position = selections["capability_map_grasps"], selections["capability_map"]
    assert all(set(a) <= set(b) for a, b in zip(by_pose, by_position))
    assert r["capability_map_grasps_discarded"] > r["capability_map_discarded"]
    assert 0.0 < r["success_rate_default"] < 0.5


def test_table1_is_reproducible_and_reuses_stored_trials(tiny):
    out, r, selections = tiny
    again = run_table1(RunSettings(profile="tiny", out_dir=out, seed=0)).summary
    assert again["rows"] == r["rows"]


def test_table1_cli_json(tiny):
    out, r, selections = tiny
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "arplace_drake.cli",
            "experiment",
            "table1",
            "--profile",
            "tiny",
            "--out",
            str(out),
            "--json",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    j = json.loads(p.stdout)
    for row in j["rows"]:
        assert {"strategy", "training_set_size", "percent_less", "percent_correct"} <= set(row)
    assert j["rows"] == r["rows"]
    for f in j["figures"]:
        assert (out / f.split("/")[-1]).stat().st_size > 1000


def _two_discs(n, seed):
    """Success inside two discs, one where the 'humans' stand and one 40 cm away."""
    rng = np.random.default_rng(seed)
    X = rng.uniform([-0.6, -0.95], [0.6, -0.3], (n, 2))
    near = np.linalg.norm(X - [-0.25, -0.6], axis=1) < 0.12
    far = np.linalg.norm(X - [0.25, -0.6], axis=1) < 0.12
    return X, near | far, far


def test_active_matches_the_full_pool_with_far_fewer_trials_and_finds_a_second_region():
    cfg = dut.ExplorationConfig()
    X, y, _ = _two_discs(300, 0)
    test, truth, far = _two_discs(2000, 1)
    prior = lambda p: np.maximum(np.linalg.norm(np.asarray(p) - [-0.25, -0.6], axis=1) - 0.05, 0.0)
    everywhere = lambda p: np.ones(len(p), bool)
    full = SvmBoundary(0.05, 20).fit(X, y)
    idx = dut.ActiveStrategy(cfg, everywhere, prior, 0.05, 20.0, seed=0).select(X, y)
    assert len(set(idx.tolist())) == len(idx) <= 0.5 * len(X)  # each sample once; half the pool or less
    model = SvmBoundary(0.05, 20).fit(X[idx], y[idx])
    assert model.score(test, truth) >= full.score(test, truth) - 0.02
    assert np.mean(model.predict(test[far])) > 0.7  # the region away from the humans is found
    # A capability map that rules a sample out means it is never tried.
    left_half = lambda p: np.asarray(p)[:, 0] < 0.0
    idx = dut.ActiveStrategy(cfg, left_half, prior, 0.05, 20.0, seed=0).select(X, y)
    assert np.all(X[idx, 0] < 0.0)


def test_free_heading_beats_facing_the_cup_for_a_far_cup(tmp_path):
    r = run_heading(RunSettings(profile="tiny", out_dir=tmp_path)).summary
    facing, free = r["rows"]
    assert facing["training_success_rate"] < free["training_success_rate"]
    assert free["success_rate"] > facing["success_rate"] and r["p_value"] < 0.01
    assert abs(free["heading_offset"]) > 0.1  # it did turn away from facing the cup
    # The same seed gives the same experiment (the trials come back from the store).
    again = run_heading(RunSettings(profile="tiny", out_dir=tmp_path)).summary
    assert again["rows"] == r["rows"]


def test_pose_svm_finds_the_centre_of_a_region_in_pose_space():
    from arplace_drake.learning.pose_svm import PoseSvm

    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-0.6, 0.6, 600), rng.uniform(-0.95, -0.3, 600), rng.uniform(-0.2, 1.2, 600)])
    centre = np.array([0.2, -0.7, 0.8])
    y = np.linalg.norm((X - centre) * [1, 1, 0.25], axis=1) < 0.12  # a ball once heading is scaled
    m = PoseSvm(sigma=0.06, heading_scale=0.25).fit(X, y)
    pose, value = m.best_pose([-0.6, -0.95], [0.6, -0.3], np.arange(-0.2, 1.21, 0.05))
    assert value > 0 and np.linalg.norm((pose - centre) * [1, 1, 0.25]) < 0.05
    with pytest.raises(BoundaryError):
        PoseSvm().fit(X, np.zeros(len(X), bool))


def test_an_open_region_is_clipped_to_the_sampled_box_when_asked():
    X, _ = _disc_data()
    y = X[:, 0] > 0.0  # a half-plane: open
    poly = SvmBoundary(sigma=0.08, open_regions="clip").fit(X, y).boundary
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    lo, hi = X.min(axis=0), X.max(axis=0)
    assert np.all(poly >= lo - 0.011) and np.all(poly <= hi + 0.011)  # inside the sampled box (a grid step)
    assert area == pytest.approx(hi[0] * (hi[1] - lo[1]), rel=0.1)  # the right half of the box
    with pytest.raises(ValueError, match="open_regions"):
        SvmBoundary(open_regions="extend").fit(X, y)  # checked in fit, as scikit-learn does
