"""Is the ARPLACE map's probability the success rate a user sees? Measured on held-out trials.

Three sets of fresh trials (their seeds and beliefs differ from the calibration's own):

* random cells: for random beliefs (cups in the PDM's range, variances 0 to 0.04), one trial
  at a random goal (half uniform in the exploration rectangle, half in the map's support);
  both maps are read at the same goal: the expected calibration error (ECE), the Brier score
  and the reliability diagram of a cell's value;
* chosen goals: for random beliefs, trials at the goal each map's selector picks, against
  the probability it reports for it;
* Table II's cells: each map's goal for Table II's cups and covariances, many trials each
  (Table II's own seeds and specs, so that the calibrated map's first trials at a cell are
  Table II's ARPLACE trials there, run once): ``max_cell_gap`` is the worst
  |reported - realized| of them.

The baseline is the map as this project first computed it (``ArplaceConfig.uncalibrated()``:
100 pseudo-random draws, the raw share), in the same run, with common random numbers: its
chosen goals are for the same beliefs, and its Table II cells' trials have the same seeds, as
the calibrated map's, so that where both maps pick the same goal the trials are the same ones
(run once) and the two maps differ only in what they report.

``heldout`` (``arplace experiment calibration --heldout N``) sets the number of random-cell and
chosen-goal trials instead of the profile's, in the profile's proportions, for a measurement
that can tell a calibrated map from a nearly calibrated one (the ECE's null spread shrinks as
1/sqrt(n)).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from arplace_drake.config import ArplaceConfig
from arplace_drake.experiments.common import RunSettings, run_stored
from arplace_drake.experiments.model import belief_map, calibration_trials, scaled_sizes
from arplace_drake.experiments.table2 import TABLE2_VARIANCES, cell_specs
from arplace_drake.goals import arplace_goal, goal_probability
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.learning.calibration import expected_calibration_error, reliability
from arplace_drake.learning.calibration_check import calibration_check
from arplace_drake.trials.seeds import trial_seeds

# By profile: random-cell trials, beliefs x trials at chosen goals, trials per Table II cell.
CALIBRATION_PROFILES = {"tiny": (200, 30, 2, 20), "demo": (2000, 200, 4, 200), "full": (4000, 400, 4, 1000)}
MAPS = ("calibrated", "baseline")


@dataclasses.dataclass
class CalibrationResult:
    """The calibration measured: a JSON-able summary, and the predictions and outcomes."""

    # expected_calibration_error, max_cell_gap, brier_score, ... and "baseline" (see the module docstring).
    summary: dict
    # Per map ("calibrated", "baseline"): (predicted, outcome) arrays at random cells and at chosen goals.
    cells: dict
    goals: dict


def _scores(predicted, outcome) -> dict:
    p, y = np.asarray(predicted, float), np.asarray(outcome, float)
    return {
        "expected_calibration_error": round(expected_calibration_error(p, y), 4),
        "brier_score": round(float(np.mean((p - y) ** 2)), 4),
        "trials": len(p),
        "reliability": reliability(p, y),
    }


def heldout_sizes(profile: str, heldout: int | None = None) -> tuple[int, int, int, int]:
    """(random cells, beliefs with chosen goals, trials per goal, trials per Table II cell) of a run.

    The profile's sizes, or, given ``heldout``, about that many random-cell and chosen-goal
    trials in all, in the profile's proportions (the chosen goals' count rounded to whole goals).
    """
    n_cells, n_beliefs, per_goal, per_cell = CALIBRATION_PROFILES[profile]
    return (*scaled_sizes(n_cells, n_beliefs, per_goal, heldout, "--heldout"), per_cell)


def run_calibration(run: RunSettings, model: ArplaceModel, *, heldout: int | None = None) -> CalibrationResult:
    """Measures a calibrated model's map against the baseline map on held-out trials.

    Args:
        run: profile (CALIBRATION_PROFILES), seed, folders.
        model: the ARPLACE model with its calibration.
        heldout: random-cell and chosen-goal trials in all (None: the profile's; see
            :func:`heldout_sizes`).
    """
    run.check_profile(CALIBRATION_PROFILES)
    if model.calibration is None:
        raise ValueError(
            "the ARPLACE model has no calibration to measure; fit one with experiments.model.fit_arplace_model"
        )
    n_cells, n_beliefs, per_goal, per_cell = heldout_sizes(run.profile, heldout)
    tag = f"calibration-test-{run.profile}"
    configs = {
        "calibrated": ArplaceConfig(random_seed=run.seed),
        "baseline": ArplaceConfig.uncalibrated(random_seed=run.seed),
    }
    new = calibration_trials(model, run, n_cells, n_beliefs, per_goal, part=1, tag=tag, config=configs["calibrated"])
    old = calibration_trials(
        model, run, n_cells, n_beliefs, per_goal, part=1, tag=tag, config=configs["baseline"], random_cells=False
    )
    cells, goals = {}, {}
    y = np.array([ok for _, _, ok, _, _ in new["cells"]], float)
    cells["calibrated"] = (np.array([g.value_at(goal[None])[0] for g, goal, *_ in new["cells"]]), y)
    cells["baseline"] = (
        np.array(
            [
                belief_map(model, cup, var, configs["baseline"]).value_at(goal[None])[0]
                for _, goal, _, cup, var in new["cells"]
            ]
        ),
        y,
    )  # the same goals
    for name, data in (("calibrated", new), ("baseline", old)):
        goals[name] = (
            np.repeat([goal_probability(g, goal) for g, goal, *_ in data["goals"]], per_goal),
            np.repeat([r for _, _, r, *_ in data["goals"]], per_goal),
        )
    table_cells = _table2_cells(model, run, configs, per_cell, tag)
    summary = {
        "profile": run.profile,
        "seed": run.seed,
        "table2_cell_trials": per_cell,
        "calibration": {k: v for k, v in model.calibration.to_dict().items() if k in ("blur", "n_cell", "n_goal")},
    }
    for name in MAPS:
        part = {
            **_scores(*cells[name]),
            **{f"goal_{k}": v for k, v in _scores(*goals[name]).items()},
            "max_cell_gap": round(max(c[f"{name}_gap"] for c in table_cells), 4),
        }
        summary.update(part) if name == "calibrated" else summary.update({"baseline": part})
    # Where the two maps picked the same goal, they share its trials (common random numbers).
    same = [np.allclose(a[1], b[1], atol=5e-5) for a, b in zip(new["goals"], old["goals"])]
    summary["baseline"]["same_goal_share"] = round(float(np.mean(same)), 3) if same else None
    summary["table2_cells"] = table_cells
    summary["trials"], summary["goal_trials"] = len(cells["calibrated"][1]), len(goals["calibrated"][1])
    # Can the measurement tell? The calibrated map's ECE against its null for this n, a smoothed ECE
    # with its interval and Spiegelhalter's test, over all trials and per covariance.
    cell_var = np.array([var for *_, var in new["cells"]], float)
    goal_var = np.repeat([var for *_, var in new["goals"]], per_goal)
    summary["random_cells"] = check_by_covariance(*cells["calibrated"], cell_var, run.seed)
    summary["chosen_goals"] = check_by_covariance(*goals["calibrated"], goal_var, run.seed)
    summary["heldout_trials"] = len(cells["calibrated"][1]) + len(goals["calibrated"][1])
    return CalibrationResult(summary=summary, cells=cells, goals=goals)


# The belief covariances the checks are broken down by: isotropic variance ranges, m^2.
COVARIANCE_GROUPS = (("C = 0", 0.0, 0.0), ("0 < C <= 0.01", 1e-12, 0.01), ("0.01 < C <= 0.04", 0.01 + 1e-12, 1.0))


def check_by_covariance(predicted, outcome, variance, seed: int) -> dict:
    """calibration_check over every trial, and per covariance group (groups with fewer than 20 trials left out)."""
    out = calibration_check(predicted, outcome, seed=seed)
    out["by_covariance"] = {}
    for label, lo, hi in COVARIANCE_GROUPS:
        k = (variance >= lo) & (variance <= hi)
        if k.sum() >= 20:
            out["by_covariance"][label] = calibration_check(predicted[k], outcome[k], seed=seed)
    return out


def _table2_cells(model: ArplaceModel, run: RunSettings, configs: dict, per_cell: int, tag: str) -> list[dict]:
    """Each map's goal for Table II's cups and covariances: reported against realized, per_cell trials each."""
    plans, specs = [], []
    for ci, cup in enumerate(run.test_positions):
        for vi, var in enumerate(TABLE2_VARIANCES):
            cell = ci * len(TABLE2_VARIANCES) + vi
            row = {"cup": cup, "covariance": var}
            for k, name in enumerate(MAPS):
                grid = belief_map(model, cup, var, configs[name], task=run.task)
                goal = arplace_goal(grid)
                row[f"{name}_goal"] = [round(float(v), 4) for v in goal]
                row[f"{name}_reported"] = round(goal_probability(grid, goal), 4)
                row[f"{name}_clipped_share"] = round(float(grid.clipped_share), 3)
                # Table II's own trials of the cell first (its seeds and specs), for both maps.
                seeds = trial_seeds("table2", run.seed, per_cell, block=cell)
                specs += cell_specs(run, cup, var, goal, seeds, judge="kinematic", arm=run.robot.default_arm())
            plans.append(row)
    ok = np.array([r.success for r in run_stored(specs, run, run.tag(tag))], float)
    ok = ok.reshape(len(plans), len(MAPS), per_cell)
    for row, cell_ok in zip(plans, ok):
        for k, name in enumerate(MAPS):
            row[f"{name}_realized"] = round(float(cell_ok[k].mean()), 4)
            row[f"{name}_gap"] = round(abs(row[f"{name}_reported"] - row[f"{name}_realized"]), 4)
        row["trials"] = per_cell
    return plans
