"""Calibration of the ARPLACE map: from the Monte-Carlo share to the success rate a user sees.

The map's raw value in a cell is the share of Monte-Carlo draws of the cup whose PDM
boundary contains the cell (blurred by a Gaussian of ``blur`` metres, so that a draw's
boundary is a soft edge and the Monte-Carlo noise is smoothed). That share is not a success
rate: a base inside the true cup's boundary does not always succeed (the PDM's boundary of a
cup it was not fitted to is off by centimetres; with an uncertain cup, the arm path planned
around the estimate can skim the true cup), and the cell the goal selector picks is, among
many near-equal cells, one where the model happens to be most generous (the optimizer's
curse: the chosen goal's share is biased upwards).

So two monotone maps are fitted by centred isotonic regression on held-out trials, each on
the use it serves: ``cell`` on trials at random goals (the value a user reads off any cell), ``goal`` on
trials at the goals the selector chose (the value reported for the chosen goal). Both are
stored as breakpoints and applied by linear interpolation.

How far the chosen goal's share is from its rate depends on the belief's uncertainty too: the
flatter the map, the more its best cell is the best by luck (measured on the second robot's box: with
a certain cup a share of 0.96 came true in every trial, with a variance of 0.04 m^2 a lower share was
too hopeful). So the goal map is fitted once per band of the belief's variance (:data:`VARIANCE_BANDS`:
a certain cup, up to 0.01 m^2, beyond), and a map uses its belief's band
(:meth:`MapCalibration.for_variance`). A band whose goals' trials all had one outcome (a certain cup's
chosen goals all succeed) is the constant (successes + 1) / (trials + 2); one of fewer than 10 trials
takes the fit over every band. The cell map is fitted over every band (fitted per band as well, it
did worse on held-out trials of the B21: a band's random cells are mostly far from any region).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from sklearn.isotonic import IsotonicRegression

from arplace_drake.errors import ArplaceError


class CalibrationError(ArplaceError, ValueError):
    """Data a calibration cannot be fitted to, or a stored calibration that is not valid."""


# Upper edges of the belief variance bands (m^2; the last band is open): a certain cup, up to
# 0.01, beyond (Table II's three covariances fall one in each).
VARIANCE_BANDS = (0.0, 0.01)


def _isotonic(u, y) -> tuple[list, list]:
    """Centred isotonic regression (Oron and Flournoy, 2017).

    The isotonic fit's blocks, each put at the mean share of its trials, joined by straight
    lines: monotone like the isotonic fit, without its steps.
    """
    u, y = np.asarray(u, float), np.asarray(y, float)
    if len(u) < 10 or len(np.unique(y)) < 2:
        raise CalibrationError(
            f"a calibration needs at least 10 trials with both outcomes, got {len(u)} ({int(y.sum())} successes)"
        )
    fitted = IsotonicRegression(y_min=0.0, y_max=1.0, out_of_bounds="clip").fit_transform(u, y)
    levels = np.unique(fitted)
    centres = np.array([u[fitted == v].mean() for v in levels])
    x, ys = centres.tolist(), levels.tolist()
    # The ends stay flat out to the data's range (and to 0 and 1).
    return [min(0.0, float(u.min())), *x, max(1.0, float(u.max()))], [ys[0], *ys, ys[-1]]


@dataclasses.dataclass
class MapCalibration:
    """Two monotone maps from the map's blurred share to a success probability."""

    # Gaussian blur of the share map, metres (standard deviation).
    blur: float
    # Breakpoints (share, success rate) of the calibration of any cell ...
    cell_x: list
    cell_y: list
    # ... and of the goal the selector chose.
    goal_x: list
    goal_y: list
    # Trials each was fitted to.
    n_cell: int = 0
    n_goal: int = 0
    # Upper edges of the belief variance bands and, per band, its own calibration (a MapCalibration
    # without bands); empty: these maps serve every variance.
    band_edges: list = dataclasses.field(default_factory=list)
    bands: list = dataclasses.field(default_factory=list)

    @classmethod
    def fit(
        cls,
        blur: float,
        cell_share,
        cell_success,
        goal_share,
        goal_success,
        goal_variance=None,
        band_edges=VARIANCE_BANDS,
    ) -> "MapCalibration":
        """Fits both maps: shares of the blurred map at trials' goals, and the trials' outcomes.

        With the variances (m^2) of the chosen goals' beliefs, the goal map is fitted per band of
        ``band_edges`` as well (see the module docstring); the cell map serves every band.
        """
        cx, cy = _isotonic(cell_share, cell_success)
        gx, gy = _isotonic(goal_share, goal_success)
        pooled = cls(float(blur), cx, cy, gx, gy, len(cell_share), len(goal_share))
        if goal_variance is None:
            return pooled
        share, success, variance = (np.asarray(a, float) for a in (goal_share, goal_success, goal_variance))
        bands = []
        for b in range(len(band_edges) + 1):
            k = _band(variance, band_edges) == b
            try:
                bx, by = _band_fit(share[k], success[k])
            except CalibrationError:  # too few trials: the fit over every band
                bands.append(pooled)
            else:
                bands.append(dataclasses.replace(pooled, goal_x=bx, goal_y=by, n_goal=int(k.sum())))
        return dataclasses.replace(pooled, band_edges=[float(e) for e in band_edges], bands=bands)

    def for_variance(self, variance: float) -> "MapCalibration":
        """The calibration of a belief of this variance, m^2 (its band's; itself when it has no bands)."""
        if not self.bands:
            return self
        return self.bands[int(_band(np.array([variance], float), self.band_edges)[0])]

    def cell(self, share) -> np.ndarray:
        """The success probability of a base at a cell of this share."""
        return np.interp(share, self.cell_x, self.cell_y)

    def goal(self, share) -> np.ndarray:
        """The success probability of the goal the selector chose, at a cell of this share."""
        return np.interp(share, self.goal_x, self.goal_y)

    def to_dict(self) -> dict:
        """JSON-able data (kept in the PDM file's metadata)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "MapCalibration":
        """The calibration of :meth:`to_dict`; refuses one that is not a pair of monotone maps in [0, 1]."""
        try:
            c = cls(**d)
            arrays = [np.asarray(v, float) for v in (c.cell_x, c.cell_y, c.goal_x, c.goal_y)]
            edges = np.asarray(c.band_edges, float)
            bands = [b if isinstance(b, dict) else None for b in c.bands]
        except (TypeError, ValueError) as e:
            raise CalibrationError(f"not a map calibration ({e})") from None
        if c.bands or c.band_edges:
            if (
                None in bands
                or any("bands" in b and b["bands"] for b in bands)
                or edges.ndim != 1
                or not np.all(np.isfinite(edges))
                or np.any(np.diff(edges) <= 0)
                or len(bands) != len(edges) + 1
            ):
                raise CalibrationError(
                    "not a map calibration: its bands need increasing finite edges and one calibration more"
                )
            c.band_edges, c.bands = edges.tolist(), [cls.from_dict(b) for b in bands]
        cx, cy, gx, gy = arrays
        ok = (
            np.isfinite(c.blur)
            and 0 <= c.blur <= 0.5
            and all(np.all(np.isfinite(a)) and a.ndim == 1 and len(a) for a in arrays)
            and len(cx) == len(cy)
            and len(gx) == len(gy)
            and all(np.all(np.diff(a) >= 0) for a in arrays)
            and all(np.all((a >= 0) & (a <= 1)) for a in (cy, gy))
        )
        if not ok:
            raise CalibrationError(
                "not a map calibration: breakpoints must be finite, increasing, and the probabilities in [0, 1]"
            )
        return c


def _band_fit(u, y) -> tuple[list, list]:
    """A band's map: the isotonic fit, or a constant where its trials all had one outcome.

    The constant is (successes + 1) / (trials + 2), the rate's posterior mean under a uniform
    prior, for 10 trials or more.
    """
    u, y = np.asarray(u, float), np.asarray(y, float)
    if len(u) >= 10 and len(np.unique(y)) == 1:
        rate = (y.sum() + 1.0) / (len(y) + 2.0)
        return [0.0, 1.0], [float(rate), float(rate)]
    return _isotonic(u, y)


def _band(variance: np.ndarray, edges) -> np.ndarray:
    """The band of each variance: the first whose upper edge it does not exceed (the last is open)."""
    return np.searchsorted(np.asarray(edges, float), np.asarray(variance, float), side="left")


def expected_calibration_error(predicted, outcome, bins: int = 10) -> float:
    """Expected calibration error.

    Expected calibration error: the count-weighted mean |mean prediction - success rate| over
    equal-width bins of the prediction.
    """
    p, y = np.asarray(predicted, float), np.asarray(outcome, float)
    idx = np.minimum((p * bins).astype(int), bins - 1)
    return float(
        sum(np.mean(idx == b) * abs(p[idx == b].mean() - y[idx == b].mean()) for b in range(bins) if np.any(idx == b))
    )


def reliability(predicted, outcome, bins: int = 10) -> list[dict]:
    """The reliability diagram's bins: range, trials, mean prediction, success rate."""
    p, y = np.asarray(predicted, float), np.asarray(outcome, float)
    idx = np.minimum((p * bins).astype(int), bins - 1)
    return [
        {
            "low": b / bins,
            "high": (b + 1) / bins,
            "trials": int(np.sum(idx == b)),
            "predicted": round(float(p[idx == b].mean()), 4),
            "realized": round(float(y[idx == b].mean()), 4),
        }
        for b in range(bins)
        if np.any(idx == b)
    ]
