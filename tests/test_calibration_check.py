"""The calibration statistics can tell: a calibrated map passes, a miscalibrated one fails, by hand-checked values."""

import numpy as np
import pytest
from scipy.stats import norm

from arplace_drake.learning import calibration_check as dut
from arplace_drake.learning.calibration import expected_calibration_error


def draws(n: int, seed: int, bend=lambda p: p):
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.0, 1.0, n)
    return p, (rng.random(n) < bend(p)).astype(float)


def test_spiegelhalter_z_by_hand():
    p, y = np.array([0.2, 0.7, 0.9]), np.array([0.0, 1.0, 1.0])
    num = (0 - 0.2) * (1 - 0.4) + (1 - 0.7) * (1 - 1.4) + (1 - 0.9) * (1 - 1.8)
    den = np.sqrt(0.6**2 * 0.2 * 0.8 + 0.4**2 * 0.7 * 0.3 + 0.8**2 * 0.9 * 0.1)
    z, pz = dut.spiegelhalter_z(p, y)
    assert z == pytest.approx(num / den) and pz == pytest.approx(2 * norm.sf(abs(num / den)))
    assert dut.spiegelhalter_z([0.5, 0.5], [1.0, 0.0]) == (0.0, 1.0)  # nothing to weigh


def test_a_calibrated_map_passes_and_a_miscalibrated_one_fails():
    calibrated = [dut.calibration_check(*draws(2000, s), seed=s) for s in range(20)]
    # Under the null, the test's p-value is uniform: about 5 % of 20 runs below 0.05, never most of them.
    assert sum(c["calibration_test_p"] < 0.05 for c in calibrated) <= 4
    # The measured ECE lies below the null's 95th percentile in most runs (95 % by construction).
    assert sum(c["expected_calibration_error"] <= c["null_ece_p95"] for c in calibrated) >= 16
    # Perfect calibration still reads an ECE of about 0.016-0.022 at n = 2000 (the figure).
    median = np.median([c["null_ece_median"] for c in calibrated])
    assert 0.012 < median < 0.026
    # An overconfident map (it says p where the rate is 0.5 + 0.6 (p - 0.5)) fails every check.
    bad = dut.calibration_check(*draws(2000, 99, bend=lambda p: 0.5 + 0.6 * (p - 0.5)), seed=99)
    assert bad["calibration_test_p"] < 1e-6 and bad["expected_calibration_error"] > bad["null_ece_p95"]
    assert bad["smooth_ece_ci"][0] > np.median([c["smooth_ece_ci"][1] for c in calibrated])
    # Spiegelhalter's Z weighs residuals by (1 - 2p): it is blind to a miscalibration symmetric about
    # p = 1/2 (here rate p^2 for p uniform), which the ECE against its null still catches.
    odd = dut.calibration_check(*draws(2000, 98, bend=lambda p: p**2), seed=98)
    assert odd["calibration_test_p"] > 0.01 and odd["expected_calibration_error"] > 2 * odd["null_ece_p95"]


def test_the_null_ece_shrinks_with_n_and_the_smooth_ece_sees_a_known_offset():
    p = np.full(4000, 0.3)
    small, big = dut.null_ece(p[:400], seed=1), dut.null_ece(p, seed=1)
    # One bin: the ECE is |mean of Bernoulli(0.3) - 0.3|, whose mean is sqrt(2 p (1-p) / (pi n)).
    for ece, n in ((small, 400), (big, 4000)):
        assert np.mean(ece) == pytest.approx(np.sqrt(2 * 0.3 * 0.7 / (np.pi * n)), rel=0.1)
    # Outcomes 10 points above every prediction: the smoothed ECE is 0.1, inside its interval.
    rng = np.random.default_rng(2)
    q = rng.uniform(0.2, 0.8, 20000)
    sm, ci = dut.smooth_ece(q, q + 0.1, n_boot=50)
    # (Every residual is 0.1 here, so the interval is a point: it holds the estimate to rounding.)
    assert sm == pytest.approx(0.1, abs=0.01) and ci[0] - 1e-12 <= sm <= ci[1] + 1e-12
    # The binned ECE of the same data, for comparison, is 0.1 too.
    assert expected_calibration_error(q, q + 0.1) == pytest.approx(0.1, abs=1e-9)


def test_the_null_band_holds_a_calibrated_maps_bins():
    p, y = draws(5000, 3)
    band = dut.null_band(p)
    from arplace_drake.learning.calibration import reliability

    bins = reliability(p, y)
    assert len(band) == len(bins) == 10
    inside = sum(b["low"] <= r["realized"] <= b["high"] for b, r in zip(band, bins))
    assert inside >= 8
    p_bad = np.clip(p + 0.15, 0, 1)  # a map 15 points too optimistic: its bins leave the band
    out = sum(not (b["low"] <= r["realized"] <= b["high"]) for b, r in zip(dut.null_band(p_bad), reliability(p_bad, y)))
    assert out >= 6


def test_fit_and_heldout_sizes_keep_the_profiles_proportions(tmp_path):
    import subprocess
    import sys

    from arplace_drake.errors import ConfigError
    from arplace_drake.experiments.calibration import heldout_sizes
    from arplace_drake.experiments.model import FIT_PROFILES, fit_sizes

    assert fit_sizes("demo") == FIT_PROFILES["demo"] == (1000, 400, 4)
    # 16,000 fit trials in the demo's proportions (1000 cells : 400 x 4 goal trials): 16000 x 1600 /
    # 2600 = 9846.2 goal trials, 2461.5 beliefs of 4, rounded to 2462 whole goals; the rest are cells.
    cells, beliefs, per_goal = fit_sizes("demo", 16000)
    assert (beliefs, per_goal, cells) == (2462, 4, 16000 - 2462 * 4)
    # The held-out measurement scales the same way and keeps its Table II cells' trials.
    assert heldout_sizes("demo", 10000) == (10000 - 714 * 4, 714, 4, 200)
    with pytest.raises(ConfigError, match="--fit-trials must be at least 8 trials, not 7"):
        fit_sizes("demo", 7)
    # The command refuses a bad size before any trial runs (no store is created).
    proc = subprocess.run(
        [sys.executable, "-m", "arplace_drake.cli", "experiment", "calibration", "--profile", "tiny"]
        + ["--fit-trials", "3", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode != 0 and "--fit-trials must be at least 4 trials, not 3" in proc.stderr
    assert not (tmp_path / "out" / "trials.sqlite").exists()
