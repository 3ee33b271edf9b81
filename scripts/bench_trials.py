#!/usr/bin/env python3
"""Trial benchmark: kinematic trials per second (1 and 2 workers), physics real-time
factor, and the agreement between the kinematic and the physics judge.

Prints one JSON object:

* ``kinematic_trials_per_s_1_worker`` / ``_2_workers``: the same specs (base goals uniform
  in the default exploration rectangle around the cup) run in this process and in a pool
  of 2 worker processes (worker start-up included).
* ``physics_realtime_factor``: simulated seconds per wall second of the contact simulation.
* ``kinematic_physics_agreement``: the share of equal outcomes over ``--agreement-trials``
  trials spread over 3 cup positions and the belief covariances 0, 0.0025 and 0.01 m^2,
  with base goals near the cup; ``..._on_judged`` over those that reach the judges (the
  planning stages are shared); ``confusion`` counts (kinematic, physics) pairs. A second
  set, ``wrong_belief_*``, gives the robot a confident but wrong belief (zero covariance,
  the cup up to 4 cm away), so that most trials end at the judges.

Usage: python scripts/bench_trials.py [--quick]
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import sys
import time

import numpy as np


def default_specs(n, rng, cup=(0.0, -0.2), cov=0.0):
    from arplace_drake.trials import specs_around
    draws = [(rng.uniform(-0.6, 0.6), rng.uniform(-1.0, -0.2), int(rng.integers(1 << 30))) for _ in range(n)]
    return specs_around(cup, [d[:2] for d in draws], [d[2] for d in draws], cov=cov)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--agreement-trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    import logging
    logging.getLogger("drake").setLevel(logging.WARNING)
    from arplace_drake.frames import X_WO as cup_in_world
    from arplace_drake.trials import TrialRunner, TrialSpec, run_trials

    rng = np.random.default_rng(args.seed)
    out: dict = {}
    n = 100 if args.quick else 400
    specs = default_specs(n, rng)
    t = time.perf_counter()
    serial = run_trials(specs, workers=1)
    out["kinematic_trials_per_s_1_worker"] = round(n / (time.perf_counter() - t), 1)
    t = time.perf_counter()
    pooled = run_trials(specs, workers=2)
    out["kinematic_trials_per_s_2_workers"] = round(n / (time.perf_counter() - t), 1)
    out["pool_equals_serial"] = all(a.same_outcome(b) for a, b in zip(serial, pooled))
    out["default_rectangle_outcomes"] = dict(collections.Counter(r.outcome.value for r in serial))

    runner = TrialRunner()

    def agreement(spec_list, prefix):
        pairs = []
        for s in spec_list:
            k = runner.run(s)
            p = runner.run(dataclasses.replace(s, judge="physics"))
            pairs.append((k.outcome.value, p.outcome.value, "judge_wall" in k.timings))
        judged = [(a, b) for a, b, j in pairs if j]
        out[f"{prefix}agreement"] = round(float(np.mean([a == b for a, b, _ in pairs])), 3)
        out[f"{prefix}agreement_on_judged"] = round(float(np.mean([a == b for a, b in judged])), 3) if judged else None
        out[f"{prefix}success_agreement_on_judged"] = round(float(np.mean(
            [(a == "success") == (b == "success") for a, b in judged])), 3) if judged else None
        out[f"{prefix}trials"], out[f"{prefix}judged"] = len(pairs), len(judged)
        out[f"{prefix}confusion"] = {f"{a}|{b}": c for (a, b), c in
                                     sorted(collections.Counter((a, b) for a, b in judged).items())}

    m = 40 if args.quick else args.agreement_trials
    natural = []
    for i in range(m):
        cup = [(-0.2, -0.25), (0.0, -0.2), (0.2, -0.15)][i % 3]
        cov = [0.0, 0.0025, 0.01][(i // 3) % 3]
        o = cup_in_world(TrialSpec().table, cup)[:2, 3]
        natural.append(TrialSpec(cup_mean=list(cup), cup_cov=[cov, 0, 0, cov],
                                 base_goal=[float(o[0] + rng.uniform(-0.35, 0.35)),
                                            float(o[1] + rng.uniform(-0.75, -0.45))],
                                 seed=int(rng.integers(1 << 30))))
    agreement(natural, "kinematic_physics_")
    wrong = []
    for i in range(m // 2):
        off = rng.uniform(-0.04, 0.04, 2)
        o = cup_in_world(TrialSpec().table, (0.0, -0.2))[:2, 3]
        wrong.append(TrialSpec(cup_mean=[0.0, -0.2], cup_cov=[0.0] * 4, cup_true=[float(off[0]), float(-0.2 + off[1])],
                               base_goal=[float(o[0] + rng.uniform(-0.25, 0.3)), float(o[1] + rng.uniform(-0.7, -0.5))],
                               seed=int(rng.integers(1 << 30))))
    agreement(wrong, "wrong_belief_")
    ph = runner.physics
    out["physics_realtime_factor"] = round(ph.sim_seconds / ph.wall_seconds, 2)
    out["physics_sim_seconds"] = round(ph.sim_seconds, 1)
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
