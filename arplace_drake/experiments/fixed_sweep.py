"""FIXED at a grid of offsets against ARPLACE: how good is the best fixed choice an oracle could pick?

FIXED goes to the same offset from the believed cup in every trial; here the offset is swept
over a grid of depths (distance in front of the cup, along the table's y axis) and lateral
shifts, at Table II's cups and at two covariances, with the same trial seeds for every offset
and for ARPLACE (common random numbers, so that differences are not noise of the seeds). The
goals are not moved back from the table here: an offset that puts the base against the table
fails, and that is part of what is measured. ARPLACE (the calibrated map's best cell) is the
reference line. Beside the grid, the a-priori FIXED and FIXED tuned on the learnt region are
placed on it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from arplace_drake import frames
from arplace_drake.config import ArplaceConfig, TablePose
from arplace_drake.experiments.common import RunSettings, run_stored
from arplace_drake.experiments.model import specs_at
from arplace_drake.goals import arplace_goal, fixed_goal, robot_clearance
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.probability_map import probability_map
from arplace_drake.trials.seeds import trial_seeds

# By profile: depths (metres in front of the cup), lateral shifts (metres), trials per offset and cell.
SWEEP_PROFILES = {
    "tiny": (np.linspace(0.45, 0.8, 3), np.linspace(-0.25, 0.25, 3), 4),
    "demo": (np.linspace(0.45, 0.8, 8), np.linspace(-0.25, 0.25, 5), 25),
    "full": (np.linspace(0.45, 0.8, 8), np.linspace(-0.25, 0.25, 11), 100),
}
SWEEP_VARIANCES = (0.01, 0.04)


@dataclasses.dataclass
class FixedSweepResult:
    """The sweep: a JSON-able summary, and the success rates on the grid."""

    # rows (offset, covariance, rate), arplace per covariance, best fixed, ranks (see :func:`run_fixed_sweep`).
    summary: dict
    # (covariance) -> (depths, laterals, rates (depths x laterals)).
    grids: dict


def run_fixed_sweep(
    run: RunSettings, model: ArplaceModel, *, fixed_offset=None, fixed_tuned_offset=None
) -> FixedSweepResult:
    """FIXED over SWEEP_PROFILES' grid of offsets, ARPLACE at the same cups and seeds.

    Args:
        run: profile, seed, folders.
        model: the (calibrated) ARPLACE model.
        fixed_offset: the a-priori FIXED offset (dx, dy), to place on the grid.
        fixed_tuned_offset: the tuned FIXED offset, likewise.
    """
    run.check_profile(SWEEP_PROFILES)
    depths, laterals, n = SWEEP_PROFILES[run.profile]
    if not run.robot.is_default:  # the profile's depths are the B21's; another robot's span its rectangle
        lower, upper = run.exploration().lower, run.exploration().upper
        depths = np.linspace(-upper[1], -lower[1], len(depths))
    table, task, cups = TablePose(), run.task, run.test_positions
    clearance = robot_clearance(run.robot, task)
    specs, arplace_goals = [], {}
    for ci, cup in enumerate(cups):
        for vi, var in enumerate(SWEEP_VARIANCES):
            seeds = trial_seeds("sweep", run.seed, n, block=ci * len(SWEEP_VARIANCES) + vi)
            grid = probability_map(model, cup, np.diag([var, var]), ArplaceConfig(random_seed=run.seed), table, task)
            arplace_goals[(ci, vi)] = arplace_goal(grid)
            specs += specs_at(cup, var, arplace_goals[(ci, vi)], seeds, run.robot, task.spec_name)
            for depth in depths:
                for lateral in laterals:
                    goal = task.X_WO(table, (cup[0] + lateral, cup[1] - depth))[:2, 3]
                    specs += specs_at(cup, var, goal, seeds, run.robot, task.spec_name)
    ok = np.array([r.success for r in run_stored(specs, run, run.tag(f"sweep-{run.profile}"))], float)
    ok = ok.reshape(len(cups), len(SWEEP_VARIANCES), 1 + len(depths) * len(laterals), n)
    rates = ok.mean(axis=(0, 3))  # over the cups and trials: (covariances, 1 + offsets)
    rows, summary_by_var, grids = [], [], {}
    for vi, var in enumerate(SWEEP_VARIANCES):
        grid_rates = rates[vi, 1:].reshape(len(depths), len(laterals))
        grids[var] = (depths, laterals, grid_rates)
        for a, depth in enumerate(depths):
            for b, lateral in enumerate(laterals):
                rows.append(
                    {
                        "covariance": var,
                        "depth": round(float(depth), 3),
                        "lateral": round(float(lateral), 3),
                        "success_rate": round(float(grid_rates[a, b]), 4),
                        "trials": n * len(cups),
                    }
                )
        best = np.unravel_index(int(np.argmax(grid_rates)), grid_rates.shape)
        arp = float(rates[vi, 0])
        summary_by_var.append(
            {
                "covariance": var,
                "arplace": round(arp, 4),
                "best_fixed": round(float(grid_rates[best]), 4),
                "best_fixed_offset": [round(float(laterals[best[1]]), 3), round(-float(depths[best[0]]), 3)],
                "arplace_minus_best_fixed": round(arp - float(grid_rates[best]), 4),
                "share_of_offsets_arplace_beats": round(float(np.mean(grid_rates < arp)), 3),
                "offsets": int(grid_rates.size),
                "trials_per_offset": n * len(cups),
            }
        )
    summary = {
        "profile": run.profile,
        "seed": run.seed,
        "cups": cups,
        "rows": rows,
        "summary": summary_by_var,
        "fixed_offset": None if fixed_offset is None else [round(float(v), 4) for v in fixed_offset],
        # The a-priori FIXED's depth at each cup once moved back from the table (fixed_goal).
        "fixed_offset_depths": []
        if fixed_offset is None
        else [
            round(
                float(
                    cup[1]
                    - frames.world_to_table(
                        table,
                        fixed_goal(cup, table, fixed_offset, clearance, task)[None],
                        task.X_FS,
                    )[0, 1]
                ),
                3,
            )
            for cup in cups
        ],
        "fixed_tuned_offset": None if fixed_tuned_offset is None else [float(v) for v in fixed_tuned_offset],
        "arplace_goals": {
            f"{cups[c]} C={SWEEP_VARIANCES[v]}": [round(float(x), 4) for x in g] for (c, v), g in arplace_goals.items()
        },
    }
    return FixedSweepResult(summary=summary, grids=grids)
