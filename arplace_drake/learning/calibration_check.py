"""Can the measurement tell a calibrated map from a miscalibrated one? Statistics with their noise.

An expected calibration error (ECE) on n trials is not 0 even for a perfect map: its outcomes
are Bernoulli draws, so the binned rates scatter around the predictions. Three statistics
make a calibration claim one that can fail:

* the ECE's **null distribution** for these predictions and this n: outcomes simulated as
  Bernoulli(p) from the map's own predictions, the ECE of each simulation; the measured ECE is
  compared with its median and 95th percentile (:func:`null_ece`);
* a **smoothed ECE** (:func:`smooth_ece`): the mean absolute kernel-smoothed residual
  E[y - p | p] (a Gaussian kernel of ``bandwidth`` over the prediction, Nadaraya-Watson on a
  grid), which does not depend on bin edges, with a percentile-bootstrap interval over trials;
* **Spiegelhalter's Z test** (:func:`spiegelhalter_z`): under perfect calibration
  Z = sum (y - p)(1 - 2p) / sqrt(sum (1 - 2p)^2 p (1 - p)) is approximately standard normal;
  its two-sided p-value. It weighs residuals by (1 - 2p), so it detects over- and
  under-confidence but is blind to a miscalibration symmetric about p = 1/2 (a rate of p^2 for
  predictions uniform on [0, 1]); the ECE against its null catches that one.

:func:`calibration_check` reports all of them for one set of (prediction, outcome) pairs.
Outcomes may be rates of repeated trials at one prediction given once per trial (as the
chosen goals' are): the statistics are those of the trials.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import norm

from arplace_drake.learning.calibration import expected_calibration_error, reliability

# The smoothed ECE's kernel bandwidth over the prediction, and its evaluation grid.
BANDWIDTH = 0.05
GRID = np.linspace(0.0, 1.0, 101)


def null_ece(predicted, *, bins: int = 10, n_sim: int = 1000, seed: int = 0) -> np.ndarray:
    """ECEs (n_sim,) of outcomes drawn as Bernoulli(p) from the predictions: what perfect calibration reads.

    The simulations are drawn as ``n_sim`` successive ``rng.random(n)`` calls would draw them and
    binned at once (the bins depend on the predictions alone), in blocks of bounded memory.
    """
    p = np.clip(np.asarray(predicted, float), 0.0, 1.0)
    rng = np.random.default_rng(seed)
    idx = np.minimum((p * bins).astype(int), bins - 1)
    used = np.unique(idx)
    onehot = (idx[:, None] == used[None, :]).astype(float)  # (n, B)
    count = onehot.sum(axis=0)
    mean_p = (p @ onehot) / count
    out, block = [], max(1, 4_000_000 // max(len(p), 1))
    for start in range(0, n_sim, block):
        y = rng.random((min(block, n_sim - start), len(p))) < p
        rate = (y @ onehot) / count
        out.append(np.abs(mean_p - rate) @ (count / len(p)))
    return np.concatenate(out)


def _kernel(p: np.ndarray, bandwidth: float) -> np.ndarray:
    """(len(GRID), n) Gaussian kernel weights of each prediction at each grid point."""
    return np.exp(-0.5 * ((GRID[:, None] - p[None, :]) / bandwidth) ** 2)


def _smoothed_ece(w: np.ndarray, p: np.ndarray, r: np.ndarray, c: np.ndarray) -> float:
    """Mean |E[residual | prediction]| over trials taken c times each (Nadaraya-Watson on GRID, then at each p)."""
    on_grid = (w @ (c * r)) / np.maximum(w @ c, 1e-300)
    return float(np.abs(np.interp(p, GRID, on_grid)) @ c / c.sum())


def smooth_ece(predicted, outcome, *, bandwidth: float = BANDWIDTH, n_boot: int = 200, seed: int = 0):
    """The smoothed ECE and its 95 % percentile-bootstrap interval over trials.

    A bootstrap sample is the trials' multiplicities (how often each was drawn), so the kernel
    is computed once.

    Returns:
        (smoothed ECE, [lower, upper]).
    """
    p, y = np.asarray(predicted, float), np.asarray(outcome, float)
    w, r = _kernel(p, bandwidth), y - p
    value = _smoothed_ece(w, p, r, np.ones(len(p)))
    rng = np.random.default_rng(seed)
    boot = [
        _smoothed_ece(w, p, r, np.bincount(rng.integers(0, len(p), len(p)), minlength=len(p)).astype(float))
        for _ in range(n_boot)
    ]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return value, [float(lo), float(hi)]


def spiegelhalter_z(predicted, outcome) -> tuple[float, float]:
    """Spiegelhalter's Z statistic and its two-sided p-value (large p: no evidence of miscalibration)."""
    p, y = np.asarray(predicted, float), np.asarray(outcome, float)
    var = np.sum((1 - 2 * p) ** 2 * p * (1 - p))
    if var <= 0:  # every prediction 0, 1/2 or 1: the test has nothing to weigh
        return 0.0, 1.0
    z = float(np.sum((y - p) * (1 - 2 * p)) / np.sqrt(var))
    return z, float(2 * norm.sf(abs(z)))


def calibration_check(predicted, outcome, *, bins: int = 10, seed: int = 0) -> dict:
    """The ECE against its null, the smoothed ECE with its interval, and Spiegelhalter's test (JSON-able)."""
    p, y = np.asarray(predicted, float), np.asarray(outcome, float)
    null = null_ece(p, bins=bins, seed=seed)
    sm, ci = smooth_ece(p, y, seed=seed)
    z, pz = spiegelhalter_z(p, y)
    return {
        "trials": len(p),
        "expected_calibration_error": round(expected_calibration_error(p, y, bins), 4),
        "null_ece_median": round(float(np.median(null)), 4),
        "null_ece_p95": round(float(np.percentile(null, 95)), 4),
        "smooth_ece": round(sm, 4),
        "smooth_ece_ci": [round(v, 4) for v in ci],
        "calibration_test_z": round(z, 3),
        "calibration_test_p": round(pz, 4),
    }


def null_band(predicted, *, bins: int = 10, n_sim: int = 1000, seed: int = 0) -> list[dict]:
    """Per reliability bin, the 95 % band of the success rate perfect calibration would give there."""
    p = np.clip(np.asarray(predicted, float), 0.0, 1.0)
    rng = np.random.default_rng(seed)
    idx = np.minimum((p * bins).astype(int), bins - 1)
    out = []
    for b in reliability(p, p, bins):
        q = p[idx == min(int(b["low"] * bins + 1e-9), bins - 1)]
        rates = (rng.random((n_sim, len(q))) < q).mean(axis=1)
        lo, hi = np.percentile(rates, [2.5, 97.5])
        out.append({"predicted": b["predicted"], "low": float(lo), "high": float(hi)})
    return out
