"""The main job on the tiny profile: it writes the report, the figures and the HTML."""

import json
import subprocess
import sys


def test_demo_tiny_profile_writes_report_and_figures(tmp_path):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "arplace_drake.cli", "demo", "--profile", "tiny", "--out", str(out),
                        "--json"], capture_output=True, text=True, check=True)
    summary = json.loads(p.stdout)
    for name in ("report.md", "report.html", "trial.html", "capmap_spheres.html", "fig6_capability_slices.png",
                 "fig7_base_placements.png", "fig8_human_places.png", "fig9abc_exploration.png",
                 "fig9d_learning_curves.png", "fig10_human_distance.png", "capmap.npz", "trials.sqlite"):
        assert (out / name).stat().st_size > 1000, name
    report = (out / "report.md").read_text()
    # The report's Table I is what the experiment command prints for the same seed.
    t1 = json.loads(subprocess.run([sys.executable, "-m", "arplace_drake.cli", "experiment", "table1",
                                    "--profile", "tiny", "--out", str(out), "--json"],
                                   capture_output=True, text=True, check=True).stdout)
    assert t1["rows"] == summary["table1"]["rows"]
    for row in t1["rows"]:
        assert f"| {row['strategy']} | {row['training_set_size']} | {row['percent_less']:.1f} | " \
               f"{row['percent_correct']:.1f} |" in report
    assert "<table" in (out / "report.html").read_text()
    assert summary["trial"]["outcome"] == "success"
