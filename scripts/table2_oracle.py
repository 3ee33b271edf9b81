#!/usr/bin/env python3
"""A brute-force bound for Table II: how good can any single base goal be?

For one believed cup (mean, isotropic variance) it runs ``--trials`` trials from every goal
of a grid (5 cm, the robot's side of the table), picks the best goal, and then runs fresh
trials (other seeds) from that best goal, from ARPLACE's goal (a PDM file, e.g. the demo's
``out/pdm.npz``) and from FIXED's. The fresh rates compare the three without the bias of
picking the best of many noisy cells. Prints one JSON object.

Usage:
    python scripts/table2_oracle.py --pdm out/pdm.npz --cup 0.0 -0.2 --variance 0.01
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pdm", default="out/pdm.npz", help="the PDM ARPLACE uses")
    parser.add_argument("--cup", type=float, nargs=2, default=(0.0, -0.2), help="believed cup (x, y), table top")
    parser.add_argument("--variance", type=float, default=0.01, help="isotropic belief variance, m^2")
    parser.add_argument("--trials", type=int, default=40, help="trials per grid goal")
    parser.add_argument("--fresh", type=int, default=400, help="fresh trials for the best, ARPLACE and FIXED goals")
    parser.add_argument("--step", type=float, default=0.05, help="grid step, m")
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("--store", default="out/oracle.sqlite", help="trial store (reruns reuse it)")
    args = parser.parse_args(argv)

    from arplace_drake.config import ArplaceConfig
    from arplace_drake.goals import arplace_goal, fixed_goal
    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.probability_map import probability_map
    from arplace_drake.trials import TrialSpec, TrialStore, run_trials

    cup, var = list(args.cup), args.variance
    cov = [var, 0.0, 0.0, var]
    xs = np.round(np.arange(cup[0] - 0.45, cup[0] + 0.25 + 1e-9, args.step), 4)
    ys = np.round(np.arange(-0.90, -0.70 + 1e-9, args.step), 4)
    goals = [(float(x), float(y)) for x in xs for y in ys]

    def specs(goal, n, seed0):
        return [TrialSpec(cup_mean=cup, cup_cov=cov, base_goal=list(goal), seed=seed0 + i) for i in range(n)]

    with TrialStore(args.store) as store:
        grid_specs = [s for g in goals for s in specs(g, args.trials, 1_000)]
        ok = np.array(
            [
                r.success
                for r in run_trials(
                    grid_specs, store=store, tag="oracle-grid", workers=args.workers, quiet=False, stage="grid trials"
                )
            ]
        )
        rates = ok.reshape(len(goals), args.trials).mean(axis=1)
        best = goals[int(np.argmax(rates))]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            grid = probability_map(ArplaceModel.load(args.pdm), cup, np.diag([var, var]), ArplaceConfig())
        named = {
            "best_grid_goal": best,
            "arplace": tuple(arplace_goal(grid).tolist()),
            "fixed": tuple(fixed_goal(cup).tolist()),
        }
        fresh = {}
        for name, goal in named.items():
            res = run_trials(
                specs(goal, args.fresh, 900_000),
                store=store,
                tag=f"oracle-{name}",
                workers=args.workers,
                quiet=False,
                stage=f"{name} trials",
            )
            rate = float(np.mean([r.success for r in res]))
            fresh[name] = {"goal": [round(v, 4) for v in goal], "success_rate": round(rate, 3)}
    print(
        json.dumps(
            {
                "cup": cup,
                "variance": var,
                "trials_per_grid_goal": args.trials,
                "fresh_trials": args.fresh,
                "grid_best_rate": round(float(rates.max()), 3),
                "fresh": fresh,
                "grid": [[g[0], g[1], round(float(r), 3)] for g, r in zip(goals, rates)],
            },
            sort_keys=True,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
