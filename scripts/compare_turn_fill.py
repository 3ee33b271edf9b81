#!/usr/bin/env python3
"""A turning arm's map filled by turning against the same map solved voxel by voxel.

Builds the robot's map (its first arm, which must turn its base) with ``turn_symmetry`` on, then
reads the solved reference: a build's chunk folder (``--solved-chunks DIR``, e.g. the
``<cache>/capmaps/<hash>.npz.partial`` folder of a ``--turn-symmetry off`` build, whole or
interrupted), or else builds that map here (every voxel: hours at 5 cm). Prints one JSON object:
the fill's build seconds (wall, CPU), and on every voxel off the slab that the reference holds,
``agreement``, ``fp``, ``fn``, ``recall`` and ``precision`` of the filled frames.

Usage: python scripts/compare_turn_fill.py --robot DIR/robot.yaml [--voxel-size 0.1 --points 50 --rolls 4]
       python scripts/compare_turn_fill.py --robot DIR/robot.yaml --solved-chunks CACHE/capmaps/HASH.npz.partial
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
import tempfile
import time


def main() -> None:
    from arplace_drake import capability_map as cm
    from arplace_drake.capability_map.chunks import ChunkStore
    from arplace_drake.capability_map.symmetry import slab
    from arplace_drake.experiments.common import cpu_seconds
    from arplace_drake.robot import load_robot

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", required=True)
    ap.add_argument("--voxel-size", type=float)
    ap.add_argument("--points", type=int)
    ap.add_argument("--rolls", type=int)
    ap.add_argument("--solved-chunks", help="the chunk folder of a build that solved every voxel")
    args = ap.parse_args()
    fields = {
        k: v for k, v in (("voxel_size", args.voxel_size), ("n_points", args.points), ("n_rolls", args.rolls)) if v
    }
    config = cm.config_for_arm(load_robot(args.robot), **fields, turn_symmetry=True)
    if not config.turns_symmetric:
        raise SystemExit(f"{args.robot}: its first arm does not turn its base (no turn_frame)")
    solved_config = dataclasses.replace(config, turn_symmetry=False)
    want = cm.map_hash(solved_config)
    if args.solved_chunks:
        # A chunk folder of another build would be emptied by ChunkStore: refuse it first.
        try:
            found = json.loads((pathlib.Path(args.solved_chunks) / "meta.json").read_text()).get("hash")
        except (OSError, ValueError, AttributeError):
            found = None
        if found != want:
            raise SystemExit(f"{args.solved_chunks}: not the chunk folder of this map solved everywhere ({want[:12]})")
    out: dict = {"map": fields or "the robot's", "hash": cm.map_hash(config)[:12]}
    with tempfile.TemporaryDirectory() as tmp:
        t, c = time.perf_counter(), cpu_seconds()
        filled = cm.build(config, workdir=f"{tmp}/filled", workers=2)
        out.update(
            fill_build_wall_seconds=round(time.perf_counter() - t, 1),
            fill_build_cpu_seconds=round(cpu_seconds() - c, 1),
        )
        L, bits = filled._layout, filled._bits()
        if args.solved_chunks:
            store = ChunkStore(args.solved_chunks, want)
            reference = store.load_all(L.n_voxels, config.n_points * config.n_rolls)
        else:
            reference = [(0, cm.build(solved_config, workdir=f"{tmp}/solved", workers=2)._bits())]
    off = ~slab(L)
    n = fp = fn = tp = agree = 0
    for first, solved in reference:
        keep = off[first : first + len(solved)]
        a, b = bits[first : first + len(solved)][keep], solved[keep]
        n, agree = n + a.size, agree + int((a == b).sum())
        fp, fn, tp = fp + int((a & ~b).sum()), fn + int((~a & b).sum()), tp + int((a & b).sum())
    out.update(
        frames_compared=n,
        agreement=round(agree / max(n, 1), 5),
        fp=fp,
        fn=fn,
        recall=round(tp / max(tp + fn, 1), 4),
        precision=round(tp / max(tp + fp, 1), 4),
        d_max=filled.info()["d_max"],
    )
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
