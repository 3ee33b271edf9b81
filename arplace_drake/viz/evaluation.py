"""Matplotlib figures of the evaluations beyond the paper: free heading, calibration, FIXED sweep (PNG files)."""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING

import numpy as np

from arplace_drake.learning.calibration import reliability
from arplace_drake.learning.calibration_check import null_band
from arplace_drake.task import load_task
from arplace_drake.viz.plots import plt, save_figure

if TYPE_CHECKING:
    from arplace_drake.experiments import CalibrationResult, FixedSweepResult, HeadingResult


def plot_heading(result: HeadingResult, path) -> pathlib.Path:
    """The free-heading figure.

    Free heading against facing the cup: the training trials of each (successes by the
    heading they used) and the pose each goal selector chose, as an arrow of its heading.
    """
    summary, task = result.summary, load_task(result.task)
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True)
    cup = np.asarray(summary["cup"])
    for ax, row in zip(axes, summary["rows"]):
        name = row["strategy"]
        X, ok, h = result.rel[name], result.ok[name], result.heading[name]
        ax.plot(*X[~ok].T, "o", color="tab:red", ms=3, alpha=0.5, label="failure")
        sc = ax.scatter(
            *X[ok].T,
            c=h[ok],
            cmap="viridis",
            vmin=summary["heading_range"][0],
            vmax=summary["heading_range"][1],
            marker="s",
            edgecolors="k",
            s=36,
            label="success",
        )
        g = np.asarray(row["goal"]) - cup  # the table frame is the world frame here
        to_cup = -g / max(np.linalg.norm(g), 1e-9)
        c, s = np.cos(row["heading_offset"]), np.sin(row["heading_offset"])
        arrow = np.array([c * to_cup[0] - s * to_cup[1], s * to_cup[0] + c * to_cup[1]]) * 0.15
        ax.annotate("", xy=g + arrow, xytext=g, arrowprops=dict(color="black", width=2))
        ax.add_patch(plt.Circle((0, 0), task.object_radius, color="k"))
        ax.axhline(task.front_edge - cup[1], color="saddlebrown", lw=2)
        ax.set_title(f"{name}: chosen pose {row['successes']}/{row['trials']} successes")
        ax.set_aspect("equal")
        ax.set_xlabel("dx to the cup [m]")
    axes[0].set_ylabel("dy to the cup [m]")
    axes[0].legend(loc="lower left", fontsize=8)
    fig.colorbar(sc, ax=axes, label="heading offset of a success [rad]")
    fig.suptitle(f"Free heading against facing the cup, cup {summary['cup']} (p = {summary['p_value']:.2g})")
    return save_figure(fig, path)


def plot_reliability(result: CalibrationResult, path) -> pathlib.Path:
    """The reliability diagram of the ARPLACE map.

    The reliability diagram: success rate against the map's value, at random cells and at the
    goals the selector chose, for the calibrated map and the paper's.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    styles = {
        "calibrated": ("o-", "tab:blue", "calibrated map"),
        "baseline": ("s--", "tab:orange", "the paper's map (raw share)"),
    }
    for ax, (title, data, key) in zip(
        axes, (("(a) random cells", result.cells, ""), ("(b) the goals the selector chose", result.goals, "goal_"))
    ):
        ax.plot([0, 1], [0, 1], ":", color="grey", lw=1, label="perfect calibration")
        band = null_band(data["calibrated"][0])  # where a perfectly calibrated map's bins fall, 95 %
        ax.fill_between(
            [b["predicted"] for b in band],
            [b["low"] for b in band],
            [b["high"] for b in band],
            color="tab:blue",
            alpha=0.15,
            label="95 % band of a perfectly calibrated map",
        )
        for name, (fmt, colour, label) in styles.items():
            bins = reliability(*data[name])
            x, y = [b["predicted"] for b in bins], [b["realized"] for b in bins]
            summary = result.summary if name == "calibrated" else result.summary["baseline"]
            ax.plot(x, y, fmt, color=colour, label=f"{label}: ECE {summary[key + 'expected_calibration_error']:.3f}")
            for b in bins:
                ax.annotate(
                    str(b["trials"]),
                    (b["predicted"], b["realized"]),
                    textcoords="offset points",
                    xytext=(4, -10 if name == "baseline" else 5),
                    fontsize=6,
                    color=colour,
                )
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_aspect("equal")
        ax.set_xlabel("the map's value (mean over the bin)")
        ax.set_title(title)
        ax.legend(loc="lower right", fontsize=8)
    axes[0].set_ylabel("success rate of the held-out trials")
    fig.suptitle("Reliability of the ARPLACE map (numbers: trials per bin)")
    return save_figure(fig, path)


def plot_fixed_sweep(result: FixedSweepResult, path) -> pathlib.Path:
    """The FIXED sweep's figure.

    FIXED's success rate against its offset (depth in front of the cup, one line per lateral
    shift), ARPLACE as a horizontal line, per covariance.
    """
    summary = result.summary
    fig, axes = plt.subplots(1, len(result.grids), figsize=(6.2 * len(result.grids), 4.6), sharey=True)
    for ax, (var, (depths, laterals, rates)), s in zip(np.atleast_1d(axes), result.grids.items(), summary["summary"]):
        colours = plt.colormaps["coolwarm"](np.linspace(0, 1, len(laterals)))
        for b, lateral in enumerate(laterals):
            ax.plot(depths, rates[:, b], "o-", color=colours[b], ms=3, lw=1.2, label=f"FIXED, lateral {lateral:+.2f} m")
        ax.axhline(s["arplace"], color="k", lw=2, label=f"ARPLACE ({100 * s['arplace']:.0f} %)")
        if summary["fixed_offset_depths"]:
            lo, hi = min(summary["fixed_offset_depths"]), max(summary["fixed_offset_depths"])
            ax.axvspan(
                lo - 0.005,
                hi + 0.005,
                color="grey",
                alpha=0.15,
                label="FIXED a priori's depths (moved back from the table)",
            )
        if summary["fixed_tuned_offset"] is not None:
            ax.plot(
                [-summary["fixed_tuned_offset"][1]],
                [0.02],
                "^",
                color="grey",
                ms=9,
                linestyle="none",
                label="FIXED tuned's depth",
            )
        ax.set_xlabel("FIXED's depth in front of the believed cup [m]")
        ax.set_title(
            f"C = {var} I m^2\nbest FIXED {100 * s['best_fixed']:.0f} %, ARPLACE beats "
            f"{100 * s['share_of_offsets_arplace_beats']:.0f} % of the offsets",
            fontsize=10,
        )
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("success rate (Table II's cups)")
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="upper right")
    fig.suptitle("FIXED at a grid of offsets against ARPLACE (the same cups and trial seeds)", y=1.04)
    return save_figure(fig, path)
