"""arplace_drake.examples.embed: CupLocalizer, ArplaceSystem and the goal selectors in a user's diagram."""

import json
import subprocess
import sys

import numpy as np

from arplace_drake import goals, probability_map
from arplace_drake.learning.pdm import PointDistributionModel
from arplace_drake.table import training_tasks

EXAMPLE = [sys.executable, "-m", "arplace_drake.examples.embed"]
ANG = np.linspace(0, 2 * np.pi, 40, endpoint=False)


def _synthetic_pdm():
    tasks = np.array(training_tasks())
    bounds = [
        np.column_stack([-0.1 + 0.3 * np.cos(ANG), -0.55 + (0.1 + 0.5 * (-0.1 - y)) * np.sin(ANG)]) for _, y in tasks
    ]
    return PointDistributionModel().fit(bounds, tasks)


def test_example_diagram_localises_the_cup_and_picks_the_maps_best_cell(tmp_path):
    pdm = _synthetic_pdm()
    pdm.save(tmp_path / "pdm.npz")
    html = tmp_path / "arplace.html"
    p = subprocess.run(
        [*EXAMPLE, "--pdm", str(tmp_path / "pdm.npz"), "--cup", "0.1", "-0.2", "--trial", "--html", str(html)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    mean, cov = np.array(out["cup_mean"]), np.array(out["cup_covariance"])
    # Five observations from 1.5 m (sigma about 2 cm each) pull the 0.2 m prior onto the cup.
    assert np.linalg.norm(mean - [0.1, -0.2]) < 0.03 and np.trace(cov) < 0.002
    # The goal is the most probable cell of the map for that belief, computed here afresh.
    ref = probability_map.probability_map(pdm, out["cup_mean"], np.array(out["cup_covariance"]))
    assert out["arplace_probability"] == ref.values.max()
    assert out["arplace_probability"] >= out["fixed_probability"]
    np.testing.assert_allclose(out["arplace_goal"], goals.arplace_goal(ref), atol=1e-4)
    assert out["trial"]["outcome"] in {
        "success",
        "unreachable",
        "no_arm_path",
        "grasp_missed",
        "base_goal_in_collision",
        "no_base_path",
        "cup_knocked_over",
    }
    assert html.stat().st_size > 10_000


def test_example_reports_a_missing_model_in_one_line(tmp_path):
    p = subprocess.run([*EXAMPLE, "--pdm", str(tmp_path / "none.npz")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "no PDM file" in p.stderr and "Traceback" not in p.stderr
