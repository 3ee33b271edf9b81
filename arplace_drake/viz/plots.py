"""Matplotlib figures of the paper, Figs. 6 to 12 (PNG files); no display needed.

The figures of the evaluations beyond the paper are in :mod:`arplace_drake.viz.evaluation`.
"""

from __future__ import annotations

import io
import pathlib
import warnings
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.lines  # noqa: E402
import matplotlib.patches  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from arplace_drake.files import atomic_write  # noqa: E402
from arplace_drake.learning.rbf import BoundaryError  # noqa: E402
from arplace_drake.learning.svm_boundary import SvmBoundary  # noqa: E402
from arplace_drake.probability_map import sample_boundaries  # noqa: E402
from arplace_drake.task import load_task  # noqa: E402

if TYPE_CHECKING:
    from arplace_drake.experiments import Table1Result, Table2Result


def save_figure(fig, path) -> pathlib.Path:
    """Writes a figure to a PNG file atomically and closes it; returns the path."""
    path = pathlib.Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    atomic_write(path, buf.getvalue())
    return path


def plot_capability_slices(cmap, path) -> pathlib.Path:
    """Fig. 6: the reachability index D on the planes y = 0 and z = 0 through the arm mount frame A's origin.

    For the PowerCube arm that origin is its shoulder; for another arm it is wherever its mount
    frame lies (often the base plate).
    """
    L = cmap._layout
    n = L.n_side
    D = cmap.reachability_index.reshape(n, n, n)
    ticks = L.lower + (np.arange(n) + 0.5) * cmap.config.voxel_size
    mid = int(np.argmin(np.abs(ticks)))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    ext = [ticks[0], ticks[-1], ticks[0], ticks[-1]]
    for ax, img, (xl, yl), title in (
        (axes[0], D[:, mid, :].T, ("x_A [m]", "z_A [m]"), "plane y = 0 (x forward, z up)"),
        (axes[1], D[:, :, mid].T, ("x_A [m]", "y_A [m]"), "plane z = 0 (through the mount frame A)"),
    ):
        im = ax.imshow(np.ma.masked_equal(img, 0.0), origin="lower", extent=ext, cmap="jet", vmin=0, vmax=100)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        ax.set_aspect("equal")
    axes[0].annotate("", xy=(0, 0.2), xytext=(0, 0), arrowprops=dict(color="grey", width=2))
    fig.colorbar(im, ax=axes, label="reachability index D [%]")
    fig.suptitle(
        f"Capability map, {cmap.config.voxel_size * 100:g} cm voxels: D_max = "
        f"{cmap.reachability_index.max():.0f} % (grey arrow: z axis of the first joint)"
    )
    return save_figure(fig, path)


def plot_base_placements(grid, X_WO, X_WS, path, *, clearance: float = 0.0, title: str = "", task=None) -> pathlib.Path:
    """Fig. 7: base positions from which the cup can be grasped (facing the cup).

    Args:
        grid: the capability map's base placements (1 where the grasp is reachable).
        X_WO: the cup's pose in the world.
        X_WS: the table top's pose in the world.
        path: the PNG to write.
        clearance: how far the base reaches ahead of its centre (the footprint's front),
            metres; positions whose base would stand in the table are drawn grey, not valid.
        title: the figure's title (a default says what green means).
        task: the task whose furniture, obstacles and object are drawn (None: the cup on its table).
    """
    task = load_task(task)
    fig, ax = plt.subplots(figsize=(6.5, 6))
    (x0, y0), c = grid.origin, grid.cell_size
    nx, ny = grid.shape
    xy = grid.centres().reshape(-1, 2)
    blocked = (_distance_to_table(xy, X_WS, task) < clearance).reshape(grid.shape)
    shown = np.where(blocked, np.nan, grid.values)
    extent = [x0, x0 + nx * c, y0, y0 + ny * c]
    ax.imshow(np.where(blocked, 1.0, np.nan).T, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=4)
    ax.imshow(shown.T, origin="lower", extent=extent, cmap="Greens", vmin=0, vmax=1.3, alpha=0.9)
    _draw_table(ax, X_WS, task)
    o = np.asarray(X_WO)[:2, 3]
    ax.add_patch(plt.Circle(o, task.object_radius, color="k"))
    ax.legend(
        handles=[
            matplotlib.patches.Patch(color=plt.cm.Greens(1 / 1.3), label="grasp reachable"),
            matplotlib.patches.Patch(color=plt.cm.Greys(0.25), label=f"base would stand in the {task.furniture_name}"),
            matplotlib.lines.Line2D([], [], color="saddlebrown", lw=2, label=f"{task.furniture_name} (footprint)"),
        ],
        loc="lower left",
        fontsize=8,
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title(title or f"Valid base positions for grasping the {task.object_body} (green)")
    return save_figure(fig, path)


def _distance_to_table(xy, X_WS, task) -> np.ndarray:
    """Distance of world points to the furniture's and the obstacles' footprints (0 inside), metres."""
    X_WS = np.asarray(X_WS)
    return task.footprint_distances((np.asarray(xy, float) - X_WS[:2, 3]) @ X_WS[:2, :2])


def _draw_table(ax, X_WS, task=None) -> None:
    """The furniture's footprint (brown) and the obstacles' (grey), in the world."""
    X_WS, task = np.asarray(X_WS), load_task(task)
    for k, (x0, x1, y0, y1) in enumerate([task.footprint, *task.obstacle_footprints]):
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
        w = corners @ X_WS[:2, :2].T + X_WS[:2, 3]
        ax.plot(w[:, 0], w[:, 1], color="saddlebrown" if k == 0 else "dimgrey", lw=2)


def plot_human_places(model, X_WS, path, *, cups=None, action: str = "picked_up", task=None) -> pathlib.Path:
    """Fig. 8: the places learnt from the human stream.

    Fig. 8 (right): the places learnt from the stream, the table (the task's furniture) and the
    cups, with the standing positions and hull of the human place for each cup.
    """
    task = load_task(task)
    fig, ax = plt.subplots(figsize=(10, 6))
    _draw_table(ax, X_WS, task)
    key = []
    for n, p in enumerate(model.places_, 1):
        colour = "tab:green" if p.actions else "tab:grey"
        ax.add_patch(plt.Circle(p.centre, 0.25, fill=False, color=colour, lw=2))
        # A number at the place and its events in a list beside the plot: places closer than
        # a label's width apart stay readable.
        ax.text(
            p.centre[0],
            p.centre[1] - 0.25,
            str(n),
            ha="center",
            va="top",
            fontsize=10,
            weight="bold",
            color=colour,
            bbox=dict(boxstyle="circle,pad=0.2", fc="white", ec=colour),
        )
        key.append(
            f"{n}: "
            + (", ".join(f"{k.replace('_', ' ')} {v}" for k, v in sorted(p.actions.items())) or "no object event")
        )
    ax.text(
        1.03,
        1.0,
        "places (object events)\n" + "\n".join(key),
        transform=ax.transAxes,
        va="top",
        fontsize=8,
        family="monospace",
    )
    for s in model.segments_:
        ax.plot(*s.xy, ".", color="k", ms=3)
    for c in cups or []:
        ax.add_patch(plt.Circle(c, task.object_radius, color="k"))
        try:
            hp = model.place_for(action, c)
        except Exception:
            continue
        h = np.vstack([hp.hull, hp.hull[:1]]) + c
        ax.plot(h[:, 0], h[:, 1], "-", color="tab:blue", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(
        handles=[
            matplotlib.lines.Line2D([], [], color="tab:green", lw=2, label="place with object events"),
            matplotlib.lines.Line2D([], [], color="tab:grey", lw=2, label="place without"),
            matplotlib.lines.Line2D([], [], color="k", marker=".", ls="none", label="standing positions"),
            matplotlib.lines.Line2D([], [], color="tab:blue", lw=1, label="human place of a cup (hull)"),
            matplotlib.lines.Line2D([], [], color="k", marker="o", ls="none", label="cup"),
        ],
        loc="upper right",
        fontsize=8,
    )
    ax.set_title("Places learnt from the human stream (green: where objects were handled)")
    return save_figure(fig, path)


def plot_learning_curves_by_seed(summary: dict, path) -> pathlib.Path:
    """Fig. 9 (d) over seeds: each strategy's learning curve per seed, one panel per strategy.

    ``summary`` is :func:`~arplace_drake.experiments.table1.summarise_seeds`' result; each panel
    also draws Default's mean curve (dashed) and the level 1 point below Default's final
    accuracy (dotted), so where a strategy would stop within a point can be read off.
    """
    rows = [r for r in summary["rows"] if all("learning_curve" in s for s in r["per_seed"])]
    if not rows:
        raise ValueError("the summary holds no learning curves per seed")
    cols = min(3, len(rows))
    nrows = -(-len(rows) // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), sharex=True, sharey=True, squeeze=False)
    default = next((r for r in rows if r["strategy"] == "default"), rows[0])
    mean_default = np.mean([s["learning_curve"]["percent_correct"] for s in default["per_seed"]], axis=0)
    sizes_default = default["per_seed"][0]["learning_curve"]["sizes"]
    for ax, row in zip(axes.ravel(), rows):
        for s in row["per_seed"]:
            c = s["learning_curve"]
            ax.plot(c["sizes"], c["percent_correct"], "-o", ms=3, lw=1, label=f"seed {s['seed']}")
        ax.plot(sizes_default, mean_default, "k--", lw=1, label="default, mean")
        ax.axhline(default["percent_correct_mean"] - 1.0, color="grey", ls=":", lw=1, label="default - 1 point")
        ax.set_title(
            f"{row['strategy']}\n{row['percent_less_mean']:.1f} +- {row['percent_less_sd']:.1f} % less, "
            f"{row['percent_correct_mean']:.1f} +- {row['percent_correct_sd']:.1f} % correct",
            fontsize=9,
        )
    for ax in axes.ravel()[len(rows) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("training trials per position")
    for ax in axes[:, 0]:
        ax.set_ylabel("correct test trials [%]")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle(
        f"Learning curves per seed ({summary.get('profile')} profile, seeds {', '.join(map(str, summary['seeds']))})",
        fontsize=10,
    )
    return save_figure(fig, pathlib.Path(path))


def plot_exploration(result: Table1Result, out_dir, position: int = 5) -> list[pathlib.Path]:
    """Fig. 9 and Fig. 10: exploration, learning curves, distances to the human data.

    Fig. 9 (a)-(c) for one cup position (samples tried, discarded, and the SVM boundary; a
    fourth panel for the Active strategy),
    Fig. 9 (d) (learning curves) and Fig. 10 (distances to the human hull).
    """
    out_dir, scene = pathlib.Path(out_dir), load_task(result.task)
    task = min(position, len(result.tasks) - 1)
    summary = result.summary
    X, ok = result.train_rel[task], result.train_ok[task]
    names = list(result.selections)
    fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 4.6), sharey=True)
    for ax, name in zip(axes, names):
        idx = result.selections[name][task]
        keep = np.zeros(len(X), bool)
        keep[idx] = True
        ax.plot(*X[~keep].T, ".", color="k", ms=3, label="discarded")
        ax.plot(*X[keep & ok].T, "s", mfc="tab:green", mec="k", ms=6, label="success")
        ax.plot(*X[keep & ~ok].T, "o", color="tab:red", ms=4, label="failure")
        try:
            b = SvmBoundary(summary["sigma"], summary["C"]).fit(X[idx], ok[idx]).boundary
            ax.plot(*np.vstack([b, b[:1]]).T, "-", color="k", lw=1.5, label="SVM boundary")
        except BoundaryError:
            pass
        ax.add_patch(plt.Circle((0, 0), scene.object_radius, color="k"))
        ax.axhline(scene.front_edge - result.tasks[task][1], color="saddlebrown", lw=2)
        ax.set_title(f"{name}: {len(idx)} trials")
        ax.set_aspect("equal")
        ax.set_xlabel("dx to the cup [m]")
    axes[0].set_ylabel("dy to the cup [m]")
    axes[0].legend(loc="lower left", fontsize=7)
    paths = [save_figure(fig, out_dir / "fig9abc_exploration.png")]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for name, c in summary["learning_curves"].items():
        ax.plot(c["sizes"], c["percent_correct"], "-o", label=name)
    ax.set_xlabel("training trials per cup position")
    ax.set_ylabel("correctly classified test trials [%]")
    ax.set_title(
        f"Learning curves (Fig. 9d), sigma = {summary['sigma']} m (5-fold cross-validated for this "
        f"profile's sampling), C = {summary['C']}",
        fontsize=9,
    )
    ax.legend()
    paths.append(save_figure(fig, out_dir / "fig9d_learning_curves.png"))
    model = result.human_model
    dist, succ = [], []
    for k, cup in enumerate(result.tasks):
        dist.append(model.place_for("picked_up", cup).distance(result.train_rel[k]))
        succ.append(result.train_ok[k])
    dist, succ = np.concatenate(dist), np.concatenate(succ)
    fig, (ax, rate) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True, height_ratios=(2, 1))
    bins = np.arange(0, dist.max() + 0.05, 0.05)
    ax.hist(
        [dist[succ], dist[~succ]], bins=bins, color=["tab:green", "tab:red"], label=["success", "failure"], rwidth=0.9
    )  # side by side: no bar hides another
    ax.set_ylabel("default trials")
    ax.set_title("Fig. 10: successes and failures by distance to the human data")
    ax.legend()
    n_all, _ = np.histogram(dist, bins)
    n_ok, _ = np.histogram(dist[succ], bins)
    centres = (bins[:-1] + bins[1:]) / 2
    has = n_all > 0
    rate.plot(centres[has], 100 * n_ok[has] / n_all[has], "-o", color="tab:green", ms=4)
    rate.set_ylim(0, 100)
    rate.set_ylabel("success [%]")
    rate.set_xlabel("distance to the convex hull of the human place [m]")
    rate.grid(alpha=0.3)
    paths.append(save_figure(fig, out_dir / "fig10_human_distance.png"))
    return paths


def plot_arplace(result: Table2Result, out_dir, *, cup=None, variance: float = 0.01) -> list[pathlib.Path]:
    """Fig. 11 and Fig. 12: boundaries, sampled boundaries and the probability map.

    Fig. 11 (the 12 SVM boundaries and the PDM's version of each) and Fig. 12 (30 of
    the sampled boundaries and the probability map, with the ARPLACE and FIXED goals) for
    one cup (None: Table II's first) and covariance of a Table II result.
    """
    out_dir, scene = pathlib.Path(out_dir), load_task(result.task)
    cup = result.summary["cups"][0] if cup is None else cup
    pdm, boundaries, tasks = result.model.first, result.boundaries, np.asarray(result.tasks)
    xs, ys = np.unique(tasks[:, 0]), np.unique(tasks[:, 1])[::-1]
    fig, axes = plt.subplots(len(ys), len(xs), figsize=(3.2 * len(xs), 2.6 * len(ys)), sharex=True, sharey=True)
    fitted = pdm.predict(tasks)
    for k, (task, b) in enumerate(zip(tasks, boundaries)):
        ax = axes[int(np.flatnonzero(ys == task[1])[0]), int(np.flatnonzero(xs == task[0])[0])]
        ring = np.vstack([b, b[:1]]) + task
        ax.plot(*ring.T, "-", color="k", lw=1.5)
        f = np.vstack([fitted[k], fitted[k][:1]]) + task
        ax.plot(*f.T, "--", color="tab:blue", lw=1)
        ax.add_patch(plt.Circle(task, scene.object_radius, color="k"))
        ax.axhline(scene.front_edge, color="saddlebrown", lw=2)
        ax.set_title(f"cup ({task[0]:+.1f}, {task[1]:+.2f})", fontsize=9)
        ax.set_aspect("equal")
    fig.suptitle(f"Fig. 11: SVM boundaries of the 12 cups (black) and the PDM's, {pdm.n_modes_} modes (dashed)")
    fig.supxlabel("x in the table-top frame [m]")
    fig.supylabel("y in the table-top frame [m]")
    paths = [save_figure(fig, out_dir / "fig11_boundaries.png")]

    mean, var = np.asarray(cup, float), float(variance)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the map's draws beyond the training range, as in table2
        _, (polys,) = sample_boundaries(pdm, mean, np.diag([var, var]), result.arplace_config, result.table, scene)
    X_WS = scene.X_WS(result.table)
    run_strategies = {r["strategy"] for r in result.summary["rows"]}
    goals = {
        s: result.row(mean.tolist(), var, s)["goal"]
        for s in ("arplace", "fixed", "fixed_tuned", "reachability_only", "arplace_both_arms")
        if s in run_strategies
    }
    both_arms = "arplace_both_arms" in goals
    fig, axes = plt.subplots(1, 3 if both_arms else 2, figsize=(20 if both_arms else 13.5, 5.5))
    fig.subplots_adjust(wspace=0.3)
    for poly in polys[:30]:
        axes[0].plot(*np.vstack([poly, poly[:1]]).T, "-", lw=0.8, alpha=0.7)
    one = result.map_of(mean, var)
    arm = result.summary.get("rows", [{}])[0].get("arm", "right")
    panels = [(axes[1], one, "(b) the map: P(success)" if arm == "arm" else f"(b) the map, {arm} arm: P(success)")]
    if both_arms:
        panels.append(
            (axes[2], result.map_of(mean, var, both_arms=True), "(c) either arm (beyond the paper): share of draws")
        )
    for ax, grid, title in panels:
        (x0, y0), c = grid.origin, grid.cell_size
        nx, ny = grid.shape
        im = ax.imshow(
            grid.values.T, origin="lower", extent=[x0, x0 + nx * c, y0, y0 + ny * c], cmap="viridis", vmin=0, vmax=1
        )
        ax.set_title(title)
    fig.colorbar(im, ax=axes[1:], label="map value")
    # FIXED's markers first and hollow, ARPLACE's star on top: every goal stays visible.
    markers = {
        "fixed_tuned": ("s", "FIXED tuned on the learnt region", dict(mfc="none", mec="tab:cyan", ms=12, mew=2.5)),
        "fixed": ("X", "FIXED a priori", dict(color="white", mec="k", ms=11)),
        "reachability_only": ("D", "reachability only", dict(mfc="none", mec="magenta", ms=11, mew=2)),
        "arplace": ("*", "ARPLACE goal", dict(color="red", mec="white", ms=16)),
        "arplace_both_arms": ("P", "two-arm ARPLACE goal", dict(color="orange", mec="k", ms=12)),
    }
    for k, ax in enumerate(axes):
        _draw_table(ax, X_WS, scene)
        ax.add_patch(plt.Circle(X_WS[:2, :2] @ mean + X_WS[:2, 3], scene.object_radius, color="k"))
        shown_goals = ("fixed_tuned", "fixed", "reachability_only", "arplace") if k < 2 else ("arplace_both_arms",)
        for name in (g for g in shown_goals if g in goals):
            marker, label, style = markers[name]
            ax.plot(*goals[name], marker, label=label, linestyle="none", **style)
        ax.set_xlim(x0, x0 + nx * c)
        ax.set_ylim(y0, y0 + ny * c)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    axes[0].legend(loc="lower left", fontsize=8)
    if both_arms:
        axes[2].legend(loc="lower left", fontsize=8)
    axes[0].set_title(f"(a) 30 of {len(polys)} boundaries sampled: cup {mean.tolist()}, C = {var} I m^2")
    paths.append(save_figure(fig, out_dir / "fig12_arplace.png"))
    return paths
