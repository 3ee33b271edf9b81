#!/usr/bin/env python3
"""Capability map benchmark: build speed, Drake IK speed-up, agreement, query speed, D_max.

Prints one JSON object. All ratios are against baselines measured in the same run:

* ``analytic_build_seconds``: the default map (5 cm, 200 points, 12 rolls) with the
  closed-form backend; the anchor is the published PR2 map (5 cm in 25 min).
* ``drake_frames_per_s`` against ``cold_frames_per_s``: the drake backend (reach rejection,
  warm starts grown from seeds, one process per core) on runs of voxels drawn at random
  from the default map's cube, against a plain loop of one cold-started
  ``InverseKinematics`` per frame on a random subsample of the same frames.
* ``backend_agreement``: drake bits against closed-form bits on those frames.
* ``oracle_agreement``: the pose query against Drake IK with 30 random starts on random
  workspace poses (``--oracle-samples``); ``exact_agreement``: against closed-form IK on
  200,000 poses.
* ``queries_per_s``: interpolated pose queries on 1,000,000 poses (after a warm-up).
* ``grasp_set_pose_queries_per_s``: the grasp-set query of a task (``--task``, default the
  bottle's 8 side grasps, 16 poses; ``goals.reachability_scores``: each grasp and its own
  pre-grasp from every base position of a 2.4 m grid at 2.5 cm, facing the object), counted as
  pose queries (positions x poses x 2), and ``grasp_set_vs_pose_queries`` its ratio to
  ``queries_per_s`` measured in the same run. ``--queries-only`` measures these two alone, on
  the default map built or read from the cache.

With ``--robot models/robots/NAME.yaml`` it measures that robot's first arm (``--arm``) with the
numeric backend instead (:func:`robot_bench`):

* ``numeric_build_seconds``: the arm's whole 5 cm / 200 points / 12 rolls map, built here with
  one process per core (``--reuse-map PATH`` reads one built before with the same config and
  reports its recorded build time, ``numeric_build_measured_here: false``);
* ``self_collision``: whether the map and the oracle reject solutions in self-collision (the
  robot's ``self_collision``, or ``--self-collision on|off``);
* ``turn_symmetry``: whether the build solved one slab of voxels and filled the rest by turning
  (an arm that turns its base; ``--turn-symmetry off`` solves every voxel);
* ``numeric_frames_per_s`` against ``drake_frames_per_s`` on the same frames (runs of voxels
  drawn at random among those in reach), their ratio ``numeric_speedup_vs_drake`` and the
  two backends' ``numeric_drake_agreement`` (both without self-collision, which the drake
  backend does not check);
* ``oracle_agreement``: the pose query against Drake IK with 30 random starts on random
  workspace poses in the ball of the arm's sampled reach; ``self_frames_agreement`` the
  stored bits of random frames of the map itself against the same oracle;
  ``false_positive_rate`` the share of the oracle's unreachable poses (both sets) the map
  calls reachable;
* ``powercube_numeric_vs_closed_form``: on the PowerCube arm, numeric bits against the
  closed form's on runs of voxels in reach.

Usage: python scripts/bench_capability_map.py [--quick] [--drake-map]
       python scripts/bench_capability_map.py --robot models/robots/ridgeback_panda.yaml [--reuse-map PATH]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller samples (for a smoke run)")
    ap.add_argument(
        "--drake-map",
        action="store_true",
        help="build the 10 cm / 50 points / 8 rolls map with the drake backend for real "
        "(about 10 minutes) instead of estimating its time",
    )
    ap.add_argument("--oracle-samples", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robot", help="a robot description: measure its arm with the numeric backend")
    ap.add_argument("--arm", default="", help="the robot's arm (default: its first)")
    ap.add_argument("--reuse-map", help="a map of the same config built before (its build time is reported)")
    ap.add_argument(
        "--self-collision", choices=["on", "off"], help="override the robot's self_collision (the map and the oracle)"
    )
    ap.add_argument("--turn-symmetry", choices=["on", "off"], help="override turn_symmetry (a turning arm's map)")
    ap.add_argument("--task", default="bottle_counter", help="the task whose grasp set is queried")
    ap.add_argument("--queries-only", action="store_true", help="only the query speeds, on the cached default map")
    args = ap.parse_args()
    if args.robot:
        json.dump(robot_bench(args), sys.stdout, sort_keys=True)
        print()
        return

    import logging

    logging.getLogger("drake").setLevel(logging.WARNING)
    from arplace_drake import capability_map as cm
    from arplace_drake import kinematics as K

    out: dict = {}
    rng = np.random.default_rng(args.seed)
    if args.queries_only:
        from arplace_drake.cache import default_cache_dir

        cmap = cm.build_or_load(None, cm.CapabilityMapConfig(), cache_dir=default_cache_dir())
        out.update(query_speeds(cmap, args.task, rng))
        json.dump(out, sys.stdout, sort_keys=True)
        print()
        return

    # 1. The default map with the analytic backend.
    config = cm.CapabilityMapConfig()
    t = time.perf_counter()
    cmap = cm.build(config)
    out["analytic_build_seconds"] = round(time.perf_counter() - t, 2)
    L = cmap._layout
    frames_total = L.n_voxels * config.n_points * config.n_rolls
    out["analytic_frames_per_s"] = round(frames_total / out["analytic_build_seconds"])
    out["pr2_anchor_seconds_5cm"] = 25 * 60
    out["analytic_vs_pr2_anchor"] = round(25 * 60 / out["analytic_build_seconds"], 1)
    info = cmap.info()
    out["d_max"] = info["d_max"]
    out["d_max_region_centre_A"] = info["d_max_region_centre"]
    out["d_mean_reachable"] = round(info["d_mean_reachable"], 1)

    # 2. Drake backend against the cold loop, on the same frames.
    dconfig = dataclasses.replace(config, backend="drake")
    n = L.n_side
    # Many short runs, so that two workers stay busy to the end, as in a real build (which
    # has n_side^2 runs); a handful of long runs of very unequal cost would leave one idle.
    run = 3
    n_runs = 4 if args.quick else 24
    chunks = []
    for _ in range(n_runs):
        i, j, k = rng.integers(0, n, 2).tolist() + [int(rng.integers(0, n - run))]
        chunks.append(np.array([(i * n + j) * n + k + d for d in range(run)]))
    results: dict = {}
    pool = cm.worker_pool(0, dconfig)  # workers start and build their IK before the clock
    t = time.perf_counter()
    cm.run_jobs(cm.drake_chunk, cm.drake_jobs(dconfig, chunks, range(len(chunks))), results.__setitem__, 0, pool)
    drake_seconds = time.perf_counter() - t
    pool.shutdown()
    drake_bits = np.concatenate([results[i] for i in range(len(chunks))])
    analytic_bits = cmap._bits()[np.concatenate(chunks)]
    n_frames = drake_bits.size
    X_all = L.frames(np.concatenate(chunks)).reshape(-1, 4, 4)
    ik = cm.DrakeIk(dconfig)
    in_reach = np.linalg.norm(X_all[:, :3, 3], axis=1) <= ik.reach_bound + 1e-9
    out["drake_sample_frames"] = int(n_frames)
    out["drake_sample_in_reach_share"] = round(float(in_reach.mean()), 3)
    out["map_in_reach_share"] = round(
        float(np.mean(np.linalg.norm(L.centres()[:, None] + L.radius * L.normals[None], axis=-1) <= ik.reach_bound)), 3
    )
    out["drake_frames_per_s"] = round(n_frames / drake_seconds, 1)
    out["drake_in_reach_frames_per_s"] = round(in_reach.sum() / drake_seconds, 1)
    out["backend_agreement"] = round(float(np.mean(drake_bits == analytic_bits)), 4)
    out["backend_confusion"] = {
        "tp": int(np.sum(drake_bits & analytic_bits)),
        "tn": int(np.sum(~drake_bits & ~analytic_bits)),
        "fp": int(np.sum(drake_bits & ~analytic_bits)),
        "fn": int(np.sum(~drake_bits & analytic_bits)),
    }
    m_cold = 150 if args.quick else 400

    def cold_rate(frames):
        t = time.perf_counter()
        for x in frames:
            ik.solve_cold(x)
        return round(len(frames) / (time.perf_counter() - t), 1)

    out["cold_frames_per_s"] = cold_rate(X_all[rng.choice(len(X_all), m_cold, replace=False)])
    reach_idx = np.flatnonzero(in_reach)
    out["cold_in_reach_frames_per_s"] = cold_rate(
        X_all[rng.choice(reach_idx, min(m_cold, len(reach_idx)), replace=False)]
    )
    out["drake_speedup"] = round(out["drake_frames_per_s"] / out["cold_frames_per_s"], 2)
    out["drake_speedup_in_reach"] = round(out["drake_in_reach_frames_per_s"] / out["cold_in_reach_frames_per_s"], 2)

    # The drake backend on a 10 cm / 50 points / 8 rolls map.
    small = dataclasses.replace(dconfig, voxel_size=0.1, n_points=50, n_rolls=8)
    if args.drake_map:
        t = time.perf_counter()
        m = cm.build(small, quiet=False)
        out["drake_map_10cm_seconds"] = round(time.perf_counter() - t, 1)
        out["drake_map_10cm_measured"] = True
        ref = cm.build(dataclasses.replace(small, backend="analytic"))
        out["drake_map_10cm_agreement"] = round(float(np.mean(m._bits() == ref._bits())), 4)
    else:
        Ls = cm.Layout(small, cm.resolve_extent(small, ik.reach_bound))
        in_reach_frames = small.n_rolls * int(
            np.sum(np.linalg.norm(Ls.centres()[:, None] + Ls.radius * Ls.normals[None], axis=-1) <= ik.reach_bound)
        )
        out["drake_map_10cm_seconds"] = round(in_reach_frames / out["drake_in_reach_frames_per_s"], 1)
        out["drake_map_10cm_measured"] = False

    # 3. Oracle agreement of the queries.
    val = cm.compare_with_ik_oracle(cmap, n_samples=200 if args.quick else args.oracle_samples, seed=args.seed)
    out["oracle_agreement"] = round(val["pose"]["agreement"], 4)
    out["oracle_confusion"] = {k: val["pose"][k] for k in ("tp", "tn", "fp", "fn")}
    out["oracle_position_agreement"] = round(val["position"]["agreement"], 4)
    out["oracle_samples"] = val["n_samples"]
    X = cm.random_workspace_poses(200_000, K.POWERCUBE_ARM.reach, rng)
    exact = K.inverse_kinematics(X)[1].any(axis=1)
    out["exact_agreement"] = round(float(np.mean(cmap.is_reachable(X) == exact)), 4)
    out["exact_agreement_nearest_frame"] = round(float(np.mean(cmap.is_reachable(X, interpolate=False) == exact)), 4)

    # 4. Query speed.
    out.update(query_speeds(cmap, args.task, rng))
    json.dump(out, sys.stdout, sort_keys=True)
    print()


def query_speeds(cmap, task_name: str, rng) -> dict:
    """Pose and position queries per second on random poses, and a task's grasp-set query (poses/s)."""
    from arplace_drake import capability_map as cm
    from arplace_drake import goals
    from arplace_drake import kinematics as K
    from arplace_drake.config import TablePose
    from arplace_drake.grid import Grid2D
    from arplace_drake.robot import load_robot
    from arplace_drake.task import load_task

    out = {}
    X = cm.random_workspace_poses(1_000_000, K.POWERCUBE_ARM.reach, rng)
    cmap.is_reachable(X[:1000])
    t = time.perf_counter()
    cmap.is_reachable(X)
    out["queries_per_s"] = round(1_000_000 / (time.perf_counter() - t))
    t = time.perf_counter()
    cmap.is_position_reachable(X[:, :3, 3])
    out["position_queries_per_s"] = round(1_000_000 / (time.perf_counter() - t))
    task, robot = load_task(task_name), load_robot("b21")
    X_WO = task.X_WO(TablePose(), task.description.object_at)
    xy = Grid2D.covering(X_WO[:2, 3] - 1.2, X_WO[:2, 3] + 1.2, 0.025).centres().reshape(-1, 2)
    args = (cmap, robot.arm(robot.default_arm()).X_BA, task.X_OT, X_WO, xy)
    kw = dict(standoff=task.standoffs, grasp_numbers=task.grasp_numbers)
    goals.reachability_scores(*args, **kw)  # warm-up
    t = time.perf_counter()
    score, feasible = goals.reachability_scores(*args, **kw)
    seconds = time.perf_counter() - t
    out["grasp_set_task"], out["grasp_set_poses"], out["grasp_set_positions"] = task.name, len(task.X_OT), len(xy)
    out["grasp_set_feasible_positions"] = feasible
    out["grasp_set_pose_queries_per_s"] = round(2 * len(xy) * len(task.X_OT) / seconds)
    out["grasp_set_vs_pose_queries"] = round(out["grasp_set_pose_queries_per_s"] / out["queries_per_s"], 2)
    return out


def _voxel_runs(layout, live: np.ndarray, n_runs: int, run: int, rng) -> list:
    """n_runs runs of ``run`` adjacent voxels along z, each starting at a voxel in reach."""
    n = layout.n_side
    starts = rng.choice(np.flatnonzero(live), 10 * n_runs)
    out = []
    for s in starts:
        i, j, k = np.unravel_index(int(s), (n, n, n))
        if k + run <= n:
            out.append(np.array([(i * n + j) * n + k + d for d in range(run)]))
        if len(out) == n_runs:
            break
    return out


def robot_bench(args) -> dict:
    """The --robot measurements (see the module docstring)."""
    import logging
    import tempfile

    logging.getLogger("drake").setLevel(logging.WARNING)
    from arplace_drake import capability_map as cm
    from arplace_drake.capability_map import numeric as nm
    from arplace_drake.robot import load_robot

    rng = np.random.default_rng(args.seed)
    robot = load_robot(args.robot)
    arm = robot.default_arm(args.arm)
    config = cm.config_for_arm(robot, arm)
    if args.self_collision:
        config = dataclasses.replace(config, self_collision=args.self_collision == "on")
    if args.turn_symmetry:
        config = dataclasses.replace(config, turn_symmetry=args.turn_symmetry == "on")
    out: dict = {
        "self_collision": config.self_collision,
        # A turning arm's map: one slab of voxels solved, the rest filled by turning (symmetry.py).
        "turn_symmetry": config.turns_symmetric,
        "robot": robot.name,
        "arm": arm,
        "backend": config.backend,
        "map": {"voxel_size": config.voxel_size, "n_points": config.n_points, "n_rolls": config.n_rolls},
    }
    if config.backend != "numeric":
        raise SystemExit(f"{robot.name}'s arm {arm} has a closed form; run without --robot for it")

    # 1. The whole map.
    if args.reuse_map:
        cmap = cm.CapabilityMap.load(args.reuse_map)
        if cmap.hash != cm.map_hash(config):
            raise SystemExit(f"{args.reuse_map} is not the map of this arm and config")
        out["numeric_build_seconds"] = round(cmap.build_seconds, 1)
        out["numeric_build_measured_here"] = False
    else:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            cmap = cm.build(config, workdir=pathlib.Path(tmp) / "work", quiet=True)
            out["numeric_build_seconds"] = round(time.perf_counter() - t, 1)
        out["numeric_build_measured_here"] = True
    info = cmap.info()
    out.update(
        voxels=info["voxels"],
        voxels_reachable=info["voxels_reachable"],
        d_max=info["d_max"],
        d_mean_reachable=round(info["d_mean_reachable"], 1),
    )
    ik = nm.numeric_ik(config)
    out["reach_sampled"] = round(nm.reach_of_samples(ik), 3)
    out["reach_link_lengths"] = round(cm.DrakeIk(dataclasses.replace(config, backend="drake")).reach_bound, 3)
    L = cmap._layout
    live = nm.in_reach(L, ik, np.arange(L.n_voxels), config.numeric_margin)
    out["voxels_in_sampled_reach"] = int(live.sum())

    # 2. Numeric against drake, same frames.
    runs = _voxel_runs(L, live, 4 if args.quick else 12, 2, rng)
    # The drake backend does not check self-collision: both IKs without it, for the same question.
    cfg = dataclasses.asdict(dataclasses.replace(config, self_collision=False))
    numeric: dict = {}
    t = time.perf_counter()
    cm.run_jobs(nm.numeric_chunk, {i: (cfg, L.extent, r) for i, r in enumerate(runs)}, numeric.__setitem__, 0)
    numeric_seconds = time.perf_counter() - t
    # The drake backend on the same cube (its own would come from the link lengths), so the same voxels.
    dconfig = dataclasses.replace(config, backend="drake", extent=L.extent, self_collision=False)
    pool = cm.worker_pool(0, dconfig)
    drake: dict = {}
    t = time.perf_counter()
    cm.run_jobs(cm.drake_chunk, cm.drake_jobs(dconfig, runs, range(len(runs))), drake.__setitem__, 0, pool)
    drake_seconds = time.perf_counter() - t
    pool.shutdown()
    a = np.concatenate([numeric[i] for i in range(len(runs))])
    b = np.concatenate([drake[i] for i in range(len(runs))])
    out["speed_sample_frames"] = int(a.size)
    out["numeric_frames_per_s"] = round(a.size / numeric_seconds)
    out["drake_frames_per_s"] = round(b.size / drake_seconds, 1)
    out["numeric_speedup_vs_drake"] = round(out["numeric_frames_per_s"] / out["drake_frames_per_s"], 1)
    out["numeric_drake_agreement"] = round(float(np.mean(a == b)), 4)
    out["numeric_drake_confusion"] = {
        "tp": int(np.sum(a & b)),
        "tn": int(np.sum(~a & ~b)),
        "fp": int(np.sum(a & ~b)),
        "fn": int(np.sum(~a & b)),
    }

    # 3. The oracle: random workspace poses, and the map's own frames.
    n_oracle = 200 if args.quick else args.oracle_samples
    val = cm.compare_with_ik_oracle(
        cmap, n_samples=n_oracle, seed=args.seed, radius=nm.reach_of_samples(ik) + config.numeric_margin
    )
    out["oracle_agreement"] = round(val["pose"]["agreement"], 4)
    out["oracle_confusion"] = {k: val["pose"][k] for k in ("tp", "tn", "fp", "fn")}
    out["oracle_position_agreement"] = round(val["position"]["agreement"], 4)
    out["oracle_samples"] = val["n_samples"]
    bits = cmap._bits()
    vox = rng.choice(np.flatnonzero(bits.any(axis=(1, 2))), n_oracle // 2)
    frames = L.frames(vox)  # (V, P, K, 4, 4)
    j, k = rng.integers(0, config.n_points, len(vox)), rng.integers(0, config.n_rolls, len(vox))
    own = cm.compare_with_ik_oracle(
        cmap, poses=frames[np.arange(len(vox)), j, k], seed=args.seed + 1, interpolate=False
    )
    out["self_frames_agreement"] = round(own["pose"]["agreement"], 4)
    out["self_frames_confusion"] = {k2: own["pose"][k2] for k2 in ("tp", "tn", "fp", "fn")}
    fp = val["pose"]["fp"] + own["pose"]["fp"]
    negatives = fp + val["pose"]["tn"] + own["pose"]["tn"]
    out["false_positive_rate"] = round(fp / max(negatives, 1), 4)
    out["false_positives"] = fp

    # 4. The PowerCube arm: numeric against the closed form.
    pc = dataclasses.replace(cm.CapabilityMapConfig(), backend="numeric", arm_joints=[])
    ref = cm.build(cm.CapabilityMapConfig())
    Lp = ref._layout
    pc_live = nm.in_reach(Lp, nm.numeric_ik(pc), np.arange(Lp.n_voxels), pc.numeric_margin)
    pruns = _voxel_runs(Lp, pc_live, 6 if args.quick else 40, 3, rng)
    got: dict = {}
    cm.run_jobs(
        nm.numeric_chunk, {i: (dataclasses.asdict(pc), Lp.extent, r) for i, r in enumerate(pruns)}, got.__setitem__, 0
    )
    mine = np.concatenate([got[i] for i in range(len(pruns))])
    truth = ref._bits()[np.concatenate(pruns)]
    out["powercube_frames"] = int(mine.size)
    out["powercube_numeric_vs_closed_form"] = round(float(np.mean(mine == truth)), 4)
    out["powercube_confusion"] = {
        "tp": int(np.sum(mine & truth)),
        "tn": int(np.sum(~mine & ~truth)),
        "fp": int(np.sum(mine & ~truth)),
        "fn": int(np.sum(~mine & truth)),
    }
    return out


if __name__ == "__main__":
    main()
