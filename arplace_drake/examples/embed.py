"""Embedding ARPLACE in your own Drake diagram: a builder example to copy.

``AddArplaceChain(builder, scenario, model)`` adds a simulated head camera (``CupCamera``), the
Kalman localiser (``CupLocalizer``), the probability map (``ArplaceSystem``) and both goal
selectors to your builder, connected, with the table, the camera, the belief and FIXED's offset
from the scenario (:class:`arplace_drake.scenario.ArplaceScenario`); you connect the camera's
three inputs (the true cup, where the camera is, its noise) from your own systems and read the
goal from the selector (or give ``station=`` a :func:`~arplace_drake.systems.MakeArplaceStation`
and they are connected to it):

    true_cup ─┐                      ┌► cup_mean ──────┬► ArplaceSystem ─► ArplaceGoalSelector ─► goal_pose
    camera ───┼► CupCamera ─► CupLocalizer             │     (probability_map, valid)
    noise ────┘                      └► cup_covariance ┘
                                        cup_mean ────────► FixedGoalSelector ─► base_goal (FIXED)

The model is the one shipped for the robot (``arplace_drake.packages.shipped_model``) unless
``--pdm`` names your own (``arplace demo`` writes ``out/pdm.npz``). The example simulates the
diagram for ``--seconds`` and prints the belief, both goals and the map's values there as one
JSON object; ``--trial`` then runs a trial from the ARPLACE goal, and ``--html`` saves the map,
the goal and the scene as a static Meshcat page.

Usage:
    python -m arplace_drake.examples.embed
    python -m arplace_drake.examples.embed --cup 0.1 -0.2 --trial --html out/arplace.html
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np


def build(scenario, model, *, camera_position):
    """The diagram of the example: constant sources and a noise source feeding AddArplaceChain."""
    from pydrake.common import RandomDistribution
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, RandomSource

    from arplace_drake.systems import AddArplaceChain

    builder = DiagramBuilder()
    chain = AddArplaceChain(builder, scenario, model)
    true_cup = (scenario.cup.x, scenario.cup.y)
    cup = builder.AddNamedSystem("true_cup", ConstantVectorSource(np.asarray(true_cup, float)))
    camera = builder.AddNamedSystem("camera_position", ConstantVectorSource(np.asarray(camera_position, float)))
    noise = builder.AddNamedSystem("noise", RandomSource(RandomDistribution.kGaussian, 2, 0.1))
    builder.Connect(cup.get_output_port(), chain.camera.GetInputPort("true_cup"))
    builder.Connect(camera.get_output_port(), chain.camera.GetInputPort("camera_position"))
    builder.Connect(noise.get_output_port(), chain.camera.GetInputPort("noise"))
    return builder.Build(), chain, noise


def main(argv=None) -> int:
    """Runs the example (see the module docstring); returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m arplace_drake.examples.embed",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--scenario",
        type=pathlib.Path,
        default=None,
        help="a scenario YAML (its robot, table, camera; none given: the B21 at the origin table)",
    )
    parser.add_argument(
        "--pdm",
        type=pathlib.Path,
        default=None,
        help="an ARPLACE model (a PDM file); none given: the one shipped for the scenario's robot",
    )
    parser.add_argument("--cup", type=float, nargs=2, default=(0.0, -0.2), help="true cup (x, y) on the table top")
    parser.add_argument(
        "--prior",
        type=float,
        nargs=3,
        default=(0.1, -0.1, 0.04),
        help="the localiser's prior: mean x, mean y and variance (m^2)",
    )
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated time of watching the cup")
    parser.add_argument("--seed", type=int, default=0, help="seed of the camera noise and the map's draws")
    parser.add_argument("--trial", action="store_true", help="run a trial from the ARPLACE goal")
    parser.add_argument("--html", type=pathlib.Path, help="save the map and goal drawn in Meshcat to this file")
    parser.add_argument(
        "--meshcat-host", default="localhost", help="interface the Meshcat server listens on ('*' for every interface)"
    )
    args = parser.parse_args(argv)

    from pydrake.common import RandomGenerator
    from pydrake.systems.analysis import Simulator

    from arplace_drake.errors import ArplaceError
    from arplace_drake.frames import point_in_world
    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.packages import shipped_model
    from arplace_drake.scenario import load_scenario, scenario_robot
    from arplace_drake.trials import TrialRunner, TrialSpec

    try:
        scenario = (
            load_scenario(args.scenario).with_cup(args.cup).with_belief(args.prior[:2], np.eye(2) * args.prior[2])
        )
        scenario.arplace.random_seed = args.seed
        robot = scenario_robot(scenario)
        model = ArplaceModel.load(args.pdm or shipped_model(robot.name))
        s = scenario.robot_start
        start = [s.x, s.y, s.theta]
        diagram, chain, noise = build(scenario, model, camera_position=point_in_world(start, robot.camera_in_base))
        simulator = Simulator(diagram)
        noise.SetRandomContext(
            noise.GetMyMutableContextFromRoot(simulator.get_mutable_context()), RandomGenerator(args.seed)
        )
        simulator.AdvanceTo(args.seconds)
        root = simulator.get_context()
        loc, sel = chain.localizer.GetMyContextFromRoot(root), chain.arplace_goal.GetMyContextFromRoot(root)
        mean = chain.localizer.GetOutputPort("cup_mean").Eval(loc)
        cov = chain.localizer.GetOutputPort("cup_covariance").Eval(loc).reshape(2, 2)
        grid = chain.arplace.GetOutputPort("probability_map").Eval(chain.arplace.GetMyContextFromRoot(root))
        pose = chain.arplace_goal.GetOutputPort("goal_pose").Eval(sel)
        fixed = chain.fixed_goal.GetOutputPort("base_goal").Eval(chain.fixed_goal.GetMyContextFromRoot(root))
        goal = pose[:2]
        out = {
            "cup_true": list(args.cup),
            "cup_mean": mean.round(4).tolist(),
            "cup_covariance": cov.round(6).tolist(),
            "arplace_goal": goal.round(4).tolist(),
            "arplace_goal_pose": pose.round(4).tolist(),
            "arplace_probability": float(grid.value_at(goal[None])[0]),
            "goal_probability": float(chain.arplace_goal.GetOutputPort("goal_probability").Eval(sel)[0]),
            "fixed_goal": fixed.round(4).tolist(),
            "fixed_probability": float(grid.value_at(fixed[None])[0]),
        }
        if args.trial:
            spec = TrialSpec(
                cup_mean=mean.tolist(),
                cup_cov=cov.reshape(4).tolist(),
                cup_true=list(args.cup),
                base_goal=goal.tolist(),
                seed=args.seed,
                table=scenario.table,
                start=start,
                arm=robot.default_arm(scenario.arm),
                robot=robot.spec_robot,
            )
            result = TrialRunner(table=scenario.table, robot=robot, camera=scenario.camera).run(spec)
            out["trial"] = {"outcome": result.outcome.value, "detail": result.detail}
        if args.html:
            from arplace_drake.viz.meshcat import RecordSceneHtml

            RecordSceneHtml(
                scenario,
                robot,
                args.html,
                probability_map=grid,
                goal=goal,
                notes="red ring: the ARPLACE goal",
                host=args.meshcat_host,
            )
            out["html"] = str(args.html)
    except ArplaceError as e:
        print(f"arplace_drake.examples.embed: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(out, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
