"""Calibration of the ARPLACE map: from the Monte-Carlo share to the success rate a user sees.

The map's raw value in a cell is the share of Monte-Carlo draws of the cup whose PDM
boundary contains the cell (blurred by a Gaussian of ``blur`` metres, so that a draw's
boundary is a soft edge and the Monte-Carlo noise is smoothed). That share is not a success
rate: a base inside the true cup's boundary does not always succeed (the PDM's boundary of a
cup it was not fitted to is off by centimetres; with an uncertain cup, the arm path planned
around the estimate can skim the true cup), and the cell the goal selector picks is, among
many near-equal cells, one where the model happens to be most generous (the optimizer's
curse: the chosen goal's share is biased upwards).

So two monotone maps are fitted on trials of their own, each on the use it serves: ``cell`` on
trials at random goals (the value a user reads off any cell), ``goal`` on trials at the goals the
selector chose (the value reported for the chosen goal). Over every band of the belief's variance
both are centred isotonic regressions; per band (below) the cell map is a logistic curve. All are
stored as breakpoints and applied by linear interpolation.

How far a share is from its rate depends on the belief's uncertainty too: the flatter the map, the
more its best cell is the best by luck (measured on the second robot's box: with a certain cup a
share of 0.96 came true in every trial, with a variance of 0.04 m^2 a lower share was too hopeful),
and with a certain cup the share's edge is the PDM's boundary itself (measured on the second robot,
16,000 fit trials: cells at shares 0.2 to 0.8 succeeded 10 to 25 points more often with a certain
cup than with a variance up to 0.01 m^2). So both maps are fitted once per band of the belief's
variance as well (:data:`VARIANCE_BANDS`: a certain cup, up to 0.01 m^2, beyond), and a map uses its
belief's band (:meth:`MapCalibration.for_variance`):

* a band's cell map is a logistic curve in the share's logit and its square (three parameters,
  made monotone, stored as breakpoints at :data:`CELL_CURVE_SHARES`): a band's random cells are
  mostly far from any region, and a band's isotonic fit, with a step wherever its trials happen
  to turn, followed their noise (selected by two-fold cross-validation on the fit trials of both
  robots: per band, the logistic passed the calibration test in every band where the isotonic
  per band and the isotonic over every band each failed one); a band of fewer than
  :data:`MIN_CELL_BAND` trials or with one outcome takes the isotonic fit over every band;
* a band's goal map is the isotonic fit of its chosen goals' trials; a band whose goals' trials
  all had one outcome (a certain cup's chosen goals all succeed) is the constant
  (successes + 1) / (trials + 2); one of fewer than 10 trials takes the fit over every band.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from sklearn.isotonic import IsotonicRegression
from sklearn.linear_model import LogisticRegression

from arplace_drake.errors import ArplaceError


class CalibrationError(ArplaceError, ValueError):
    """Data a calibration cannot be fitted to, or a stored calibration that is not valid."""


# Upper edges of the belief variance bands (m^2; the last band is open): a certain cup, up to
# 0.01, beyond (Table II's three covariances fall one in each).
VARIANCE_BANDS = (0.0, 0.01)
# A band's cell map: the fewest trials it is fitted on (else the fit over every band), the shares
# its curve is stored at, and how far from 0 and 1 the share's logit is taken.
MIN_CELL_BAND = 50
CELL_CURVE_SHARES = tuple(np.round(np.linspace(0.0, 1.0, 101), 2).tolist())
LOGIT_CLIP = 0.005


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
        cell_variance=None,
    ) -> "MapCalibration":
        """Fits both maps: shares of the blurred map at trials' goals, and the trials' outcomes.

        With the variances (m^2) of the random cells' and of the chosen goals' beliefs, both maps
        are fitted per band of ``band_edges`` as well (see the module docstring).
        """
        cx, cy = _isotonic(cell_share, cell_success)
        gx, gy = _isotonic(goal_share, goal_success)
        pooled = cls(float(blur), cx, cy, gx, gy, len(cell_share), len(goal_share))
        if goal_variance is None and cell_variance is None:
            return pooled
        cell_u, cell_y, goal_u, goal_y = (
            np.asarray(a, float) for a in (cell_share, cell_success, goal_share, goal_success)
        )
        cell_band = None if cell_variance is None else _band(np.asarray(cell_variance, float), band_edges)
        goal_band = None if goal_variance is None else _band(np.asarray(goal_variance, float), band_edges)
        bands = []
        for b in range(len(band_edges) + 1):
            band = pooled
            if cell_band is not None:
                k = cell_band == b
                if k.sum() >= MIN_CELL_BAND and len(np.unique(cell_y[k])) == 2:
                    bx, by = _logistic_curve(cell_u[k], cell_y[k])
                    band = dataclasses.replace(band, cell_x=bx, cell_y=by, n_cell=int(k.sum()))
            if goal_band is not None:
                k = goal_band == b
                try:
                    bx, by = _band_fit(goal_u[k], goal_y[k])
                except CalibrationError:  # too few trials: the fit over every band
                    pass
                else:
                    band = dataclasses.replace(band, goal_x=bx, goal_y=by, n_goal=int(k.sum()))
            bands.append(band)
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


def _logistic_curve(u, y) -> tuple[list, list]:
    """A band's cell map: P(success) = sigmoid(a + b l + c l^2), l the logit of the share.

    Fitted by logistic regression (scikit-learn's default L2 penalty, C = 1), returned as
    breakpoints at CELL_CURVE_SHARES, made monotone (a running maximum) where the quadratic turns.
    """

    def features(share):
        p = np.clip(np.asarray(share, float), LOGIT_CLIP, 1.0 - LOGIT_CLIP)
        logit = np.log(p / (1.0 - p))
        return np.column_stack([logit, logit**2])

    fit = LogisticRegression(max_iter=5000).fit(features(u), np.asarray(y, float) > 0.5)
    x = np.array(CELL_CURVE_SHARES)
    curve = np.maximum.accumulate(fit.predict_proba(features(x))[:, 1])
    return x.tolist(), np.clip(curve, 0.0, 1.0).tolist()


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
