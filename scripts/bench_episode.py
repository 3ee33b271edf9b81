#!/usr/bin/env python3
"""Episode benchmark: the closed-loop diagram against the physics judge, its speed, and the online row.

Prints one JSON object:

* ``episode_physics_agreement``: the share of equal outcomes between an episode
  (``systems/episode.py``: one diagram, the camera and localiser in the loop) and the trial
  runner with the physics judge, over ``--trials`` matched trials: the same belief, true
  cup, base goal (given: ``strategy="goal"``) and planner seed; what differs is only what a
  closed loop changes (the arrival estimate comes from the in-loop localiser, which also
  watched during the drive, and the base rests a second longer). ``..._on_judged`` over the
  trials both brought to the grasp; ``confusion`` counts (physics judge, episode) pairs. The
  specs are bench_trials.py's "natural" set: 3 cups, covariances 0, 0.0025 and 0.01 m^2,
  base goals in the inner part of the exploration rectangle.
* ``episode_realtime_factor``: simulated seconds per wall second of those episodes, one
  process, Meshcat off (``physics_judge_realtime_factor`` the judge's, same trials).
* ``online``: with ``--pdm`` (a calibrated PDM of ``arplace demo``) and ``--online-trials N``,
  Table II's online row: at Table II's 3 cups and C = 0.01 and 0.04, N episodes a cell of
  one-shot ARPLACE, ARPLACE online (least commitment: the localiser keeps observing while
  the base drives, and the base replans when the goal moves more than 10 cm while it is
  more than 50 cm from it) and FIXED online (FIXED at the robot's a-priori offset, replanned
  the same way), with Fisher's tests of online ARPLACE against the other two.

Usage: python scripts/bench_episode.py [--trials 120] [--pdm out/pdm.npz --online-trials 20]
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import sys
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pdm", help="a fitted PDM for the online row (out/pdm.npz of arplace demo)")
    ap.add_argument("--online-trials", type=int, default=0, help="episodes per cell and strategy of the online row")
    args = ap.parse_args()
    import logging

    logging.getLogger("drake").setLevel(logging.WARNING)
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from bench_trials import regions

    from arplace_drake.frames import X_WO
    from arplace_drake.robot import load_robot
    from arplace_drake.scenario import load_scenario
    from arplace_drake.systems.diagrams import MakeArplaceEpisode, run_episode
    from arplace_drake.systems.episode import EpisodeConfig
    from arplace_drake.trials import TrialRunner, TrialSpec

    robot = load_robot()
    runner = TrialRunner(robot=robot)
    sc = load_scenario()
    rng = np.random.default_rng(args.seed)
    area = regions(robot)["natural"]
    out: dict = {"trials": args.trials}
    pairs, sim, wall = [], 0.0, 0.0
    t_judge0 = runner.physics.wall_seconds if runner._physics else 0.0
    for i in range(args.trials):
        cup = [(-0.2, -0.25), (0.0, -0.2), (0.2, -0.15)][i % 3]
        cov = [0.0, 0.0025, 0.01][(i // 3) % 3]
        o = X_WO(sc.table, cup)[:2, 3]
        (x0, x1), (y0, y1) = area
        spec = TrialSpec(
            cup_mean=list(cup),
            cup_cov=[cov, 0, 0, cov],
            judge="physics",
            arm="right",
            base_goal=[float(o[0] + rng.uniform(x0, x1)), float(o[1] + rng.uniform(y0, y1))],
            seed=int(rng.integers(1 << 30)),
        )
        judged = runner.run(spec)
        ep = MakeArplaceEpisode(
            sc.with_cup(judged.cup_true).with_belief(cup, np.diag([cov, cov])),
            strategy="goal",
            goal=spec.base_goal,
            runner=runner,
            config=EpisodeConfig(arm="right", seed=spec.seed),
        )
        r = run_episode(ep, seed=spec.seed)
        sim, wall = sim + r.sim_seconds, wall + r.wall_seconds
        pairs.append((judged.outcome.value, r.outcome, "judge_wall" in judged.timings and r.arm != ""))
        print(f"\r{i + 1}/{args.trials} episodes", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    if not pairs:  # --trials 0: the online row only
        if args.pdm and args.online_trials:
            out["online"] = online_row(args, robot, runner, sc)
        json.dump(out, sys.stdout, sort_keys=True)
        print()
        return
    both = [(a, b) for a, b, j in pairs if j]
    out["episode_physics_agreement"] = round(float(np.mean([a == b for a, b, _ in pairs])), 3)
    out["episode_physics_agreement_on_judged"] = round(float(np.mean([a == b for a, b in both])), 3) if both else None
    out["episode_physics_success_agreement"] = round(
        float(np.mean([(a == "success") == (b == "success") for a, b, _ in pairs])), 3
    )
    out["judged"] = len(both)
    out["confusion"] = {f"{a}|{b}": c for (a, b), c in sorted(collections.Counter((a, b) for a, b, _ in pairs).items())}
    out["episode_realtime_factor"] = round(sim / wall, 2)
    ph = runner.physics
    out["physics_judge_realtime_factor"] = round(ph.sim_seconds / (ph.wall_seconds - t_judge0), 2)
    out["episode_sim_seconds"] = round(sim, 1)
    if args.pdm and args.online_trials:
        out["online"] = online_row(args, robot, runner, sc)
    json.dump(out, sys.stdout, sort_keys=True)
    print()


def online_row(args, robot, runner, sc) -> dict:
    """Table II's online row: one-shot ARPLACE, ARPLACE online and FIXED online at C = 0.01 and 0.04."""
    from arplace_drake.experiments.common import RunSettings, fisher
    from arplace_drake.experiments.table2 import TABLE2_CUPS
    from arplace_drake.goals import robot_fixed_offset
    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.systems.diagrams import MakeArplaceEpisode, run_episode
    from arplace_drake.systems.episode import EpisodeConfig
    from arplace_drake.trials.seeds import trial_seeds
    from arplace_drake.trials.spec import TrialSpec, draw_true_cup

    model = ArplaceModel.load(args.pdm)
    run = RunSettings(robot=robot)
    offset, _ = robot_fixed_offset(run.capmap(), run.robot)
    base = EpisodeConfig(arm="right", online=True, replan_threshold=0.10, commit_distance=0.5)
    strategies = {
        "arplace_one_shot": ("arplace", dataclasses.replace(base, online=False)),
        "arplace_online": ("arplace", base),
        "fixed_online": ("fixed", base),
    }
    row: dict = {
        "fixed_offset": [round(float(v), 3) for v in offset],
        "trials_per_cell": args.online_trials,
        "cups": [list(c) for c in TABLE2_CUPS],
    }
    for var in (0.01, 0.04):
        counts = {}
        for name, (strategy, config) in strategies.items():
            ok, n, replans, t = 0, 0, 0, time.perf_counter()
            for k, cup in enumerate(TABLE2_CUPS):
                cov = np.diag([var, var])
                # The same episodes (true cups, noise, planner seeds) for every strategy.
                for s in trial_seeds("episode", args.seed, args.online_trials, block=3 * k + (var == 0.04)):
                    true_cup = draw_true_cup(
                        TrialSpec(cup_mean=list(cup), cup_cov=[var, 0, 0, var], seed=s), np.random.default_rng(s)
                    )
                    scenario = dataclasses.replace(
                        sc.with_cup(true_cup).with_belief(cup, cov), fixed_offset=[float(v) for v in offset]
                    )
                    ep = MakeArplaceEpisode(
                        scenario, model, strategy, runner=runner, config=dataclasses.replace(config, seed=s)
                    )
                    r = run_episode(ep, seed=s)
                    ok, n, replans = ok + (r.outcome == "success"), n + 1, replans + r.replans
            counts[name] = (ok, n)
            row[f"{name}_C{var}"] = {
                "success_rate": round(ok / n, 3),
                "trials": n,
                "replans": replans,
                "wall_seconds": round(time.perf_counter() - t, 1),
            }
            print(f"online row C={var} {name}: {ok}/{n}", file=sys.stderr, flush=True)
        row[f"p_online_vs_one_shot_C{var}"] = fisher(counts["arplace_online"], counts["arplace_one_shot"])
        row[f"p_online_vs_fixed_online_C{var}"] = fisher(counts["arplace_online"], counts["fixed_online"])
    return row


if __name__ == "__main__":
    main()
