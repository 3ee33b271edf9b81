"""Table I over seeds: the aggregation by hand, and the --seeds option's parsing."""

import argparse

import pytest

from arplace_drake.cli.common import seed_range
from arplace_drake.experiments.table1 import summarise_seeds


def _summary(seed, less, correct, size):
    return {
        "seed": seed,
        "profile": "demo",
        "rows": [
            {"strategy": "default", "training_set_size": 100, "percent_less": 0.0, "percent_correct": 90.0},
            {"strategy": "active", "training_set_size": size, "percent_less": less, "percent_correct": correct},
        ],
    }


def test_the_rows_are_mean_and_sample_sd_over_seeds():
    out = summarise_seeds([_summary(0, 50.0, 90.0, 50), _summary(1, 70.0, 92.0, 30), _summary(2, 60.0, 94.0, 40)])
    active = out["rows"][1]
    assert out["seeds"] == [0, 1, 2] and active["strategy"] == "active"
    assert active["percent_less_mean"] == 60.0 and active["percent_less_sd"] == 10.0  # sd of 50, 70, 60 (n - 1)
    assert active["percent_correct_mean"] == 92.0 and active["percent_correct_sd"] == 2.0
    assert active["training_set_size_mean"] == 40.0 and [r["seed"] for r in active["per_seed"]] == [0, 1, 2]
    assert summarise_seeds([_summary(5, 50.0, 90.0, 50)])["rows"][1]["percent_less_sd"] == 0.0
    with pytest.raises(ValueError):
        summarise_seeds([])


def test_each_seeds_learning_curve_is_kept_and_drawn(tmp_path):
    from arplace_drake.viz.plots import plot_learning_curves_by_seed

    summaries = []
    for seed, active in ((0, [80.0, 91.0]), (1, [82.0, 93.0])):
        s = _summary(seed, 60.0 + seed, 92.0, 40)
        s["learning_curves"] = {
            "default": {"sizes": [10, 100], "percent_correct": [85.0, 90.0 + seed]},
            "active": {"sizes": [10, 100], "percent_correct": active},
        }
        summaries.append(s)
    out = summarise_seeds(summaries)
    curves = {r["strategy"]: [p["learning_curve"] for p in r["per_seed"]] for r in out["rows"]}
    assert curves["active"][1] == {"sizes": [10, 100], "percent_correct": [82.0, 93.0]}  # seed 1's, as given
    assert curves["default"][0]["percent_correct"] == [85.0, 90.0]
    path = plot_learning_curves_by_seed(out, tmp_path / "curves.png")
    assert path.stat().st_size > 10_000
    # Summaries without curves (older ones) aggregate as before and have nothing to draw.
    bare = summarise_seeds([_summary(0, 50.0, 90.0, 50)])
    assert "learning_curve" not in bare["rows"][1]["per_seed"][0]
    with pytest.raises(ValueError, match="no learning curves"):
        plot_learning_curves_by_seed(bare, tmp_path / "none.png")


@pytest.mark.parametrize("text, seeds", [("0-4", [0, 1, 2, 3, 4]), ("3", [3]), ("1,5,9", [1, 5, 9])])
def test_seed_ranges_parse(text, seeds):
    assert seed_range(text) == seeds


@pytest.mark.parametrize("text", ["4-0", "a-b", "1,1", "0-1000", "-3", ""])
def test_bad_seed_ranges_are_refused(text):
    with pytest.raises(argparse.ArgumentTypeError):
        seed_range(text)
