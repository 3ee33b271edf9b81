"""Where a numeric capability map's build spends its time: cProfile on a sample of its voxel rows.

Prints one JSON object: the rows sampled, the seconds and CPU-seconds they took, the estimated
single-core time of the whole map's solves (a turning arm's: its slab's, without the fill), and
each stage's share (the batched solves, Drake's settling, the sample lookups, self-collision
checks). One process, numba on one thread, after a warm-up row (so that numba's compilation is
not counted).

    python scripts/profile_numeric_map.py --robot robots/gen3/robot.yaml --rows 10
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time

import numba
import numpy as np

# The stages, by the functions whose own time (tottime) they are.
STAGES = {
    "batched_solves": ("solver.py", "solve_batch"),
    "drake_settling": ("~", "<built-in method pydrake.solvers.Solve>"),
    "sample_lookups": ("solver.py", "nearest_samples"),
    "self_collision": ("~", "<built-in method pydrake.geometry.HasCollisions>"),
}


def main() -> None:
    from arplace_drake.capability_map import Layout, arm_reach, config_for_arm, resolve_extent
    from arplace_drake.capability_map.numeric import in_reach, numeric_bits, numeric_ik
    from arplace_drake.capability_map.symmetry import slab_chunks
    from arplace_drake.robot import load_robot

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", required=True, help="a robot description (an arm with numeric IK)")
    ap.add_argument("--arm", default="", help="the arm (default: the robot's first)")
    ap.add_argument("--rows", type=int, default=10, help="voxel rows to profile, drawn at random among those in reach")
    ap.add_argument("--self-collision", choices=("on", "off"), help="override the robot's self_collision")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    numba.set_num_threads(1)
    robot = load_robot(args.robot)
    fields = {} if args.self_collision is None else {"self_collision": args.self_collision == "on"}
    config = config_for_arm(robot, args.arm, **fields)
    layout = Layout(config, resolve_extent(config, arm_reach(config)))
    ik = numeric_ik(config)
    n = layout.n_side
    # The rows a build solves: a turning arm's slab (the rest is filled by turning, not profiled here).
    rows = (
        slab_chunks(layout, n)
        if config.turns_symmetric
        else [np.arange(s, s + n) for s in range(0, layout.n_voxels, n)]
    )
    weight = np.array([in_reach(layout, ik, r, config.numeric_margin).sum() for r in rows])
    live = np.flatnonzero(weight)
    pick = sorted(np.random.default_rng(args.seed).choice(live, min(args.rows, len(live)), replace=False))
    numeric_bits(config, layout, rows[live[len(live) // 2]])  # warm-up: numba, Drake's IK
    profile = cProfile.Profile()
    t, c = time.perf_counter(), time.process_time()
    profile.enable()
    for i in pick:
        numeric_bits(config, layout, rows[i])
    profile.disable()
    seconds, cpu = time.perf_counter() - t, time.process_time() - c
    stats = pstats.Stats(profile).stats
    share = {}
    for stage, (file, name) in STAGES.items():
        own = sum(v[2] for (f, _, fn), v in stats.items() if fn == name and (file == "~" or f.endswith(file)))
        share[stage] = round(own / seconds, 3)
    print(
        json.dumps(
            {
                "robot": robot.name,
                "self_collision": config.self_collision,
                "rows": len(pick),
                "voxels_in_reach_profiled": int(weight[pick].sum()),
                "seconds": round(seconds, 1),
                "cpu_seconds": round(cpu, 1),
                "seconds_per_voxel_in_reach": round(seconds / weight[pick].sum(), 4),
                "whole_map_single_core_seconds_estimate": round(seconds / weight[pick].sum() * weight.sum()),
                "share": share,
            },
            sort_keys=True,
        )
    )


if __name__ == "__main__":
    main()
