"""PDM (§VI-A), the Monte-Carlo probability map and ArplaceSystem (§VI-B)."""

import numpy as np
import pytest

from arplace_drake import frames, goals
from arplace_drake import probability_map as dut
from arplace_drake.config import TablePose
from arplace_drake.errors import ArplaceError, ConfigError
from arplace_drake.grid import Grid2D
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.learning.pdm import PdmError, PointDistributionModel, align, resample_closed
from arplace_drake.table import training_tasks

ANG = np.linspace(0, 2 * np.pi, 40, endpoint=False)
RAW = dut.ArplaceConfig(blur=0.0)  # the Monte-Carlo share itself, without the blur


def _boundary(t):
    """A known two-parameter family: an ellipse whose width follows x and depth follows y."""
    x, y = t
    return np.column_stack([-0.1 + (0.3 + 0.2 * x) * np.cos(ANG), -0.55 + (0.1 + 0.5 * (-0.1 - y)) * np.sin(ANG)])


@pytest.fixture(scope="module")
def pdm():
    tasks = np.array(training_tasks())
    return PointDistributionModel().fit([_boundary(t) for t in tasks], tasks)


def test_resample_is_equidistant_along_the_perimeter():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    pts = resample_closed(square, 20)
    d = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    assert np.allclose(d[[0, 1, 2, 3, 4, 6, 7, 8]], 0.2)  # steps within a side
    assert len(pts) == 20 and np.allclose(pts[0], [0, 0])


def test_align_undoes_shift_and_reversal_without_reordering():
    ref = resample_closed(_boundary((0.0, -0.2)), 20)
    moved = np.roll(ref[::-1], 7, axis=0)
    np.testing.assert_array_equal(align(ref, moved), ref)


def test_pdm_recovers_a_two_parameter_family(pdm):
    assert pdm.n_modes_ <= 2 and pdm.explained_variance_ratio_[: pdm.n_modes_].sum() >= 0.96
    # The modes are a linear function of the task parameters (a rotation of them, so no
    # single parameter need correlate with one mode): R^2 of B ~ [1 T] W near 1.
    A = np.column_stack([np.ones(12), np.array(training_tasks())])
    res = pdm.B_ - A @ pdm.W_
    assert np.all(1.0 - res.var(axis=0) / pdm.B_.var(axis=0) > 0.99)
    assert pdm.correlations_.shape == (pdm.n_modes_, 2)
    for t in ([0.0, -0.15], [0.2, -0.25]):  # off the training grid
        pred = pdm.predict([t])[0]
        truth = resample_closed(_boundary(t), 20)
        assert np.linalg.norm(align(pred, truth) - pred, axis=1).max() < 0.01


def test_pdm_clips_far_task_parameters_with_a_warning_and_refuses_nan(pdm):
    with pytest.warns(UserWarning, match="clipped"):
        far = pdm.predict([[2.0, -0.2]])
    np.testing.assert_allclose(far, pdm.predict([[0.35, -0.2]]))
    with pytest.raises(PdmError, match="finite"):
        pdm.predict([[np.nan, 0.0]])
    with pytest.raises(PdmError, match="at least 3"):
        PointDistributionModel().fit([_boundary((0, -0.2))] * 2, [[0, -0.2], [0.1, -0.2]])


def test_scanline_raster_equals_point_in_polygon_reference():
    rng = np.random.default_rng(0)
    polys = np.array(
        [
            np.column_stack([c[0] + r * np.cos(ANG), c[1] + r * 0.5 * np.sin(ANG)])
            for c, r in zip(rng.normal(0, 0.2, (50, 2)), rng.uniform(0.1, 0.5, 50))
        ]
    )
    grid = Grid2D.covering((-1.0, -1.0), (1.0, 1.0), 0.025)
    np.testing.assert_array_equal(dut.rasterise_polygons(polys, grid), dut.rasterise_reference(polys, grid))


def test_map_of_a_certain_cup_is_its_boundary(pdm):
    m = dut.probability_map(pdm, [0.1, -0.2], np.zeros((2, 2)), RAW)
    assert set(np.unique(m.values)) <= {0.0, 1.0}
    from matplotlib.path import Path

    poly = pdm.predict([[0.1, -0.2]])[0] + [0.1, -0.2]  # table frame = world frame here
    inside = Path(poly).contains_points(m.centres().reshape(-1, 2)).reshape(m.shape)
    np.testing.assert_array_equal(m.values == 1.0, inside)


def test_uncertainty_spreads_the_map(pdm):
    sharp = dut.probability_map(pdm, [0.0, -0.2], np.diag([1e-6, 1e-6]))
    wide = dut.probability_map(pdm, [0.0, -0.2], np.diag([0.01, 0.01]))
    assert 0.0 <= wide.values.min() and wide.values.max() <= 1.0
    assert (wide.values > 0).sum() > (sharp.values > 0.5).sum()
    assert wide.values.max() < 1.0 or (wide.values == 1.0).sum() < (sharp.values == 1.0).sum()
    again = dut.probability_map(pdm, [0.0, -0.2], np.diag([0.01, 0.01]))
    np.testing.assert_array_equal(again.values, wide.values)  # seeded


@pytest.mark.parametrize(
    "mean, cov, match",
    [
        ([0.0, -0.2], [[0.01, 0.0], [0.0, -0.01]], "positive semi-definite"),
        ([0.0, -0.2], [[0.01, 0.002], [0.0, 0.01]], "symmetric"),
        ([np.nan, -0.2], np.eye(2) * 0.01, "finite"),
        ([0.0, -0.45], np.eye(2) * 0.01, "off the table"),
    ],
)
def test_bad_beliefs_are_refused(pdm, mean, cov, match):
    with pytest.raises(ConfigError, match=match):
        dut.probability_map(pdm, mean, cov)


def test_arplace_system_output_equals_the_function(pdm):
    from arplace_drake.systems import ArplaceSystem

    system = ArplaceSystem(pdm)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("cup_mean").FixValue(ctx, [0.0, -0.2])
    system.GetInputPort("cup_covariance").FixValue(ctx, [0.0025, 0.0, 0.0, 0.0025])
    grid = system.GetOutputPort("probability_map").Eval(ctx)
    ref = dut.probability_map(pdm, [0.0, -0.2], np.diag([0.0025, 0.0025]))
    np.testing.assert_array_equal(grid.values, ref.values)
    assert grid.cell_size == 0.025


def test_goal_selectors():
    from arplace_drake.systems import ArplaceGoalSelector, FixedGoalSelector

    v = np.zeros((9, 9))
    v[1:8, 2:7] = 1.0  # a tied region: the goal is deep inside it
    v[0, 0] = 1.0  # a lone tied cell at the lowest flat index loses
    grid = dut.ProbabilityMap((0.0, 0.0), 0.1, v, belief=(0.4, 1.5))
    sel = ArplaceGoalSelector()
    ctx = sel.CreateDefaultContext()
    sel.GetInputPort("probability_map").FixValue(ctx, grid)
    np.testing.assert_allclose(sel.GetOutputPort("base_goal").Eval(ctx), [0.35, 0.45])
    fixed = FixedGoalSelector()
    ctx = fixed.CreateDefaultContext()
    for cup in ([0.0, -0.2], [0.0, -0.35]):
        fixed.GetInputPort("cup_mean").FixValue(ctx, cup)
        goal = fixed.GetOutputPort("base_goal").Eval(ctx)
        assert goal[0] == pytest.approx(cup[0] + goals.FIXED_TUNED_OFFSET[0])
        assert goal[1] <= -0.4 - goals.FIXED_EDGE_CLEARANCE + 1e-12  # clear of the table edge


def test_pdm_round_trips_through_a_file_and_refuses_others(pdm, tmp_path):
    path = tmp_path / "pdm.npz"
    pdm.save(path)
    back = PointDistributionModel.load(path)
    np.testing.assert_array_equal(back.predict([[0.05, -0.22]]), pdm.predict([[0.05, -0.22]]))
    assert back.n_modes_ == pdm.n_modes_
    for bad, match in (
        (b"", "not a readable"),
        (b"\x00" * 100, "not a readable"),
        (path.read_bytes()[:200], "not a readable"),
    ):
        (tmp_path / "bad.npz").write_bytes(bad)
        with pytest.raises(PdmError, match=match):
            PointDistributionModel.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "other.npz", meta=np.frombuffer(b'{"format": "x"}', np.uint8))
    with pytest.raises(PdmError, match="not a readable|not a PDM"):
        PointDistributionModel.load(tmp_path / "other.npz")
    with pytest.raises(PdmError, match="no PDM file"):
        PointDistributionModel.load(tmp_path / "missing.npz")


def test_map_draws_only_cups_on_the_table(pdm):
    from arplace_drake.table import on_table

    cup = [0.0, -0.33]  # 3.5 cm from the robot-side edge
    random = dut.ArplaceConfig.uncalibrated()  # pseudo-random draws: those off the table are redrawn
    T, (polys,) = dut.sample_boundaries(pdm, cup, np.diag([0.01, 0.01]), random)
    assert len(T) == 100 and on_table(T).all()
    assert T[:, 1].max() > -0.33 and polys.shape == (100, pdm.n_points, 2)
    T_all, _ = dut.sample_boundaries(pdm, cup, np.diag([0.01, 0.01]), dut.ArplaceConfig(on_table=False))
    assert len(T_all) == 128 and not on_table(T_all).all()  # without the prior about a third fall off
    T_sobol, _ = dut.sample_boundaries(pdm, cup, np.diag([0.01, 0.01]))  # Sobol draws off the table are left out
    assert on_table(T_sobol).all() and len(T_sobol) == on_table(T_all).sum()


def test_heat_map_in_meshcat_draws_the_map_and_goal_and_clears_an_empty_map(pdm):

    from arplace_drake.viz.meshcat import AddProbabilityMapToMeshcat, MakeMeshcat

    meshcat = MakeMeshcat()
    grid = dut.probability_map(pdm, [0.0, -0.2], np.diag([0.01, 0.01]))
    AddProbabilityMapToMeshcat(meshcat, grid, goal=goals.arplace_goal(grid))
    assert meshcat.HasPath("/drake/arplace/map") and meshcat.HasPath("/drake/arplace/goal")
    grid.values[:] = 0.0  # nothing likely: the old map goes
    AddProbabilityMapToMeshcat(meshcat, grid)
    assert not meshcat.HasPath("/drake/arplace/map")


def test_per_polygon_masks_sum_to_the_counts_and_two_arms_map_their_union(pdm):
    rng = np.random.default_rng(3)
    polys = np.array(
        [
            np.column_stack([c[0] + r * np.cos(ANG), c[1] + r * np.sin(ANG)])
            for c, r in zip(rng.normal(0, 0.3, (20, 2)), rng.uniform(0.1, 0.4, 20))
        ]
    )
    grid = Grid2D.covering((-1.0, -1.0), (1.0, 1.0), 0.025)
    masks = dut.rasterise_polygons(polys, grid, per_polygon=True)
    np.testing.assert_array_equal(masks.sum(axis=0), dut.rasterise_polygons(polys, grid))
    # A mirrored "left arm": the two-arm map is the share of draws where either boundary holds.
    mirrored = PointDistributionModel().fit(
        [_boundary(t) * [-1, 1] for t in np.array(training_tasks())], training_tasks()
    )
    cov = np.diag([0.004, 0.004])
    two_arms = ArplaceModel({"right": pdm, "left": mirrored})
    both = dut.probability_map(two_arms, [0.0, -0.2], cov, RAW)
    right = dut.probability_map(pdm, [0.0, -0.2], cov, RAW)
    left = dut.probability_map(mirrored, [0.0, -0.2], cov, RAW)
    assert np.all(both.values >= np.maximum(right.values, left.values))
    assert np.all(both.values <= np.minimum(right.values + left.values, 1.0))
    # The arm to use is the one whose own map is higher there; the selector says it too.
    np.testing.assert_array_equal(both.arm_values[0], right.values)
    np.testing.assert_array_equal(both.arm_values[1], left.values)
    c = both.centres().reshape(-1, 2)
    use = goals.arm_to_use(both, c)
    np.testing.assert_array_equal(use, (left.values.reshape(-1) > right.values.reshape(-1)).astype(int))
    from arplace_drake.systems import ArplaceGoalSelector

    sel = ArplaceGoalSelector()
    ctx = sel.CreateDefaultContext()
    sel.GetInputPort("probability_map").FixValue(ctx, both)
    goal = sel.GetOutputPort("base_goal").Eval(ctx)
    assert sel.GetOutputPort("arm").Eval(ctx)[0] == goals.arm_to_use(both, goal[None])[0]
    _, (pr, pl) = dut.sample_boundaries(two_arms, [0.0, -0.2], cov, RAW)
    from matplotlib.path import Path

    brute = np.mean([Path(a).contains_points(c) | Path(b).contains_points(c) for a, b in zip(pr, pl)], axis=0)
    np.testing.assert_allclose(both.values.reshape(-1), brute)


def test_pose_goal_selector_outputs_the_models_best_pose_around_the_cup():
    from arplace_drake.learning.pose_svm import PoseSvm
    from arplace_drake.systems import PoseGoalSelector

    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-0.6, 0.6, 500), rng.uniform(-0.95, -0.3, 500), rng.uniform(-0.2, 1.2, 500)])
    y = np.linalg.norm((X - [0.2, -0.7, 0.8]) * [1, 1, 0.25], axis=1) < 0.12
    model = PoseSvm(sigma=0.06).fit(X, y)
    headings = np.arange(-0.2, 1.21, 0.05)
    sel = PoseGoalSelector(model, headings)
    ctx = sel.CreateDefaultContext()
    sel.GetInputPort("cup_mean").FixValue(ctx, [0.1, -0.2])
    pose, _ = model.best_pose([-0.6, -0.95], [0.6, -0.3], headings)
    np.testing.assert_allclose(sel.GetOutputPort("base_goal").Eval(ctx), np.array([0.1, -0.2]) + pose[:2])
    np.testing.assert_allclose(sel.GetOutputPort("heading_offset").Eval(ctx), [pose[2]])


def test_the_blurred_map_is_the_gaussian_filter_of_the_share(pdm):
    from scipy.ndimage import gaussian_filter

    cov = np.diag([0.004, 0.004])
    raw = dut.probability_map(pdm, [0.0, -0.2], cov, RAW)
    soft = dut.probability_map(pdm, [0.0, -0.2], cov)
    np.testing.assert_allclose(soft.values, gaussian_filter(raw.values, 0.025 / 0.025, mode="constant"))
    assert soft.calibration is None  # the synthetic PDM has no calibration
    T, _ = dut.sample_boundaries(pdm, [0.0, -0.2], cov)
    beyond = (T[:, 0] < -0.35) | (T[:, 0] > 0.35) | (T[:, 1] < -0.35) | (T[:, 1] > -0.05)  # range +- 5 cm, by hand
    assert soft.clipped_share == pytest.approx(beyond.mean()) and 0 < soft.clipped_share < 0.1


def test_sobol_draws_follow_the_belief():
    cov = np.array([[0.004, 0.0015], [0.0015, 0.002]])
    T = dut.draw_cups(np.array([0.1, -0.2]), cov, dut.ArplaceConfig(n_samples=4096, on_table=False))
    np.testing.assert_allclose(T.mean(axis=0), [0.1, -0.2], atol=2e-4)  # quasi-random: far closer than 1/sqrt(n)
    np.testing.assert_allclose(np.cov(T.T), cov, rtol=0.03)
    with pytest.raises(ConfigError, match="power of two"):
        dut.draw_cups(np.zeros(2), cov, dut.ArplaceConfig(n_samples=100).validate())


def test_a_calibrated_pdm_maps_shares_to_rates_and_its_goal_by_the_goal_calibration(pdm, tmp_path):
    from arplace_drake.learning.calibration import CalibrationError, MapCalibration

    rng = np.random.default_rng(0)
    u = rng.uniform(0, 1, 4000)
    cal = MapCalibration.fit(0.025, u, rng.random(4000) < 0.9 * u, u, rng.random(4000) < 0.7 * u)
    assert np.all(np.diff(cal.cell(np.linspace(0, 1, 50))) >= 0)  # monotone
    assert cal.cell([0.5])[0] == pytest.approx(0.45, abs=0.04) and cal.goal([0.5])[0] == pytest.approx(0.35, abs=0.04)
    calibrated = PointDistributionModel().fit([_boundary(t) for t in np.array(training_tasks())], training_tasks())
    ArplaceModel({"": calibrated}, cal).save(tmp_path / "pdm.npz")
    back = ArplaceModel.load(tmp_path / "pdm.npz")
    assert back.calibration == cal and back.arms == [""]
    np.testing.assert_array_equal(back.first.W_, calibrated.W_)
    assert PointDistributionModel.load(tmp_path / "pdm.npz").n_modes_ == calibrated.n_modes_  # the PDM file it is
    with pytest.raises(ArplaceError, match="several arms"):
        ArplaceModel({"right": calibrated, "left": calibrated}, cal).save(tmp_path / "two.npz")
    assert not (tmp_path / "two.npz").exists()
    cov = np.diag([0.004, 0.004])
    grid = dut.probability_map(back, [0.0, -0.2], cov)
    np.testing.assert_allclose(grid.values, cal.cell(grid.share))
    goal = goals.arplace_goal(grid)
    i, j = grid.index_of(goal[None])[0][0]
    assert goals.goal_probability(grid, goal) == pytest.approx(float(cal.goal(grid.share[i, j])))
    raw = dut.probability_map(back, [0.0, -0.2], cov, dut.ArplaceConfig(calibrated=False))
    np.testing.assert_allclose(raw.values, grid.share)
    with pytest.raises(CalibrationError, match="increasing"):
        MapCalibration.from_dict({**cal.to_dict(), "cell_x": cal.cell_x[::-1]})


def test_a_goal_calibration_by_variance_band_recovers_each_bands_rates_and_the_map_uses_its_beliefs(pdm, tmp_path):
    from arplace_drake.learning.calibration import VARIANCE_BANDS, CalibrationError, MapCalibration

    # The truth, by hand: with a certain cup a chosen goal's share u comes true at min(1, u + 0.1),
    # at variances up to 0.01 at u, beyond at 0.7 u (the flat map's best cell is too hopeful).
    rng = np.random.default_rng(1)
    n = 6000
    var = rng.choice([0.0, 0.004, 0.03], n)
    u = rng.uniform(0, 1, n)
    y = rng.random(n) < np.where(var == 0, np.minimum(1, u + 0.1), np.where(var <= 0.01, u, 0.7 * u))
    cells = rng.random(n) < 0.9 * u
    cal = MapCalibration.fit(0.025, u, cells, u, y, var)
    assert cal.band_edges == list(VARIANCE_BANDS) and len(cal.bands) == 3
    for v, truth in ((0.0, 0.6), (0.004, 0.5), (0.03, 0.35)):
        band = cal.for_variance(v)
        assert band.goal([0.5])[0] == pytest.approx(truth, abs=0.05)
        assert band.cell_x == cal.cell_x and band.cell([0.5])[0] == pytest.approx(0.45, abs=0.04)  # one cell map
    pooled = MapCalibration.fit(0.025, u, cells, u, y)
    assert pooled.for_variance(0.03) is pooled and not pooled.bands
    assert cal.goal([0.5])[0] == pytest.approx(pooled.goal([0.5])[0])  # the fit over every band stays
    # A band whose goals all succeeded is the rate's posterior mean, (k + 1) / (n + 2); one with
    # fewer than 10 trials takes the fit over every band.
    y_sure = np.where(var == 0, True, y)
    k = int(np.sum(var == 0))
    sure = MapCalibration.fit(0.025, u, cells, u, y_sure, var)
    assert sure.for_variance(0.0).goal([0.1, 0.9]).tolist() == pytest.approx([(k + 1) / (k + 2)] * 2)
    few = np.where(var == 0, 0.0, 0.03)
    few[:5] = 0.004  # five trials in the middle band
    sparse = MapCalibration.fit(0.025, u, cells, u, y, few)
    assert sparse.bands[1].goal_x == sparse.goal_x and sparse.bands[2].goal_x != sparse.goal_x
    # Stored and read back with the model; a map uses its belief's band, by the covariance's mean
    # variance, for the chosen goal's probability.
    model = PointDistributionModel().fit([_boundary(t) for t in np.array(training_tasks())], training_tasks())
    ArplaceModel({"": model}, cal).save(tmp_path / "pdm.npz")
    back = ArplaceModel.load(tmp_path / "pdm.npz")
    assert back.calibration == cal
    for v in (0.0, 0.004, 0.03):
        grid = dut.probability_map(back, [0.0, -0.2], np.diag([v, v]))
        assert grid.calibration == cal.for_variance(v)
        goal = goals.arplace_goal(grid)
        i, j = grid.index_of(goal[None])[0][0]
        assert goals.goal_probability(grid, goal) == pytest.approx(float(cal.for_variance(v).goal(grid.share[i, j])))
    # A calibration stored before bands existed still reads; garbled bands do not.
    old = {k: v for k, v in pooled.to_dict().items() if k not in ("band_edges", "bands")}
    assert MapCalibration.from_dict(old) == pooled
    for garbled in ({"band_edges": [0.01, 0.0]}, {"bands": cal.to_dict()["bands"][:2]}, {"bands": [1, 2, 3]}):
        with pytest.raises(CalibrationError, match="bands"):
            MapCalibration.from_dict({**cal.to_dict(), **garbled})


def test_a_cell_calibration_by_variance_band_recovers_each_bands_curve_and_falls_back_when_sparse():
    from arplace_drake.learning.calibration import MIN_CELL_BAND, MapCalibration

    # The truth, by hand: a random cell of share u succeeds with a certain cup at
    # sigmoid(2 logit(u) + 1) (the true region reaches beyond the PDM's edge), at variances up to
    # 0.01 at u, beyond at 0.8 u (not a logistic curve in logit(u): the fit's quadratic has to bend).
    rng = np.random.default_rng(2)
    n = 12000
    var = rng.choice([0.0, 0.004, 0.03], n)
    u = rng.uniform(0.01, 0.99, n)
    logit = np.log(u / (1 - u))
    truth = np.where(var == 0, 1 / (1 + np.exp(-(2 * logit + 1))), np.where(var <= 0.01, u, 0.8 * u))
    cells = rng.random(n) < truth
    goals = rng.random(n) < u
    cal = MapCalibration.fit(0.025, u, cells, u, goals, var, cell_variance=var)
    x = np.linspace(0.05, 0.95, 19)
    lx = np.log(x / (1 - x))
    for v, want in ((0.0, 1 / (1 + np.exp(-(2 * lx + 1)))), (0.004, x), (0.03, 0.8 * x)):
        band = cal.for_variance(v)
        assert band.n_cell == np.sum(var == v)
        np.testing.assert_allclose(band.cell(x), want, atol=0.04)
        assert np.all(np.diff(band.cell(np.linspace(0, 1, 201))) >= 0)  # monotone
    # The pooled cell map (isotonic over every band) is between the bands, right for none of them.
    assert abs(cal.cell([0.3])[0] - cal.for_variance(0.0).cell([0.3])[0]) > 0.05
    # A band with fewer than MIN_CELL_BAND random cells takes the pooled cell map; without the
    # cells' variances every band does (the goal maps are still per band).
    sparse_var = np.where(np.arange(n) < MIN_CELL_BAND - 1, 0.004, np.where(var == 0.004, 0.03, var))
    sparse = MapCalibration.fit(0.025, u, cells, u, goals, var, cell_variance=sparse_var)
    assert sparse.for_variance(0.004).cell_x == sparse.cell_x and sparse.for_variance(0.03).cell_x != sparse.cell_x
    goal_only = MapCalibration.fit(0.025, u, cells, u, goals, var)
    assert all(b.cell_x == goal_only.cell_x for b in goal_only.bands) and len(goal_only.bands) == 3


def test_fixed_a_priori_is_the_feasible_position_of_highest_reachability_index():
    """Against a brute force over the same grid with a fake map whose D is known everywhere."""
    from arplace_drake.grasp import SideGrasp
    from arplace_drake.robot import load_robot

    X_BA_right = load_robot().arm("right").X_BA

    class FakeMap:
        """Reaches everything within 0.7 m of the mount; D peaks 0.45 m ahead, 0.1 m to the left."""

        def reachable_from_bases(self, xy, X_WO, X_BA, X_OT, per_pose=False, **kw):
            r = np.linalg.norm(xy - X_WO[:2, 3], axis=1) < 0.7
            return np.repeat(r[:, None], len(X_OT), 1) if per_pose else r

        def index_at(self, p):
            return 100.0 * np.exp(-np.sum((p[:, :2] - [0.45, 0.1]) ** 2, axis=1) / 0.02)

    offset, info = goals.fixed_offset_a_priori(FakeMap(), X_BA_right, SideGrasp().X_OT(), (-0.6, -0.95), (0.6, -0.3))
    grid = Grid2D.covering((-0.6, -0.95), (0.6, -0.3), 0.025)
    best, best_score = None, -1.0
    for xy in grid.centres().reshape(-1, 2):  # the cup at the table's centre: world = table frame
        if np.linalg.norm(xy) >= 0.7:
            continue
        theta = np.arctan2(-xy[1], -xy[0])
        X_WA = frames.X_WB([*xy, theta]) @ X_BA_right
        p_A = np.linalg.inv(X_WA) @ np.array([0.0, 0.0, 0.75 + SideGrasp().height, 1.0])
        score = FakeMap().index_at(p_A[None, :3])[0]
        if score > best_score + 1e-9:
            best, best_score = xy, score
    np.testing.assert_allclose(offset, best)
    assert info["reachability_index"] == pytest.approx(best_score, abs=0.01)


@pytest.mark.parametrize("table", [TablePose(), TablePose(2.0, 1.0, 0.5)])
def test_the_reachability_only_goal_is_the_best_cell_clear_of_the_table_for_the_mean_pose(table):
    """A brute force over the same grid, in the table-top frame, with a fake map whose D is known everywhere."""
    from arplace_drake.grasp import SideGrasp
    from arplace_drake.robot import load_robot
    from arplace_drake.table import TABLE_SIZE

    robot = load_robot()
    X_BA = robot.arm("right").X_BA
    cup = np.array([0.1, -0.25])

    class FakeMap:
        """Reaches everything within 0.9 m of the cup; D peaks 0.4 m ahead of the mount, 0.1 m to its left."""

        def reachable_from_bases(self, xy, X_WO, X_BA, X_OT, per_pose=False, **kw):
            r = np.linalg.norm(xy - X_WO[:2, 3], axis=1) < 0.9
            return np.repeat(r[:, None], len(X_OT), 1) if per_pose else r

        def index_at(self, p):
            return 100.0 * np.exp(-np.sum((p[:, :2] - [0.4, 0.1]) ** 2, axis=1) / 0.05)

    goal, info = goals.reachability_goal(FakeMap(), robot, cup, table)
    lower, upper = robot.exploration_box()
    best, best_score = None, -1.0
    X_WO = frames.X_WO(table, cup)
    for rel in Grid2D.covering(cup + lower, cup + upper, 0.025).centres().reshape(-1, 2):
        if rel[1] > -TABLE_SIZE[1] / 2 - robot.edge_clearance():  # the base's centre too near the table's edge
            continue
        xy = frames.X_WO(table, rel)[:2, 3]
        if np.linalg.norm(xy - X_WO[:2, 3]) >= 0.9:
            continue
        X_WA = frames.X_WB([*xy, np.arctan2(*(X_WO[:2, 3] - xy)[::-1])]) @ X_BA
        p_A = np.linalg.inv(X_WA) @ (X_WO @ SideGrasp().X_OT()[0])[:, 3]
        score = FakeMap().index_at(p_A[None, :3])[0]
        if score > best_score + 1e-9:
            best, best_score = xy, score
    np.testing.assert_allclose(goal, best, atol=1e-9)
    assert info["reachability_index"] == pytest.approx(best_score, abs=0.01)
    assert frames.world_to_table(table, goal)[1] <= -TABLE_SIZE[1] / 2 - robot.edge_clearance()


def test_arplace_system_never_raises_and_the_selector_holds_its_goal(pdm):
    """A belief off the table top: an empty map, valid 0, and the last good goal held; the simulator runs on."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from arplace_drake.systems import ArplaceGoalSelector, ArplaceSystem

    b = DiagramBuilder()
    mean = b.AddSystem(ConstantVectorSource([0.0, -0.2]))
    cov = b.AddSystem(ConstantVectorSource([0.0025, 0.0, 0.0, 0.0025]))
    arplace, select = b.AddSystem(ArplaceSystem(pdm)), b.AddSystem(ArplaceGoalSelector())
    b.Connect(mean.get_output_port(), arplace.GetInputPort("cup_mean"))
    b.Connect(cov.get_output_port(), arplace.GetInputPort("cup_covariance"))
    b.Connect(arplace.GetOutputPort("probability_map"), select.GetInputPort("probability_map"))
    b.Connect(arplace.GetOutputPort("valid"), select.GetInputPort("valid"))
    diagram = b.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    sim.AdvanceTo(0.2)
    good = select.GetOutputPort("base_goal").Eval(select.GetMyContextFromRoot(ctx)).copy()
    ref = goals.arplace_goal(dut.probability_map(pdm, [0.0, -0.2], np.diag([0.0025, 0.0025])))
    np.testing.assert_allclose(good, ref)
    assert arplace.GetOutputPort("valid").Eval(arplace.GetMyContextFromRoot(ctx))[0] == 1.0
    for bad_mean, bad_cov in (
        ([3.0, 0.0], [0.0025, 0, 0, 0.0025]),
        ([0.0, -0.2], [0.01, 0.02, 0.02, 0.01]),
        ([np.nan, 0.0], [0.0025, 0, 0, 0.0025]),
    ):
        mean.get_mutable_source_value(mean.GetMyMutableContextFromRoot(ctx)).SetFromVector(bad_mean)
        cov.get_mutable_source_value(cov.GetMyMutableContextFromRoot(ctx)).SetFromVector(bad_cov)
        sim.AdvanceTo(ctx.get_time() + 0.2)  # no exception
        a_ctx = arplace.GetMyContextFromRoot(ctx)
        assert arplace.GetOutputPort("valid").Eval(a_ctx)[0] == 0.0
        assert not np.any(arplace.GetOutputPort("probability_map").Eval(a_ctx).values)
        np.testing.assert_allclose(select.GetOutputPort("base_goal").Eval(select.GetMyContextFromRoot(ctx)), good)
        assert select.GetOutputPort("goal_valid").Eval(select.GetMyContextFromRoot(ctx))[0] == 1.0


def test_a_table_away_from_the_origin_gives_the_same_goal_relative_to_the_table(pdm):
    from arplace_drake import frames
    from arplace_drake.config import TablePose
    from arplace_drake.systems import ArplaceGoalSelector, ArplaceSystem, CupCamera, FixedGoalSelector

    relative = []
    for table in (TablePose(), TablePose(2.0, 1.0, 0.5)):
        arplace, select = ArplaceSystem(pdm, table=table), ArplaceGoalSelector()
        ctx = arplace.CreateDefaultContext()
        arplace.GetInputPort("cup_mean").FixValue(ctx, [0.1, -0.2])
        arplace.GetInputPort("cup_covariance").FixValue(ctx, [0.0025, 0.0, 0.0, 0.0025])
        s_ctx = select.CreateDefaultContext()
        select.GetInputPort("probability_map").FixValue(s_ctx, arplace.GetOutputPort("probability_map").Eval(ctx))
        fixed = FixedGoalSelector(table=table)
        f_ctx = fixed.CreateDefaultContext()
        fixed.GetInputPort("cup_mean").FixValue(f_ctx, [0.1, -0.2])
        camera = CupCamera(table=table)
        c_ctx = camera.CreateDefaultContext()
        camera.GetInputPort("true_cup").FixValue(c_ctx, [0.1, -0.2])
        camera.GetInputPort("camera_position").FixValue(
            c_ctx, frames.point_in_world([*frames.table_to_world(table, [0.1, -1.0]), 0.0], [0.0, 0.0, 1.5])
        )
        camera.GetInputPort("noise").FixValue(c_ctx, [0.0, 0.0])
        relative.append(
            (
                frames.world_to_table(table, select.GetOutputPort("base_goal").Eval(s_ctx)),
                frames.world_to_table(table, fixed.GetOutputPort("base_goal").Eval(f_ctx)),
                camera.GetOutputPort("observation_sigma").Eval(c_ctx)[0],
            )
        )
    (a0, f0, s0), (a1, f1, s1) = relative
    assert np.linalg.norm(a1 - a0) <= 0.025 * np.sqrt(2)  # the same place, up to one cell of the world grid
    np.testing.assert_allclose(f1, f0, atol=1e-9)
    assert s1 == pytest.approx(s0, rel=1e-9)  # the camera 0.8 m in front of the cup either way
