"""What the SVM learners share.

What the SVM learners share: an RBF support vector classifier of a kernel width in metres,
the two-class check, and the constant fallback for data of one class.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.svm import SVC

from arplace_drake.errors import ArplaceError


class BoundaryError(ArplaceError, ValueError):
    """The data cannot give a closed boundary (one class only, or an open contour)."""


def rbf_svc(sigma: float, C: float) -> SVC:
    """An unfitted RBF-SVC with kernel width sigma (gamma = 1 / (2 sigma^2)) and cost C."""
    return SVC(kernel="rbf", gamma=1.0 / (2.0 * sigma**2), C=C)


def two_classes(y) -> np.ndarray:
    """The labels' classes, sorted; a BoundaryError unless there are exactly two."""
    classes = np.unique(y)
    if len(classes) > 2:
        raise ValueError(f"only two classes (success, failure) are supported, got {len(classes)}")
    if len(classes) < 2:
        kind = "succeeded" if len(classes) and bool(classes[0]) else "failed"
        raise BoundaryError(
            f"all {len(y)} trials {kind}: a boundary needs successes and failures (only one class: {classes.tolist()})"
        )
    return classes


class ConstantClassifier(ClassifierMixin, BaseEstimator):
    """Predicts one label everywhere: the majority of its training labels (False when none).

    What a learner falls back to when every training trial had the same outcome.
    """

    def fit(self, X, y) -> "ConstantClassifier":
        """Learns the majority label."""
        y = np.asarray(y, bool).reshape(-1)
        self.value_ = bool(np.mean(y) >= 0.5) if len(y) else False
        self.classes_ = np.array([False, True])
        return self

    def predict(self, X) -> np.ndarray:
        """The label for every row of X."""
        return np.full(len(X), self.value_)


def fit_or_constant(estimator, X, y):
    """The estimator fitted to (X, y), or a :class:`ConstantClassifier` when y has one class."""
    try:
        return estimator.fit(X, y)
    except BoundaryError:
        return ConstantClassifier().fit(X, y)
