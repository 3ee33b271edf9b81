#!/usr/bin/env python3
"""Is the map's calibration limited by its method or by the trials it is fitted on? A cross-fit.

Reads back, from a demo folder's store, the calibration's own fit trials and the held-out trials
of ``arplace experiment calibration --heldout N`` (run that first: trials the store lacks are run,
which for 10,000 takes many minutes), then:

* ``fit_vs_heldout``: per covariance band, the chosen goals' mean share and success rate in the
  fit trials and in the held-out ones (the same selector, the same distribution of beliefs);
* ``crossfit``: the calibration refitted (same method, :meth:`MapCalibration.fit`) on half the
  held-out beliefs and read on the other half, both ways, scored as the experiment scores the
  shipped one (ECE against its null, Spiegelhalter's test, per covariance band).

Prints one JSON object.

Usage:
    python scripts/calibration_crossfit.py --out out --heldout 10000
    python scripts/calibration_crossfit.py --robot ridgeback_panda --out out-panda --heldout 10000
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", default="b21", help="the robot (default: b21)")
    parser.add_argument("--out", required=True, help="the demo's output folder (its trials.sqlite)")
    parser.add_argument("--heldout", type=int, default=None, help="the held-out size measured (default: the profile's)")
    parser.add_argument("--profile", default="demo", help="the profile (default: demo)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")  # far draws clipped to the PDM's range

    from arplace_drake.config import ArplaceConfig
    from arplace_drake.experiments.calibration import COVARIANCE_GROUPS, check_by_covariance, heldout_sizes
    from arplace_drake.experiments.common import RunSettings
    from arplace_drake.experiments.model import calibration_samples, calibration_trials, fit_arplace_model, fit_sizes
    from arplace_drake.experiments.table1 import run_table1
    from arplace_drake.learning.calibration import MapCalibration

    run = RunSettings(profile=args.profile, seed=args.seed, out_dir=args.out, robot=args.robot, quiet=True)
    model = fit_arplace_model(run, run_table1(run))
    config = ArplaceConfig(calibrated=False)  # the share the calibration is fitted for

    def trials(part, n_cells, n_beliefs, per_goal, tag):
        d = calibration_trials(model.first, run, n_cells, n_beliefs, per_goal, part=part, tag=tag, config=config)
        cells, goals = calibration_samples(d)
        return goals, cells

    n_cells, n_beliefs, per_goal = fit_sizes(args.profile)
    fit_goals, _ = trials(0, n_cells, n_beliefs, per_goal, f"calibration-fit-{args.profile}")
    h_cells, h_beliefs, h_per_goal, _ = heldout_sizes(args.profile, args.heldout)
    goals, cells = trials(1, h_cells, h_beliefs, h_per_goal, f"calibration-test-{args.profile}")

    report = {"robot": args.robot, "heldout_trials": len(cells) + len(goals) * h_per_goal, "fit_vs_heldout": {}}
    for label, lo, hi in COVARIANCE_GROUPS:
        row = {}
        for name, g in (("fit", fit_goals), ("heldout", goals)):
            k = (g[:, 2] >= lo) & (g[:, 2] <= hi)
            row[name] = {"beliefs": int(k.sum()), "mean_share": round(float(g[k, 0].mean()), 4)}
            row[name]["success_rate"] = round(float(g[k, 1].mean()), 4)
        report["fit_vs_heldout"][label] = row

    # Two folds over the held-out beliefs (goals) and trials (cells), each fitted on one, read on the other.
    rng = np.random.default_rng(args.seed)
    gfold, cfold = rng.permutation(len(goals)) % 2, rng.permutation(len(cells)) % 2
    parts = {"cells": ([], [], []), "goals": ([], [], [])}
    for f in (0, 1):
        g, c = goals[gfold == f], cells[cfold == f]
        cal = MapCalibration.fit(
            config.blur,
            c[:, 0],
            c[:, 1],
            np.repeat(g[:, 0], h_per_goal),
            np.repeat(g[:, 1], h_per_goal),
            np.repeat(g[:, 2], h_per_goal),
            cell_variance=c[:, 2],
        )
        g, c = goals[gfold != f], cells[cfold != f]
        parts["cells"][0].extend(cal.for_variance(var).cell(share) for share, _, var in c)
        parts["cells"][1].extend(c[:, 1])
        parts["cells"][2].extend(c[:, 2])
        for share, rate, var in g:
            successes = int(round(rate * h_per_goal))
            parts["goals"][0].extend([float(cal.for_variance(var).goal(share))] * h_per_goal)
            parts["goals"][1].extend([1.0] * successes + [0.0] * (h_per_goal - successes))
            parts["goals"][2].extend([var] * h_per_goal)
    report["crossfit"] = {
        name: check_by_covariance(np.array(p), np.array(y), np.array(v), args.seed) for name, (p, y, v) in parts.items()
    }
    print(json.dumps(report, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
