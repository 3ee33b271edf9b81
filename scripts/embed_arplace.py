#!/usr/bin/env python3
"""Embedding ARPLACE in your own Drake diagram.

A simulated head camera (``CupCamera``, its noise from a Drake ``RandomSource``) watches
the cup from the robot's start pose; ``CupLocalizer`` (a Kalman filter) turns its
observations into a belief; ``ArplaceSystem`` turns the belief into the probability map;
``ArplaceGoalSelector`` picks the base goal, ``FixedGoalSelector`` gives FIXED's for
comparison. In your diagram the camera and the true cup are your own systems: connect
anything with the same ports.

    true_cup ─┐                      ┌► cup_mean ──────┬► ArplaceSystem ─► ArplaceGoalSelector ─► base_goal
    camera ───┼► CupCamera ─► CupLocalizer             │     (probability_map)
    noise ────┘                      └► cup_covariance ┘
                                        cup_mean ────────► FixedGoalSelector ─► base_goal (FIXED)

The example simulates the diagram for ``--seconds``, prints the belief and both goals as
one JSON object, and can then run a trial from the ARPLACE goal (``--trial``) and draw the
map with the goal in Meshcat, saved as static HTML (``--html``).

Usage:
    python scripts/embed_arplace.py --pdm out/pdm.npz            # out/pdm.npz: from `arplace demo`
    python scripts/embed_arplace.py --pdm out/pdm.npz --cup 0.1 -0.2 --trial --html out/arplace.html
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="example:\n  python scripts/embed_arplace.py --pdm out/pdm.npz --trial")
    parser.add_argument("--pdm", type=pathlib.Path, default=pathlib.Path("out/pdm.npz"),
                        help="a fitted PDM (written by `arplace demo` or `arplace experiment table2`)")
    parser.add_argument("--cup", type=float, nargs=2, default=(0.0, -0.2), help="true cup (x, y) on the table top")
    parser.add_argument("--prior", type=float, nargs=3, default=(0.1, -0.1, 0.04),
                        help="the localiser's prior: mean x, mean y and variance (m^2)")
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated time of watching the cup")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--trial", action="store_true", help="run a trial from the ARPLACE goal")
    parser.add_argument("--html", type=pathlib.Path, help="save the map and goal drawn in Meshcat to this file")
    parser.add_argument("--meshcat-host", default="localhost",
                        help="interface the Meshcat server listens on (default: this machine only; '*' for all)")
    args = parser.parse_args(argv)

    from pydrake.common import RandomGenerator
    from pydrake.systems.analysis import Simulator

    from arplace_drake.config import TablePose
    from arplace_drake.errors import ArplaceError
    from arplace_drake.frames import point_in_world
    from arplace_drake.learning.pdm import PointDistributionModel
    from arplace_drake.robot import load_robot
    from arplace_drake.systems import MakeArplaceDemoDiagram
    from arplace_drake.trials import TrialRunner, TrialSpec

    start = TrialSpec().start
    try:
        pdm = PointDistributionModel.load(args.pdm)
        camera_position = point_in_world(start, load_robot().camera_in_base)
        diagram, systems = MakeArplaceDemoDiagram(pdm, true_cup=args.cup, camera_position=camera_position,
                                         prior_mean=args.prior[:2], prior_cov=np.eye(2) * args.prior[2], seed=args.seed)
        simulator = Simulator(diagram)
        noise = systems["noise"]
        noise.SetRandomContext(noise.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                               RandomGenerator(args.seed))
        simulator.AdvanceTo(args.seconds)
        ctx = simulator.get_context()
        mean = diagram.GetOutputPort("cup_mean").Eval(ctx)
        cov = diagram.GetOutputPort("cup_covariance").Eval(ctx).reshape(2, 2)
        grid = diagram.GetOutputPort("probability_map").Eval(ctx)
        goal = diagram.GetOutputPort("base_goal").Eval(ctx)
        fixed = diagram.GetOutputPort("fixed_base_goal").Eval(ctx)
        out = {"cup_true": list(args.cup), "cup_mean": mean.round(4).tolist(), "cup_covariance": cov.round(6).tolist(),
               "arplace_goal": goal.round(4).tolist(), "arplace_probability": float(grid.value_at(goal[None])[0]),
               "fixed_goal": fixed.round(4).tolist(), "fixed_probability": float(grid.value_at(fixed[None])[0])}
        if args.trial:
            spec = TrialSpec(cup_mean=mean.tolist(), cup_cov=cov.reshape(4).tolist(), cup_true=list(args.cup),
                             base_goal=goal.tolist(), table=TablePose(), seed=args.seed)
            result = TrialRunner().run(spec)
            out["trial"] = {"outcome": result.outcome.value, "detail": result.detail}
        if args.html:
            from arplace_drake.config import CupOnTable, Scenario
            from arplace_drake.scene import MakeSceneDiagram
            from arplace_drake.viz.meshcat import AddProbabilityMapToMeshcat, MakeMeshcat
            meshcat = MakeMeshcat(args.meshcat_host)
            scene, _ = MakeSceneDiagram(Scenario(cup=CupOnTable(*args.cup)), meshcat=meshcat)
            scene.ForcedPublish(scene.CreateDefaultContext())
            AddProbabilityMapToMeshcat(meshcat, grid, goal=goal)
            args.html.parent.mkdir(parents=True, exist_ok=True)
            args.html.write_text(meshcat.StaticHtml())
            out["html"] = str(args.html)
    except ArplaceError as e:
        print(f"embed_arplace: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(out, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
