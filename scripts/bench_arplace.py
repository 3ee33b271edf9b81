#!/usr/bin/env python3
"""ARPLACE map benchmark: the default map (128 Sobol draws, blurred) on a 2 x 2 m grid at 2.5 cm.

Prints one JSON object: ``arplace_ms`` (the whole map: draws, PDM boundaries, scanline
rasterisation, blur), ``reference_ms`` (the same with a per-sample, per-cell point-in-polygon
test), ``speedup`` and ``same_map`` (both give the same values in every cell);
``goal_regret``: for Table II's cups at C = 0.0025, 0.01 and 0.04 and 10 seeds each, the
largest shortfall of the chosen goal's value under a converged map (4000 pseudo-random draws,
the same blur) from that map's best value (``goal_regret_uncalibrated_map``: the same for the
paper's map, 100 pseudo-random draws, no blur). The PDM is fitted to 12 synthetic boundaries
(ellipses that widen towards the table edge), so the benchmark needs no trials.

Usage: python scripts/bench_arplace.py
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def synthetic_pdm():
    from arplace_drake.learning.pdm import PointDistributionModel
    from arplace_drake.table import training_tasks

    tasks = np.array(training_tasks())
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    bounds = []
    for x, y in tasks:
        depth = 0.1 + 0.5 * (-0.1 - y)  # wider for cups nearer the edge
        bounds.append(np.column_stack([-0.1 + 0.3 * np.cos(ang), -0.55 + depth * np.sin(ang)]))
    return PointDistributionModel().fit(bounds, tasks)


def goal_regret(pdm, config, seeds: int = 10) -> float:
    """The largest shortfall of the chosen goal under a converged map, over beliefs and seeds."""
    import dataclasses

    from arplace_drake.config import ArplaceConfig
    from arplace_drake.goals import arplace_goal
    from arplace_drake.grid import Grid2D
    from arplace_drake.probability_map import probability_map

    worst = 0.0
    for cup in ([-0.2, -0.25], [0.0, -0.2], [0.2, -0.15]):
        for var in (0.0025, 0.01, 0.04):
            cov = np.diag([var, var])
            conv = probability_map(
                pdm, cup, cov, ArplaceConfig(n_samples=4000, sampling="random", blur=0.025, random_seed=999)
            )
            conv = Grid2D(conv.origin, conv.cell_size, conv.share)
            for s in range(seeds):
                goal = arplace_goal(probability_map(pdm, cup, cov, dataclasses.replace(config, random_seed=s)))
                worst = max(worst, float(conv.values.max() - conv.value_at(goal[None])[0]))
    return worst


def main() -> None:
    import arplace_drake.probability_map as arp
    from arplace_drake.config import ArplaceConfig
    from arplace_drake.probability_map import probability_map, rasterise_polygons, rasterise_reference

    pdm = synthetic_pdm()
    cfg = ArplaceConfig(cell_size=0.025, lower=(-1.0, -1.5), upper=(1.0, 0.5))
    mean, cov = [0.0, -0.2], np.diag([0.01, 0.01])
    probability_map(pdm, mean, cov, cfg)  # warm-up

    def timed(n=30):
        t = time.perf_counter()
        for _ in range(n):
            grid = probability_map(pdm, mean, cov, cfg)
        return (time.perf_counter() - t) / n * 1e3, grid

    fast_ms, fast = timed()
    arp.rasterise_polygons = rasterise_reference
    try:
        ref_ms, ref = timed(5)
    finally:
        arp.rasterise_polygons = rasterise_polygons
    out = {
        "arplace_ms": round(fast_ms, 2),
        "reference_ms": round(ref_ms, 2),
        "speedup": round(ref_ms / fast_ms, 1),
        "same_map": bool(np.array_equal(fast.values, ref.values)),
        "grid_shape": list(fast.shape),
        "samples": cfg.n_samples,
        "sampling": cfg.sampling,
        "blur_m": cfg.blur,
        "max_probability": float(fast.values.max()),
        "goal_regret": round(goal_regret(pdm, cfg), 4),
        "goal_regret_uncalibrated_map": round(goal_regret(pdm, ArplaceConfig.uncalibrated()), 4),
    }
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
