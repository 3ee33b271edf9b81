"""The boundary as a function of the cup's position: one SVM over all cups' trials (beyond §VI-A).

The paper's PDM fits an SVM per cup, then a linear model of the boundaries' shape modes on the
cup's position. :class:`PooledBoundary` regresses the boundary on the cup position directly: one
RBF-SVM over (base position relative to the cup, ``cup_scale`` x the cup's position), trained on
every cup's trials at once, whose zero level at a cup is that cup's boundary. Nearby cups share
their trials through the kernel, so a boundary is learnt from more trials than one cup's, and
its shape may change with the cup in any smooth way, not only along a few linear modes.

``cup_scale`` sets how far apart two cups are for the kernel, against base positions: it is
chosen from ``cup_scales`` by cross-validation over the training cups (groups of cups left out,
scored on their own trials), so it is never set on the trials the model is judged on.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

from arplace_drake.learning.rbf import BoundaryError, rbf_svc, two_classes
from arplace_drake.learning.svm_boundary import trace_boundary


class PooledBoundary(BaseEstimator):
    """One RBF-SVM over (base position relative to the cup, scaled cup position) and its boundary per cup.

    Args:
        sigma: kernel width, metres (the per-cup SVM's).
        C: cost of misclassification (the per-cup SVM's).
        cup_scales: candidate scales of the cup's position in the kernel (see the module docstring).
        folds: groups of training cups in the cross-validation that picks the scale.
        resolution, margin: how the boundary is traced (as :class:`SvmBoundary`).
    """

    def __init__(
        self,
        sigma: float = 0.12,
        C: float = 20.0,
        cup_scales: tuple = (0.125, 0.25, 0.5, 1.0),
        folds: int = 4,
        resolution: float = 0.01,
        margin: float = 0.15,
    ):
        self.sigma = sigma
        self.C = C
        self.cup_scales = cup_scales
        self.folds = folds
        self.resolution = resolution
        self.margin = margin

    def fit(self, X, y, T) -> "PooledBoundary":
        """Fits to each cup's base positions X[k] (N_k, 2, relative to the cup), outcomes y[k] and cups T (K, 2)."""
        T = np.asarray(T, float).reshape(-1, 2)
        if not (len(X) == len(y) == len(T)) or len(T) < 2:
            raise ValueError(
                f"need two or more cups with trials each: {len(X)} sets, {len(y)} outcome sets, {len(T)} cups"
            )
        X = [np.asarray(x, float).reshape(-1, 2) for x in X]
        y = [np.asarray(v, bool).reshape(-1) for v in y]
        two_classes(np.concatenate(y))
        groups = np.arange(len(T)) % min(self.folds, len(T))
        scores = {}
        for s in self.cup_scales:
            hits = 0
            for g in np.unique(groups):
                train, test = np.flatnonzero(groups != g), np.flatnonzero(groups == g)
                labels = np.concatenate([y[k] for k in train])
                if len(np.unique(labels)) < 2:
                    continue
                svc = rbf_svc(self.sigma, self.C).fit(self._features(X, T, train, s), labels)
                hits += int(np.sum(svc.predict(self._features(X, T, test, s)) == np.concatenate([y[k] for k in test])))
            scores[s] = hits
        self.cv_hits_ = scores
        self.cup_scale_ = max(self.cup_scales, key=lambda s: (scores[s], -s))  # ties: the smaller scale
        self.svc_ = rbf_svc(self.sigma, self.C).fit(
            self._features(X, T, range(len(T)), self.cup_scale_), np.concatenate(y)
        )
        allX = np.vstack(X)
        self.data_lower_, self.data_upper_ = allX.min(axis=0), allX.max(axis=0)
        return self

    @staticmethod
    def _features(X, T, cups, scale: float) -> np.ndarray:
        return np.vstack([np.column_stack([X[k], np.repeat(scale * T[k][None], len(X[k]), axis=0)]) for k in cups])

    def decision_function(self, X, t) -> np.ndarray:
        """Scores of base positions X (N, 2, relative to the cup) for the cup at t: positive where success."""
        check_is_fitted(self, "svc_")
        X = np.asarray(X, float).reshape(-1, 2)
        t = np.broadcast_to(self.cup_scale_ * np.asarray(t, float).reshape(2), (len(X), 2))
        return self.svc_.decision_function(np.column_stack([X, t]))

    def boundary(self, t) -> np.ndarray:
        """The boundary polygon (M, 2), counter-clockwise, relative to the cup at t; clipped to the data's box.

        Raises:
            BoundaryError: no success region at that cup.
        """
        check_is_fitted(self, "svc_")
        try:
            return trace_boundary(
                lambda P: self.decision_function(P, t),
                self.data_lower_ - self.margin,
                self.data_upper_ + self.margin,
                (self.data_lower_, self.data_upper_),
                self.resolution,
                "clip",
            )
        except BoundaryError as e:
            raise BoundaryError(f"cup {np.round(np.asarray(t, float), 3).tolist()}: {e}") from None
