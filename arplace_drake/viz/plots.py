"""Matplotlib figures of the paper (PNG files); no display needed."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from arplace_drake.config import CUP_RADIUS, TABLE_SIZE  # noqa: E402


def _save(fig, path) -> pathlib.Path:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_capability_slices(cmap, path) -> pathlib.Path:
    """Fig. 6: the reachability index D on the planes y = 0 and z = 0 through the shoulder."""
    L = cmap._layout
    n = L.n_side
    D = cmap.reachability_index.reshape(n, n, n)
    ticks = L.lower + (np.arange(n) + 0.5) * cmap.config.voxel_size
    mid = int(np.argmin(np.abs(ticks)))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    ext = [ticks[0], ticks[-1], ticks[0], ticks[-1]]
    for ax, img, (xl, yl), title in (
            (axes[0], D[:, mid, :].T, ("x_A [m]", "z_A [m]"), "plane y = 0 (x forward, z up)"),
            (axes[1], D[:, :, mid].T, ("x_A [m]", "y_A [m]"), "plane z = 0 (through the shoulder)")):
        im = ax.imshow(np.ma.masked_equal(img, 0.0), origin="lower", extent=ext, cmap="jet", vmin=0, vmax=100)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        ax.set_aspect("equal")
    axes[0].annotate("", xy=(0, 0.2), xytext=(0, 0), arrowprops=dict(color="grey", width=2))
    fig.colorbar(im, ax=axes, label="reachability index D [%]")
    fig.suptitle(f"Capability map, {cmap.config.voxel_size * 100:g} cm voxels: D_max = "
                 f"{cmap.reachability_index.max():.0f} % (grey arrow: z axis of the first joint)")
    return _save(fig, path)


def plot_base_placements(grid, X_WO, X_WS, path, *, title: str = "") -> pathlib.Path:
    """Fig. 7: base positions from which the cup can be grasped (facing the cup)."""
    fig, ax = plt.subplots(figsize=(6.5, 6))
    (x0, y0), c = grid.origin, grid.cell_size
    nx, ny = grid.shape
    ax.imshow(grid.values.T, origin="lower", extent=[x0, x0 + nx * c, y0, y0 + ny * c],
              cmap="Greens", vmin=0, vmax=1.3, alpha=0.9)
    _draw_table(ax, X_WS)
    o = np.asarray(X_WO)[:2, 3]
    ax.add_patch(plt.Circle(o, CUP_RADIUS, color="k"))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title(title or "Valid base positions for grasping the cup (green)")
    return _save(fig, path)


def _draw_table(ax, X_WS) -> None:
    X_WS = np.asarray(X_WS)
    hx, hy = TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    w = corners @ X_WS[:2, :2].T + X_WS[:2, 3]
    ax.plot(w[:, 0], w[:, 1], color="saddlebrown", lw=2)


def plot_human_places(model, X_WS, path, *, cups=None, action: str = "picked_up") -> pathlib.Path:
    """Fig. 8 (right): the places learnt from the stream, the table and the cups, with the
    standing positions and hull of the human place for each cup."""
    fig, ax = plt.subplots(figsize=(7.5, 6))
    _draw_table(ax, X_WS)
    for p in model.places_:
        colour = "tab:green" if p.actions else "tab:grey"
        ax.add_patch(plt.Circle(p.centre, 0.25, fill=False, color=colour, lw=2))
        label = ", ".join(f"{k} {v}" for k, v in sorted(p.actions.items())) or "no object event"
        ax.annotate(label, p.centre + [0.0, 0.3], ha="center", fontsize=8, color=colour)
    for s in model.segments_:
        ax.plot(*s.xy, ".", color="k", ms=3)
    for c in cups or []:
        ax.add_patch(plt.Circle(c, CUP_RADIUS, color="k"))
        try:
            hp = model.place_for(action, c)
        except Exception:
            continue
        h = np.vstack([hp.hull, hp.hull[:1]]) + c
        ax.plot(h[:, 0], h[:, 1], "-", color="tab:blue", lw=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Places learnt from the human stream (green: where objects were handled)")
    return _save(fig, path)


def plot_exploration(result: dict, out_dir, task: int = 5) -> list[pathlib.Path]:
    """Fig. 9 (a)-(c) for one task (samples tried, discarded, and the SVM boundary),
    Fig. 9 (d) (learning curves) and Fig. 10 (distances to the human hull)."""
    from arplace_drake.learning.svm_boundary import BoundaryError, SvmBoundary
    out_dir = pathlib.Path(out_dir)
    d = result["_data"]
    X, ok = d["train_rel"][task], d["train_ok"][task]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    for ax, name in zip(axes, ("default", "capability_map", "human_data")):
        idx = d["selections"][name][task]
        keep = np.zeros(len(X), bool)
        keep[idx] = True
        ax.plot(*X[~keep].T, ".", color="k", ms=3, label="discarded")
        ax.plot(*X[keep & ok].T, "s", mfc="tab:green", mec="k", ms=6, label="success")
        ax.plot(*X[keep & ~ok].T, "o", color="tab:red", ms=4, label="failure")
        try:
            b = SvmBoundary(result["sigma"], result["C"]).fit(X[idx], ok[idx]).boundary
            ax.plot(*np.vstack([b, b[:1]]).T, "-", color="k", lw=1.5, label="SVM boundary")
        except BoundaryError:
            pass
        ax.add_patch(plt.Circle((0, 0), CUP_RADIUS, color="k"))
        ax.axhline(-0.4 - result["tasks"][task][1], color="saddlebrown", lw=2)
        ax.set_title(f"{name}: {len(idx)} trials")
        ax.set_aspect("equal")
        ax.set_xlabel("dx to the cup [m]")
    axes[0].set_ylabel("dy to the cup [m]")
    axes[0].legend(loc="lower left", fontsize=7)
    paths = [_save(fig, out_dir / "fig9abc_exploration.png")]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for name, c in result["learning_curves"].items():
        ax.plot(c["sizes"], c["percent_correct"], "-o", label=name)
    ax.set_xlabel("training trials per cup position")
    ax.set_ylabel("correctly classified test trials [%]")
    ax.set_title(f"Learning curves (Fig. 9d), sigma = {result['sigma']} m, C = {result['C']}")
    ax.legend()
    paths.append(_save(fig, out_dir / "fig9d_learning_curves.png"))
    model = d["human_model"]
    dist, succ = [], []
    for k, cup in enumerate(result["tasks"]):
        dist.append(model.place_for("picked_up", cup).distance(d["train_rel"][k]))
        succ.append(d["train_ok"][k])
    dist, succ = np.concatenate(dist), np.concatenate(succ)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    bins = np.arange(0, dist.max() + 0.05, 0.05)
    ax.hist([dist[succ], dist[~succ]], bins=bins, color=["tab:green", "tab:red"], label=["success", "failure"],
            stacked=True)
    ax.set_xlabel("distance to the convex hull of the human place [m]")
    ax.set_ylabel("default trials")
    ax.set_title("Fig. 10: successes and failures by distance to the human data")
    ax.legend()
    paths.append(_save(fig, out_dir / "fig10_human_distance.png"))
    return paths
