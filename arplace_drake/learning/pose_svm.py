"""Success over base *poses* relative to the cup: (dx, dy, heading offset), beyond the paper.

The paper's controller always faces the cup, so a base position is two numbers. With the
arm mounted off the base's centre line, turning the base changes how far the shoulder is
from the cup, so the heading offset (radians, counter-clockwise from facing the cup) is a
third parameter. :class:`PoseSvm` is an RBF-SVM over (dx, dy, heading * heading_scale):
``heading_scale`` (metres per radian) makes a heading step comparable to a step on the
floor. Its zero level set is the boundary in pose space; :meth:`PoseSvm.best_pose` is the
goal selector: the pose of a grid with the largest decision value, the one most surely
inside.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from arplace_drake.learning.rbf import rbf_svc, two_classes


class PoseSvm(ClassifierMixin, BaseEstimator):
    """RBF-SVM over (dx, dy, heading offset).

    Args:
        sigma: kernel width, metres (after scaling the heading).
        C: cost of misclassification.
        heading_scale: metres per radian of heading.
    """

    def __init__(self, sigma: float = 0.08, C: float = 20.0, heading_scale: float = 0.25):
        self.sigma, self.C, self.heading_scale = sigma, C, heading_scale

    def _scaled(self, X) -> np.ndarray:
        X = np.asarray(X, float).reshape(-1, 3)
        return X * [1.0, 1.0, self.heading_scale]

    def fit(self, X, y) -> "PoseSvm":
        """Fits the SVM to poses X (N, 3) and outcomes y (True: success)."""
        y = np.asarray(y).reshape(-1)
        if len(y) != len(np.asarray(X).reshape(-1, 3)):
            raise ValueError("as many labels as poses are needed")
        self.classes_ = two_classes(y)
        self.svc_ = rbf_svc(self.sigma, self.C).fit(self._scaled(X), y == self.classes_[1])
        return self

    def decision_function(self, X) -> np.ndarray:
        """Positive where success is predicted, for poses (N, 3)."""
        check_is_fitted(self, "svc_")
        return self.svc_.decision_function(self._scaled(X))

    def predict(self, X) -> np.ndarray:
        """The predicted class of poses: True (success) where the decision is positive."""
        decision = self.decision_function(X)
        return self.classes_[(decision > 0.0).astype(int)]

    def best_pose(self, lower, upper, headings, step: float = 0.025) -> tuple[np.ndarray, float]:
        """The most confident pose on a grid.

        The pose (dx, dy, heading) of the grid over [lower, upper] x headings with the
        largest decision value (ties: the first in grid order), and that value.
        """
        xs = np.arange(lower[0] + step / 2, upper[0], step)
        ys = np.arange(lower[1] + step / 2, upper[1], step)
        grid = np.stack(np.meshgrid(xs, ys, np.asarray(headings, float), indexing="ij"), -1).reshape(-1, 3)
        f = self.decision_function(grid)
        k = int(np.argmax(f))
        return grid[k], float(f[k])
