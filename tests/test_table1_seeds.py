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


@pytest.mark.parametrize("text, seeds", [("0-4", [0, 1, 2, 3, 4]), ("3", [3]), ("1,5,9", [1, 5, 9])])
def test_seed_ranges_parse(text, seeds):
    assert seed_range(text) == seeds


@pytest.mark.parametrize("text", ["4-0", "a-b", "1,1", "0-1000", "-3", ""])
def test_bad_seed_ranges_are_refused(text):
    with pytest.raises(argparse.ArgumentTypeError):
        seed_range(text)
