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

``--robot models/robots/NAME.yaml`` measures another robot (its first arm): the throughput
specs are uniform in its exploration rectangle, the agreement specs in the inner part of it
(:func:`regions`: a rule on the rectangle, set before any trial).

``--task NAME|FILE`` measures the throughput of a task's trials (around its ``object_at``) and,
in the same run, of the same task with its grasp set cut to its first grasp (a copy of the
task file with one yaw per family and no single poses):
``kinematic_trials_per_s_2_workers_first_grasp`` and ``grasp_set_cost`` (how many times slower
a trial of the whole set is). The agreement sets are the cup's and are left out.

Usage: python scripts/bench_trials.py [--quick] [--robot models/robots/NAME.yaml] [--task NAME]
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import sys
import time

import numpy as np


def regions(robot) -> dict:
    """Base offsets from the cup (dx range, dy range) of the three spec sets, by robot.

    The B21 keeps the ranges its README numbers were measured with; another robot gets its
    exploration rectangle for throughput, and for the agreement sets its inner part: 40 % of
    the rectangle's half width either side, and in depth from 5 to 50 cm (natural) or 20 to
    40 cm (wrong belief) behind the rectangle's near edge.
    """
    if robot.is_default:
        return {
            "throughput": ((-0.6, 0.6), (-1.0, -0.2)),
            "natural": ((-0.35, 0.35), (-0.75, -0.45)),
            "wrong": ((-0.25, 0.3), (-0.7, -0.5)),
        }
    (x0, y0), (x1, y1) = robot.exploration_box()
    w = 0.4 * (x1 - x0) / 2
    return {
        "throughput": ((x0, x1), (y0, y1)),
        "natural": ((-w, w), (y1 - 0.5, y1 - 0.05)),
        "wrong": ((-0.75 * w, 0.75 * w), (y1 - 0.4, y1 - 0.2)),
    }


def default_specs(n, rng, robot, cup=(0.0, -0.2), cov=0.0, task: str = ""):
    from arplace_drake.trials import specs_around

    (x0, x1), (y0, y1) = regions(robot)["throughput"]
    draws = [(rng.uniform(x0, x1), rng.uniform(y0, y1), int(rng.integers(1 << 30))) for _ in range(n)]
    return specs_around(
        cup,
        [d[:2] for d in draws],
        [d[2] for d in draws],
        cov=cov,
        arm=robot.default_arm(),
        robot=robot.spec_robot,
        task=task,
    )


def first_grasp_copy(task, folder):
    """A copy of a task's file and models in ``folder`` whose grasp set is its first grasp only."""
    import pathlib
    import shutil

    import yaml

    from arplace_drake.task import load_task

    src = pathlib.Path(task.description.source)
    for path in task.files:
        if path.is_relative_to(src.parent):
            target = pathlib.Path(folder) / path.relative_to(src.parent)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(path, target)
    data = yaml.safe_load(src.read_text())
    families = data.get("grasps", [{}])
    if families:
        first = dict(families[0])
        lo = first.get("yaw_range", [90, 90])[0]
        data["grasps"] = [{**first, "count": 1, "yaw_range": [lo, lo]}]
        data["grasp_poses"] = []
    else:
        data["grasp_poses"] = data["grasp_poses"][:1]
    copy = pathlib.Path(folder) / src.name
    copy.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_task(copy)


def task_throughput(robot, task_name: str, n: int, seed: int) -> dict:
    """Trials per second of a task's whole grasp set and of its first grasp alone, 2 workers each."""
    import tempfile

    from arplace_drake.task import load_task
    from arplace_drake.trials import run_trials

    task = load_task(task_name)
    out = {"task": task.name, "grasp_poses": len(task.X_OT)}
    with tempfile.TemporaryDirectory() as folder:
        one = first_grasp_copy(task, folder)
        rates = {}
        for label, t in (("", task), ("_first_grasp", one)):
            specs = default_specs(n, np.random.default_rng(seed), robot, task.description.object_at, task=t.spec_name)
            t0 = time.perf_counter()
            results = run_trials(specs, workers=2)
            rates[label] = n / (time.perf_counter() - t0)
            out[f"kinematic_trials_per_s_2_workers{label}"] = round(rates[label], 1)
            out[f"outcomes{label}"] = dict(collections.Counter(r.outcome.value for r in results))
    out["grasp_set_cost"] = round(rates["_first_grasp"] / rates[""], 2)
    return out


def first_trial(robot: str) -> dict:
    """The first ``arplace trial`` of a robot in a fresh process, its map and compiled code in the cache.

    Run twice, each in a new process: the first may fill the cache (the capability map is not
    needed by a trial; numba's compiled kernels are), the second is what every later first trial
    costs. Wall and CPU-seconds of the second (the child's own user + system time).
    """
    import resource
    import subprocess

    cmd = [sys.executable, "-m", "arplace_drake.cli", "trial", "--robot", robot, "--goal", "0.0", "-0.9", "--json"]
    timings = []
    for _ in range(2):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        timings.append((time.perf_counter() - t0, cpu))
    return {
        "first_trial_seconds": round(timings[1][0], 2),
        "first_trial_cpu_seconds": round(timings[1][1], 2),
        "first_trial_cold_cache_seconds": round(timings[0][0], 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--agreement-trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", help="a robot description (default: the B21)")
    ap.add_argument("--task", help="a task's name or file: its throughput against its first grasp alone")
    args = ap.parse_args()
    import logging

    logging.getLogger("drake").setLevel(logging.WARNING)
    from arplace_drake.frames import X_WO as cup_in_world
    from arplace_drake.robot import load_robot
    from arplace_drake.trials import TrialRunner, TrialSpec, run_trials

    robot = load_robot(args.robot)
    arm, name = robot.default_arm(), robot.spec_robot
    area = regions(robot)
    rng = np.random.default_rng(args.seed)
    out: dict = {"robot": robot.name, "regions": area}
    if args.task:
        out.update(task_throughput(robot, args.task, 100 if args.quick else 400, args.seed))
        json.dump(out, sys.stdout, sort_keys=True)
        print()
        return
    out.update(first_trial(args.robot or "b21"))
    n = 100 if args.quick else 400
    specs = default_specs(n, rng, robot)
    t = time.perf_counter()
    serial = run_trials(specs, workers=1)
    out["kinematic_trials_per_s_1_worker"] = round(n / (time.perf_counter() - t), 1)
    t = time.perf_counter()
    pooled = run_trials(specs, workers=2)
    out["kinematic_trials_per_s_2_workers"] = round(n / (time.perf_counter() - t), 1)
    out["pool_equals_serial"] = all(a.same_outcome(b) for a, b in zip(serial, pooled))
    out["default_rectangle_outcomes"] = dict(collections.Counter(r.outcome.value for r in serial))

    runner = TrialRunner(robot=robot)

    def agreement(spec_list, prefix):
        pairs = []
        for s in spec_list:
            k = runner.run(s)
            p = runner.run(dataclasses.replace(s, judge="physics"))
            pairs.append((k.outcome.value, p.outcome.value, "judge_wall" in k.timings))
        judged = [(a, b) for a, b, j in pairs if j]
        out[f"{prefix}agreement"] = round(float(np.mean([a == b for a, b, _ in pairs])), 3)
        out[f"{prefix}agreement_on_judged"] = round(float(np.mean([a == b for a, b in judged])), 3) if judged else None
        out[f"{prefix}success_agreement_on_judged"] = (
            round(float(np.mean([(a == "success") == (b == "success") for a, b in judged])), 3) if judged else None
        )
        out[f"{prefix}trials"], out[f"{prefix}judged"] = len(pairs), len(judged)
        out[f"{prefix}confusion"] = {
            f"{a}|{b}": c for (a, b), c in sorted(collections.Counter((a, b) for a, b in judged).items())
        }

    m = 40 if args.quick else args.agreement_trials
    natural = []
    for i in range(m):
        cup = [(-0.2, -0.25), (0.0, -0.2), (0.2, -0.15)][i % 3]
        cov = [0.0, 0.0025, 0.01][(i // 3) % 3]
        o = cup_in_world(TrialSpec().table, cup)[:2, 3]
        (x0, x1), (y0, y1) = area["natural"]
        natural.append(
            TrialSpec(
                cup_mean=list(cup),
                cup_cov=[cov, 0, 0, cov],
                base_goal=[float(o[0] + rng.uniform(x0, x1)), float(o[1] + rng.uniform(y0, y1))],
                seed=int(rng.integers(1 << 30)),
                arm=arm,
                robot=name,
            )
        )
    agreement(natural, "kinematic_physics_")
    wrong = []
    for i in range(m // 2):
        off = rng.uniform(-0.04, 0.04, 2)
        o = cup_in_world(TrialSpec().table, (0.0, -0.2))[:2, 3]
        (x0, x1), (y0, y1) = area["wrong"]
        wrong.append(
            TrialSpec(
                cup_mean=[0.0, -0.2],
                cup_cov=[0.0] * 4,
                cup_true=[float(off[0]), float(-0.2 + off[1])],
                base_goal=[float(o[0] + rng.uniform(x0, x1)), float(o[1] + rng.uniform(y0, y1))],
                seed=int(rng.integers(1 << 30)),
                arm=arm,
                robot=name,
            )
        )
    agreement(wrong, "wrong_belief_")
    ph = runner.physics
    out["physics_realtime_factor"] = round(ph.sim_seconds / ph.wall_seconds, 2)
    out["physics_sim_seconds"] = round(ph.sim_seconds, 1)
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
