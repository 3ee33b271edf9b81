"""The ARPLACE probability map (§VI-B): Monte-Carlo over the uncertain cup position.

N cup positions are drawn from the belief (mean, covariance in the table-top frame); the
PDM gives each its boundary; a cell's share is the share of boundaries that contain its
centre. Cells are 2.5 cm by default, the map is in the world frame.

Beyond the paper, three changes make the map's values the success rates a user sees
(``arplace experiment calibration`` measures them on held-out trials):

* the draws are scrambled Sobol points mapped through the belief's Gaussian (``sampling:
  sobol``), not pseudo-random ones, so that 128 draws integrate about as well as thousands
  and the best cell does not jump about with the seed;
* the share is blurred by a Gaussian of ``blur`` metres: a boundary is a soft edge;
* a calibrated model (:class:`~arplace_drake.learning.arplace_model.ArplaceModel` with a
  :class:`~arplace_drake.learning.calibration.MapCalibration`) maps the blurred share to a
  success rate, one map for any cell and one for the goal the selector picks (which is biased
  upwards by being the maximum).

``ArplaceConfig.uncalibrated()`` gives the paper's map (100 pseudo-random draws, no blur,
the raw share) for comparison.

:func:`rasterise_polygons` counts, for every cell of a grid, how many of N polygons contain
its centre, by scanlines: the edges of a polygon cross a row's centre line an even number
of times, and sorted along the row the crossings pair up into the spans inside it (the
crossing-number rule). Each span adds one from its first to its last cell, via a running
sum over the row, for all polygons at once. :func:`rasterise_reference` is the straightforward per-sample,
per-cell point-in-polygon test it is checked and timed against
(``scripts/bench_arplace.py``).
"""

import dataclasses
import warnings

import numpy as np
from matplotlib.path import Path
from scipy.ndimage import gaussian_filter
from scipy.stats import norm, qmc

from arplace_drake.config import ArplaceConfig, TablePose
from arplace_drake.errors import ConfigError
from arplace_drake.grid import Grid2D
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.learning.calibration import MapCalibration
from arplace_drake.learning.pdm import PointDistributionModel
from arplace_drake.localization import check_covariance
from arplace_drake.task import Task, load_task


@dataclasses.dataclass
class ProbabilityMap(Grid2D):
    """An ARPLACE map: success rates on floor cells of the world (values in [0, 1]), and their making.

    ``values`` are the calibrated success rates when a calibration was applied, else ``share``
    itself. :meth:`empty` is the map of no belief (what a system outputs while it cannot use
    its belief): one cell of value 0 and no ``belief``.
    """

    # The blurred share of Monte-Carlo draws whose boundary holds each cell (nx, ny).
    share: np.ndarray | None = None
    # The calibration applied to the share (None: values are the share).
    calibration: MapCalibration | None = None
    # The share of draws whose cup lies beyond the PDM's training range (the map extrapolates there).
    clipped_share: float = 0.0
    # The believed cup's (x, y) in the world, metres: a base at any cell faces it (None: no map).
    belief: tuple[float, float] | None = None
    # A several-arm map's per-arm shares (each nx by ny), in the model's arm order; None for one arm.
    arm_values: list[np.ndarray] | None = None

    @classmethod
    def empty(cls, origin=(0.0, 0.0), cell_size: float = 1.0) -> "ProbabilityMap":
        """No map: one cell of value 0 at ``origin``, no belief."""
        return cls((float(origin[0]), float(origin[1])), float(cell_size), np.zeros((1, 1)))

    @property
    def is_empty(self) -> bool:
        """Is this the map of no belief (:meth:`empty`)?"""
        return self.belief is None


def rasterise_polygons(polygons: np.ndarray, grid: Grid2D, *, per_polygon: bool = False) -> np.ndarray:
    """Counts the polygons containing each cell centre, by scanlines.

    (nx, ny) number of polygons (N, M, 2) containing each cell centre; with
    ``per_polygon``, (N, nx, ny) masks of the cells inside each polygon.
    """
    P = np.asarray(polygons, float)
    nx, ny = grid.shape
    c = grid.cell_size
    x0, y0 = grid.origin
    A, B = P, np.roll(P, -1, axis=1)  # edges A -> B, (N, M, 2)
    yc = y0 + (np.arange(ny) + 0.5) * c  # row centre lines
    ya, yb = A[..., 1][..., None], B[..., 1][..., None]  # (N, M, 1)
    crosses = (ya <= yc) != (yb <= yc)  # (N, M, ny): half-open rule
    n_idx, m_idx, r_idx = np.nonzero(crosses)
    a, b = A[n_idx, m_idx], B[n_idx, m_idx]
    y = yc[r_idx]
    xcross = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    # k: the first column whose centre lies at or right of the crossing.
    k = np.clip(np.ceil((xcross - x0) / c - 0.5), 0, nx).astype(np.int64)
    order = np.lexsort((xcross, r_idx, n_idx))  # by polygon, row, then along the row
    k, rows = k[order], r_idx[order]
    start, end, row = k[0::2], k[1::2], rows[0::2]  # each pair: columns [start, end) inside
    if per_polygon:
        n = n_idx[order][0::2]
        size = len(P) * ny * (nx + 1)
        at = (n * ny + row) * (nx + 1)
        diff = (np.bincount(at + start, minlength=size) - np.bincount(at + end, minlength=size)).reshape(
            len(P), ny, nx + 1
        )
        return np.cumsum(diff, axis=2)[:, :, :nx].transpose(0, 2, 1) > 0
    size = ny * (nx + 1)
    diff = (
        np.bincount(row * (nx + 1) + start, minlength=size) - np.bincount(row * (nx + 1) + end, minlength=size)
    ).reshape(ny, nx + 1)
    return np.cumsum(diff, axis=1)[:, :nx].T


def rasterise_reference(polygons: np.ndarray, grid: Grid2D) -> np.ndarray:
    """The same count by a plain point-in-polygon test of every cell for every polygon."""
    centres = grid.centres().reshape(-1, 2)
    out = np.zeros(len(centres), np.int64)
    for poly in np.asarray(polygons, float):
        out += Path(poly).contains_points(centres)
    return out.reshape(grid.shape)


def sample_boundaries(
    model: ArplaceModel | PointDistributionModel,
    mean,
    cov,
    config: ArplaceConfig | None = None,
    table: TablePose | None = None,
    task: Task | str | None = None,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The Monte-Carlo step: cup positions drawn from the belief and their boundaries.

    Draws that put the cup off the table top are drawn again (the cup stands on the
    table, as the trials' true cups do), unless ``config.on_table`` is False.

    Args:
        model: the ARPLACE model (or a fitted PDM: a one-arm model); each arm's boundaries
            are of the same draws.
        mean: the believed cup (x, y) on the table top.
        cov: its 2x2 covariance, m^2.
        config: the number of draws and their seed.
        table: the table's (the furniture's) pose.
        task: the task whose support surface the cup stands on (None: the cup's table).

    Returns:
        (T, polygons): the cups (N, 2) in the table frame and, per arm of the model, their
        boundaries (N, M, 2) in the world frame.

    Raises:
        ConfigError: a covariance that is not symmetric positive semi-definite, a mean
            that is not finite or off the table, or a belief with almost no mass on it.
    """
    config = (config or ArplaceConfig()).validate()
    model = ArplaceModel.of(model)
    mean = np.asarray(mean, float).reshape(2)
    if not np.all(np.isfinite(mean)):
        raise ConfigError(f"cup mean must be finite, not {mean.tolist()}")
    task = load_task(task)
    task.check_on_surface(*mean, "ARPLACE cup mean")
    cov = check_covariance(cov)
    table = table or TablePose()
    T = draw_cups(mean, cov, config, task)
    X_WS = task.X_WS(table)
    R, p = X_WS[:2, :2], X_WS[:2, 3]  # table top S in the world
    with warnings.catch_warnings():
        # Draws beyond the PDM's range are clipped to it; the map reports their share instead.
        warnings.filterwarnings("ignore", message="task parameters outside the training range")
        return T, [(T[:, None, :] + pdm.predict(T)) @ R.T + p for pdm in model.pdms.values()]


def draw_cups(mean: np.ndarray, cov: np.ndarray, config: ArplaceConfig, task: Task | str | None = None) -> np.ndarray:
    """The Monte-Carlo cups (N, 2) of a belief, on the task's support surface (see ArplaceConfig.sampling)."""
    on_table = load_task(task).on_surface
    if config.sampling == "sobol":
        u = qmc.Sobol(2, scramble=True, seed=config.random_seed).random_base2(int(np.log2(config.n_samples)))
        vals, vecs = np.linalg.eigh(cov)
        T = mean + norm.ppf(u) @ (vecs * np.sqrt(np.maximum(vals, 0.0))).T
        T = T[on_table(T)] if config.on_table else T
        if len(T) >= max(1, config.n_samples // 20):
            return T
    else:
        rng = np.random.default_rng(config.random_seed)
        T = np.empty((0, 2))
        for _ in range(100):
            draw = rng.multivariate_normal(mean, cov, size=config.n_samples, method="eigh")
            if config.on_table:
                draw = draw[on_table(draw)]
            T = np.vstack([T, draw])[: config.n_samples]
            if len(T) == config.n_samples:
                return T
    raise ConfigError(f"the belief N({mean.tolist()}, {cov.tolist()}) puts the cup off the table in nearly every draw")


def probability_map(
    model: ArplaceModel | PointDistributionModel,
    mean,
    cov,
    config: ArplaceConfig | None = None,
    table: TablePose | None = None,
    task: Task | str | None = None,
) -> ProbabilityMap:
    """The ARPLACE map for a belief about the cup (mean, 2x2 covariance in the table frame).

    The map's ``share`` is the blurred share of draws whose boundary contains a cell; its
    ``values`` are the calibrated success rates when the model has a calibration (and the
    config asks for it), else the share itself; ``calibration`` is the one applied (the
    model's for the belief's variance band, the covariance's mean variance; None when
    none), and :func:`arplace_drake.goals.goal_probability` reads the chosen goal's
    rate with it. ``clipped_share`` is the share of draws whose cup lies beyond the PDM's
    training range (their boundaries are the nearest trained cup's, so where it is large
    the map extrapolates); ``belief`` the believed cup's (x, y) in the world, which a base at
    any cell faces.

    With a model of several arms, a cell's share is that of draws for which at least one
    arm's boundary contains it: the chance that some arm succeeds from there; the map then
    also carries ``arm_values``, each arm's own share, and
    :func:`arplace_drake.goals.arm_to_use` says which arm to use from a cell. Such a map is
    not calibrated (the calibration is fitted for the first arm).

    The task (None: the cup on its table) says where the cup (its object) may stand.

    Raises:
        ConfigError: as :func:`sample_boundaries`.
    """
    config = (config or ArplaceConfig()).validate()
    model = ArplaceModel.of(model)
    table = table or TablePose()
    task = load_task(task)
    T, polys = sample_boundaries(model, mean, cov, config, table, task)
    o = task.X_WO(table, np.asarray(mean, float).reshape(2))[:2, 3]
    box = Grid2D.covering(o + np.asarray(config.lower), o + np.asarray(config.upper), config.cell_size)
    calibration = model.calibration if config.calibrated and not model.several else None
    if calibration is not None:  # its belief's band: the mean variance of the covariance
        calibration = calibration.for_variance(float(np.trace(np.asarray(cov, float).reshape(2, 2))) / 2.0)
    blur = calibration.blur if calibration is not None else config.blur

    def soft(share):
        return gaussian_filter(share, blur / box.cell_size, mode="constant") if blur > 0 else share

    n = float(len(T))
    masks = [rasterise_polygons(p, box, per_polygon=model.several) for p in polys]
    if model.several:
        share, arm_values = np.any(masks, axis=0).sum(axis=0) / n, [soft(m.sum(axis=0) / n) for m in masks]
    else:
        share, arm_values = masks[0] / n, None
    share = soft(share)
    return ProbabilityMap(
        box.origin,
        box.cell_size,
        calibration.cell(share) if calibration is not None else share,
        share=share,
        calibration=calibration,
        clipped_share=float(np.mean(model.first.outside_range(T))),
        belief=(float(o[0]), float(o[1])),
        arm_values=arm_values,
    )
