"""The main job on the tiny profile: it writes the report, the figures and the HTML."""

import json
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from arplace_drake.experiments.common import planned_stages
from arplace_drake.robot import load_robot
from arplace_drake.trials import Outcome
from arplace_drake.trials.seeds import trial_seeds


def experiment(name: str, out, *extra: str) -> dict:
    """The JSON that ``arplace experiment NAME --profile tiny --out OUT --json [EXTRA...]`` prints."""
    cmd = [
        sys.executable,
        "-m",
        "arplace_drake.cli",
        "experiment",
        name,
        "--profile",
        "tiny",
        "--out",
        str(out),
        "--json",
        *extra,
    ]
    return json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)


def test_demo_tiny_profile_writes_report_and_figures(tmp_path):
    out = tmp_path / "out"
    p = subprocess.run(
        [sys.executable, "-m", "arplace_drake.cli", "demo", "--profile", "tiny", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    summary = json.loads(p.stdout)
    # Every command's "[k/n]" labels count the stages it ran: the plan is checked against the run.
    assert len(summary["stages"]) == planned_stages("demo", load_robot("b21"))
    assert summary["stages"][-1]["stage"].startswith(f"[{len(summary['stages'])}/{len(summary['stages'])}]")
    for name in (
        "report.md",
        "report.html",
        "trial.html",
        "episode.html",
        "capmap_spheres.html",
        "fig6_capability_slices.png",
        "fig7_base_placements.png",
        "fig8_human_places.png",
        "fig9abc_exploration.png",
        "fig9d_learning_curves.png",
        "fig10_human_distance.png",
        "fig11_boundaries.png",
        "fig12_arplace.png",
        "fig_heading.png",
        "fig_calibration.png",
        "fig_fixed_sweep.png",
        "capmap.npz",
        "trials.sqlite",
        "pdm.npz",
    ):
        assert (out / name).stat().st_size > 1000, name
    report = (out / "report.md").read_text()
    # The report's Table I is what the experiment command prints for the same seed.
    t1 = experiment("table1", out)
    assert t1["rows"] == summary["table1"]["rows"]
    assert len(t1["stages"]) == planned_stages("table1", load_robot("b21"))
    for row in t1["rows"]:
        assert (
            f"| {row['strategy']} | {row['training_set_size']} | {row['percent_less']:.1f} | "
            f"{row['percent_correct']:.1f} |" in report
        )
    # So is its Table II.
    t2 = experiment("table2", out)
    assert t2["rows"] == summary["table2"]["rows"] and t2["summary"] == summary["table2"]["summary"]
    assert len(t2["stages"]) == planned_stages("table2", load_robot("b21"))
    assert len(t2["rows"]) == 54 and all(r["trials"] == 10 for r in t2["rows"])  # 3 cups x 3 C x 6 strategies
    for s in t2["summary"]:
        assert f"{100 * s['arplace']:.0f} %" in report and f"{100 * s['fixed']:.0f} %" in report
    loo = t2["generalisation"]["leave_one_out"]  # the PDM and the pooled SVM, each cup left out
    assert len(loo["per_task_pdm"]) == len(loo["per_task_pooled"]) == len(loo["pooled_cup_scales"]) == 12
    assert loo["pooled_percent_correct"] == pytest.approx(np.mean(loo["per_task_pooled"]), abs=0.06)
    assert f"(pooled) {loo['pooled_percent_correct']:.1f} %" in report
    # A certain cup gives every Monte-Carlo draw the same boundary: ARPLACE's cell, deep inside it, has share 1.
    assert all(r["map_share"] > 0.99 for r in t2["rows"] if r["covariance"] == 0.0 and r["strategy"] == "arplace")
    assert {r["strategy"] for r in t2["rows"]} == {
        "arplace",
        "fixed",
        "fixed_tuned",
        "reachability_only",
        "arplace_both_arms",
        "arplace_turned",
    }
    # The calibration and the sweep are in the report as the experiment commands print them.
    cal = experiment("calibration", out)
    assert cal["expected_calibration_error"] == summary["calibration"]["expected_calibration_error"]
    assert len(cal["stages"]) == planned_stages("calibration", load_robot("b21"))
    keys = {"expected_calibration_error", "null_ece_median", "null_ece_p95", "smooth_ece", "smooth_ece_ci"}
    for part in ("random_cells", "chosen_goals"):
        assert keys | {"calibration_test_p", "by_covariance"} <= cal[part].keys()
        assert cal[part]["null_ece_median"] <= cal[part]["null_ece_p95"]
    assert cal["random_cells"]["expected_calibration_error"] == cal["expected_calibration_error"]
    assert cal["heldout_trials"] == cal["trials"] + cal["goal_trials"]
    assert "| random cells, all |" in report
    assert f"| largest gap at Table II's cells | {cal['max_cell_gap']:.3f} |" in report
    # Common random numbers: where both maps chose the same goal for a Table II cell, its trials are
    # the same ones, so the realized rates are equal; the tiny profile's cells are certain to include one
    # (C = 0, where both maps' best cell is the same deep-inside cell).
    same = [c for c in cal["table2_cells"] if c["calibrated_goal"] == c["baseline_goal"]]
    assert same and all(c["calibrated_realized"] == c["baseline_realized"] for c in same)
    # Table II's ARPLACE trials of a cell are the first of the calibrated map's trials there, run once:
    # at each cell's goal the store holds the calibration's 20 trials, not Table II's 10 beside them.
    arplace = {(tuple(r["cup"]), r["covariance"]): r for r in summary["table2"]["rows"] if r["strategy"] == "arplace"}
    with sqlite3.connect(out / "trials.sqlite") as db:
        stored = [(json.loads(spec), ok) for spec, ok in db.execute("SELECT spec, success FROM trials")]
    for cell, c in enumerate(cal["table2_cells"]):  # cup-major, as Table II's seed blocks
        seeds = set(trial_seeds("table2", 0, 20, block=cell))
        assert arplace[(tuple(c["cup"]), c["covariance"])]["goal"] == c["calibrated_goal"]
        at_goal = [
            ok
            for spec, ok in stored
            if spec["seed"] in seeds
            and spec["cup_mean"] == c["cup"]
            and spec["cup_cov"][0] == c["covariance"]
            and np.allclose(spec["base_goal"], c["calibrated_goal"], atol=5e-5)
            and spec["arm"] == "right"
            and spec["heading_offset"] == 0.0
        ]
        assert len(at_goal) == c["trials"] == 20 and np.mean(at_goal) == c["calibrated_realized"]
    # --heldout sets the measurement's size; the model is the profile's (its Table I read back).
    bigger = experiment("calibration", out, "--heldout", "300")
    assert bigger["heldout_trials"] == 300 and bigger["calibration"] == cal["calibration"]
    assert bigger["trials"] == 300 - bigger["goal_trials"] and bigger["goal_trials"] % 2 == 0
    sweep = experiment("fixed-sweep", out)
    assert sweep["rows"] == summary["fixed_sweep"]["rows"]
    assert len(sweep["stages"]) == planned_stages("fixed-sweep", load_robot("b21"))
    # And its free-heading comparison.
    heading = experiment("heading", out)
    assert heading["rows"] == summary["heading"]["rows"]
    assert len(heading["stages"]) == planned_stages("heading", load_robot("b21"))
    assert "Beyond the paper: free base heading" in report
    assert "<table" in (out / "report.html").read_text()
    assert summary["trial"]["outcome"] in {"success", "unreachable", "no_arm_path", "grasp_missed"}
    # The closed-loop episode of the recorded trial's cup ended with an outcome, reported as it ended.
    assert summary["episode"]["outcome"] in {o.value for o in Outcome}
    assert f"{summary['episode']['outcome']} ({summary['episode']['detail']})" in report
