"""The classification boundary of successful base positions for one cup position (§V).

``SvmBoundary`` is a scikit-learn style estimator: an SVM with a Gaussian (RBF) kernel of
width ``sigma`` (metres) and cost ``C`` over base positions relative to the cup, and the
boundary as a closed polygon: the zero contour of the decision function around the
successes. The paper's preset is sigma = 0.03, C = 20 (:data:`PAPER`).
"""

from __future__ import annotations

import contourpy
import numpy as np
from matplotlib.path import Path
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from arplace_drake.learning.rbf import BoundaryError, rbf_svc, two_classes

PAPER = {"sigma": 0.03, "C": 20.0}
OPEN_REGIONS = ("raise", "clip")


class SvmBoundary(ClassifierMixin, BaseEstimator):
    """RBF-SVM over base positions (relative to the cup) and its zero-level polygon.

    Args:
        sigma: kernel width, metres (gamma = 1 / (2 sigma^2)).
        C: cost of misclassification.
        resolution: grid step for tracing the boundary, metres.
        margin: how far beyond the data the boundary is traced, metres.
        open_regions: what :attr:`boundary` does when the success region reaches the edge of
            the traced area: "raise" a BoundaryError, or "clip" the region to the box the
            samples span (nothing is known beyond it), so that the boundary follows that
            box's edge there.
    """

    def __init__(
        self,
        sigma: float = 0.03,
        C: float = 20.0,
        resolution: float = 0.01,
        margin: float = 0.15,
        open_regions: str = "raise",
    ):
        self.sigma = sigma
        self.C = C
        self.resolution = resolution
        self.margin = margin
        self.open_regions = open_regions

    def fit(self, X, y) -> "SvmBoundary":
        """Fits the SVM to base positions X (N, 2) and outcomes y (True: success)."""
        if self.open_regions not in OPEN_REGIONS:
            raise ValueError(f"open_regions must be 'raise' or 'clip', not {self.open_regions!r}")
        X = np.asarray(X, float).reshape(-1, 2)
        y = np.asarray(y).reshape(-1)
        if len(X) != len(y):
            raise ValueError(f"{len(X)} positions but {len(y)} labels")
        self.classes_ = two_classes(y)
        self.svc_ = rbf_svc(self.sigma, self.C).fit(X, y == self.classes_[1])
        self.data_lower_, self.data_upper_ = X.min(axis=0), X.max(axis=0)
        self.lower_ = self.data_lower_ - self.margin
        self.upper_ = self.data_upper_ + self.margin
        self.boundary_ = None
        return self

    def decision_function(self, X) -> np.ndarray:
        """Signed distance-like score of base positions (N, 2): positive where success is predicted."""
        check_is_fitted(self, "svc_")
        return self.svc_.decision_function(np.asarray(X, float).reshape(-1, 2))

    def predict(self, X) -> np.ndarray:
        """The predicted class of base positions: True (success) where the decision is positive."""
        decision = self.decision_function(X)
        return self.classes_[(decision > 0.0).astype(int)]

    @property
    def boundary(self) -> np.ndarray:
        """The boundary polygon.

        (M, 2) closed polygon (first point not repeated), counter-clockwise: the zero
        contour of the decision function enclosing the most predicted successes.

        Raises:
            BoundaryError: when the success region reaches the edge of the traced area, so
                that no closed contour encloses it.
        """
        check_is_fitted(self, "svc_")
        if self.boundary_ is None:
            self.boundary_ = self._trace()
        return self.boundary_

    def _trace(self) -> np.ndarray:
        return trace_boundary(
            self.decision_function,
            self.lower_,
            self.upper_,
            (self.data_lower_, self.data_upper_),
            self.resolution,
            self.open_regions,
        )


def trace_boundary(decision, lower, upper, data_box, resolution: float, open_regions: str = "raise") -> np.ndarray:
    """The zero-level polygon of a decision function over base positions, enclosing the most successes.

    Args:
        decision: callable (N, 2) positions -> (N,) scores, positive where success is predicted.
        lower: the traced area's lower corner.
        upper: its upper corner.
        data_box: (lower, upper) of the samples; with ``open_regions="clip"`` a region reaching
            the traced area's edge is clipped to it.
        resolution: grid step, metres.
        open_regions: "raise" or "clip" (see :class:`SvmBoundary`).

    Returns:
        (M, 2) closed polygon (first point not repeated), counter-clockwise.

    Raises:
        BoundaryError: no closed contour (or, with "raise", a region reaching the edge).
    """
    xs = np.arange(lower[0], upper[0] + resolution, resolution)
    ys = np.arange(lower[1], upper[1] + resolution, resolution)
    G = np.stack(np.meshgrid(xs, ys, indexing="xy"), -1)
    F = decision(G.reshape(-1, 2)).reshape(G.shape[:2])
    if (F[0] > 0).any() or (F[-1] > 0).any() or (F[:, 0] > 0).any() or (F[:, -1] > 0).any():
        if open_regions == "raise":
            raise BoundaryError(
                "the success region reaches the edge of the sampled area: the boundary "
                "is not closed (sample a larger area)"
            )
        outside = np.any((G < data_box[0]) | (G > data_box[1]), axis=-1)
        F = np.where(outside, np.minimum(F, -1e-6), F)
    lines = contourpy.contour_generator(xs, ys, F).lines(0.0)
    closed = [ln for ln in lines if len(ln) >= 4 and np.allclose(ln[0], ln[-1])]
    if not closed:
        raise BoundaryError("the decision function has no closed zero contour")
    # The polygon enclosing the most grid cells predicted successful.
    pos = G[F > 0]
    best = max(closed, key=lambda ln: Path(ln).contains_points(pos).sum())
    poly = best[:-1]
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    return poly if area > 0 else poly[::-1]
