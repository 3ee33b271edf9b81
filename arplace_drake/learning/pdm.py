"""Point Distribution Model over classification boundaries (§VI-A, after Roduit et al.).

Each boundary (a closed polygon of base positions relative to its cup) is resampled to
``n_points`` points equidistant along its length. Corresponding points are found by the
cyclic shift and direction that minimise the summed distance to a reference, iterated to
the mean. The boundaries form the K x 2n matrix H (x coordinates, then y); P holds the
eigenvectors of its covariance; a boundary is h_k = mean(H) + P b_k, with deformation modes
b_k (the rows of B). As many modes are kept as explain ``variance_kept`` of the variance.
The modes are related to the task parameters T (the cup's x, y) linearly:
B ~ [1 T] W, W by least squares (the paper's W = [1 T] / B^T).

Task parameters outside the training range (by more than ``extrapolation_margin``) are
clipped to it, with a warning: a boundary extrapolated far is not trustworthy.

A fitted model is saved to one ``.npz`` file (:meth:`PointDistributionModel.save`, atomic)
and read back with :meth:`PointDistributionModel.read`, which refuses other files. The file's
metadata may carry more (the map calibration of an
:class:`~arplace_drake.learning.arplace_model.ArplaceModel`, which is what users load).
"""

from __future__ import annotations

import io
import json
import os
import warnings

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

from arplace_drake.errors import ArplaceError, reason, shown
from arplace_drake.files import FileError, atomic_write, read_npz


class PdmError(ArplaceError, ValueError):
    """Boundaries or task parameters a PDM cannot be fitted to."""


def resample_closed(polygon: np.ndarray, n: int) -> np.ndarray:
    """N points equidistant along a closed polygon's perimeter, from its first vertex."""
    P = np.asarray(polygon, float)
    ring = np.vstack([P, P[:1]])
    seg = np.linalg.norm(np.diff(ring, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        raise PdmError("a boundary with zero length")
    t = np.arange(n) * (s[-1] / n)
    return np.column_stack([np.interp(t, s, ring[:, 0]), np.interp(t, s, ring[:, 1])])


def align(reference: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points reordered (cyclic shift and direction, order kept) to be nearest the reference."""
    n = len(points)
    best, best_cost = points, np.inf
    for seq in (points, points[::-1]):
        for shift in range(n):
            cand = np.roll(seq, -shift, axis=0)
            cost = np.linalg.norm(cand - reference, axis=1).sum()
            if cost < best_cost:
                best, best_cost = cand, cost
    return best


FORMAT = "arplace-pdm"
FORMAT_VERSION = 1
# A PDM file and each of its arrays are small: 12 boundaries of 20 points make kilobytes.
MAX_FILE_BYTES, MAX_MEMBER_BYTES = 10_000_000, 2_000_000
_FITTED = ("points_", "mean_", "explained_variance_ratio_", "P_", "B_", "W_", "T_min_", "T_max_", "correlations_")


class PointDistributionModel(BaseEstimator):
    """Boundaries as a mean shape plus a few deformation modes, driven by task parameters.

    Args:
        n_points: points per boundary (the paper: 20).
        variance_kept: share of the variance the kept modes explain (the paper: 0.96).
        extrapolation_margin: how far beyond the training range task parameters may go
            before they are clipped, metres.
    """

    def __init__(self, n_points: int = 20, variance_kept: float = 0.96, extrapolation_margin: float = 0.05):
        self.n_points = n_points
        self.variance_kept = variance_kept
        self.extrapolation_margin = extrapolation_margin

    def fit(self, boundaries, T) -> "PointDistributionModel":
        """Fits the model to boundaries (K polygons relative to their cups) and task parameters T (K, 2)."""
        T = np.asarray(T, float).reshape(-1, 2)
        if len(boundaries) != len(T):
            raise PdmError(f"{len(boundaries)} boundaries but {len(T)} task parameter rows")
        if len(T) < 3:
            raise PdmError(f"a PDM needs at least 3 boundaries, got {len(T)}")
        pts = [resample_closed(b, self.n_points) for b in boundaries]
        ref = pts[0]
        for _ in range(5):  # align to the mean, then re-estimate it
            pts = [align(ref, p) for p in pts]
            ref = np.mean(pts, axis=0)
        self.points_ = np.array(pts)  # (K, n, 2)
        H = np.concatenate([self.points_[:, :, 0], self.points_[:, :, 1]], axis=1)  # (K, 2n)
        self.mean_ = H.mean(axis=0)
        evals, evecs = np.linalg.eigh(np.cov(H, rowvar=False))
        order = np.argsort(evals)[::-1]
        evals, evecs = np.maximum(evals[order], 0.0), evecs[:, order]
        self.explained_variance_ratio_ = evals / evals.sum() if evals.sum() > 0 else evals
        self.n_modes_ = int(np.searchsorted(np.cumsum(self.explained_variance_ratio_), self.variance_kept - 1e-12) + 1)
        self.n_modes_ = min(self.n_modes_, len(T) - 1)
        self.P_ = evecs[:, : self.n_modes_]
        self.B_ = (H - self.mean_) @ self.P_  # (K, m)
        A = np.column_stack([np.ones(len(T)), T])
        self.W_, *_ = np.linalg.lstsq(A, self.B_, rcond=None)  # (3, m)
        self.T_min_, self.T_max_ = T.min(axis=0), T.max(axis=0)
        self.correlations_ = np.array(
            [
                [abs(np.corrcoef(self.B_[:, j], T[:, i])[0, 1]) if T[:, i].std() > 0 else 0.0 for i in range(2)]
                for j in range(self.n_modes_)
            ]
        )
        return self

    def outside_range(self, T) -> np.ndarray:
        """Task parameters beyond the training range.

        Which task parameters (N, 2) lie beyond the training range by more than the margin
        (their boundaries are those of the nearest task in range).
        """
        check_is_fitted(self, "W_")
        T = np.atleast_2d(np.asarray(T, float))
        lo, hi = self.T_min_ - self.extrapolation_margin, self.T_max_ + self.extrapolation_margin
        return np.any((T < lo) | (T > hi), axis=1)

    def predict(self, T) -> np.ndarray:
        """Boundaries (N, n_points, 2) relative to the cup for task parameters T (N, 2)."""
        check_is_fitted(self, "W_")
        T = np.atleast_2d(np.asarray(T, float))
        if not np.all(np.isfinite(T)):
            raise PdmError(f"task parameters must be finite, not {T[~np.isfinite(T).all(axis=1)][:3].tolist()}")
        lo, hi = self.T_min_ - self.extrapolation_margin, self.T_max_ + self.extrapolation_margin
        if np.any(T < lo) or np.any(T > hi):
            warnings.warn(
                f"task parameters outside the training range {self.T_min_.tolist()}..{self.T_max_.tolist()} "
                f"(+-{self.extrapolation_margin} m) are clipped to it",
                stacklevel=2,
            )
            T = np.clip(T, lo, hi)
        b = np.column_stack([np.ones(len(T)), T]) @ self.W_
        H = self.mean_ + b @ self.P_.T
        n = self.n_points
        return np.stack([H[:, :n], H[:, n:]], axis=-1)

    # -- persistence ----------------------------------------------------------------------

    def save(self, path: str | os.PathLike, *, extra: dict | None = None) -> None:
        """Writes the fitted model to one .npz file, atomically, with ``extra`` metadata (JSON) beside it."""
        if not hasattr(self, "W_"):
            raise PdmError("only a fitted PointDistributionModel can be saved")
        meta = {
            **(extra or {}),
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "n_points": self.n_points,
            "variance_kept": self.variance_kept,
            "extrapolation_margin": self.extrapolation_margin,
            "n_modes": self.n_modes_,
        }
        buf = io.BytesIO()
        np.savez_compressed(
            buf, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **{k: getattr(self, k) for k in _FITTED}
        )
        atomic_write(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> "PointDistributionModel":
        """Reads a model written by :meth:`save` (see :meth:`read`)."""
        return cls.read(path)[0]

    @classmethod
    def read(cls, path: str | os.PathLike) -> "tuple[PointDistributionModel, dict]":
        """Reads a model written by :meth:`save`, and the file's metadata.

        Every member's size is checked before it is inflated, and the arrays must be finite
        and of consistent shapes.

        Raises:
            PdmError: the file is missing, not a PDM file, corrupted, of another version, or
                holds arrays that are not finite or do not fit together.
        """
        try:
            arrays = read_npz(
                path, "PDM file", {k: MAX_MEMBER_BYTES for k in ("meta", *_FITTED)}, max_file_bytes=MAX_FILE_BYTES
            )
            meta = json.loads(arrays.pop("meta").tobytes().decode())
        except FileError as e:
            raise PdmError(str(e)) from None
        except Exception as e:  # zipfile, zlib and numpy raise many kinds on damaged bytes
            raise PdmError(
                f"{path} is not a readable PDM file (corrupted or truncated?): {type(e).__name__}: {reason(e)}"
            ) from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
            raise PdmError(f"{path} is not a PDM file of version {FORMAT_VERSION}")
        try:
            pdm = cls(int(meta["n_points"]), float(meta["variance_kept"]), float(meta["extrapolation_margin"]))
            pdm.n_modes_ = int(meta["n_modes"])
        except (KeyError, TypeError, ValueError) as e:
            raise PdmError(f"{path}: its metadata lacks or garbles {shown(str(e))}") from None
        for k, v in arrays.items():
            if v.dtype.kind != "f" or not np.all(np.isfinite(v)):
                raise PdmError(f"{path}: array {k} is not all finite numbers")
            setattr(pdm, k, v)
        n, m = pdm.n_points, pdm.n_modes_
        K = len(pdm.points_)
        shapes = {
            "points_": (K, n, 2),
            "mean_": (2 * n,),
            "P_": (2 * n, m),
            "B_": (K, m),
            "W_": (3, m),
            "T_min_": (2,),
            "T_max_": (2,),
            "correlations_": (m, 2),
        }
        for k, shape in shapes.items():
            if getattr(pdm, k).shape != shape:
                raise PdmError(
                    f"{path} holds arrays of inconsistent shapes: {k} is {getattr(pdm, k).shape}, expected {shape}"
                )
        if pdm.explained_variance_ratio_.ndim != 1 or not n >= 1 or not 1 <= m <= 2 * n:
            raise PdmError(f"{path} holds arrays of inconsistent shapes")
        check_fitted_values(pdm, str(path))
        return pdm, meta


# The largest magnitude of a PDM's positions (metres from the cup or the table's frame) and of
# its mode coefficients: fitted models are far inside these; a file beyond them is forged or broken.
MAX_PDM_POSITION = 100.0
MAX_PDM_COEFFICIENT = 1e6


def check_fitted_values(pdm: PointDistributionModel, where: str) -> None:
    """Refuses a loaded model whose values cannot come from :meth:`PointDistributionModel.fit`.

    The training range must be ordered (``T_min_ <= T_max_``), the margin and the variance kept in
    range, the modes orthonormal, positions and coefficients of a plausible size: a model with
    ``W_ = 1e300`` or ``T_min_ > T_max_`` would give a degenerate map and a wrong goal silently.

    Raises:
        PdmError: naming the file and the array or field.
    """
    if not 0.0 <= pdm.extrapolation_margin <= 1.0:
        raise PdmError(f"{where}: extrapolation_margin must be from 0 to 1 m, not {pdm.extrapolation_margin:g}")
    if not 0.0 < pdm.variance_kept <= 1.0:
        raise PdmError(f"{where}: variance_kept must be in (0, 1], not {pdm.variance_kept:g}")
    if np.any(pdm.T_min_ > pdm.T_max_):
        raise PdmError(
            f"{where}: T_min_ {pdm.T_min_.tolist()} exceeds T_max_ {pdm.T_max_.tolist()} (the training "
            f"range of cup positions is empty)"
        )
    for k in ("points_", "mean_", "T_min_", "T_max_"):
        if np.abs(getattr(pdm, k)).max() > MAX_PDM_POSITION:
            raise PdmError(f"{where}: array {k} holds positions beyond {MAX_PDM_POSITION:g} m")
    for k in ("B_", "W_"):
        if np.abs(getattr(pdm, k)).max() > MAX_PDM_COEFFICIENT:
            raise PdmError(f"{where}: array {k} holds coefficients beyond {MAX_PDM_COEFFICIENT:g}")
    if not np.allclose(pdm.P_.T @ pdm.P_, np.eye(pdm.n_modes_), atol=1e-6):
        raise PdmError(f"{where}: array P_ is not a set of orthonormal modes")
    ratio = pdm.explained_variance_ratio_
    if np.any(ratio < -1e-9) or ratio.sum() > 1 + 1e-6:
        raise PdmError(f"{where}: explained_variance_ratio_ must be shares (non-negative, summing to at most 1)")
