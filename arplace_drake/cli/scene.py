"""``arplace scene``: draw a scenario in Meshcat and save it as static HTML."""

from __future__ import annotations

import pathlib

from arplace_drake.cli.common import (
    CliError,
    HelpFormatter,
    add_cov_arg,
    add_meshcat_host,
    add_pdm_arg,
    add_robot_arg,
    add_scenario_arg,
    add_task_arg,
    load_robot_arg,
    pdm_of,
    scenario_of,
)


def add_parser(sub) -> None:
    """Adds the ``scene`` command."""
    p = sub.add_parser(
        "scene",
        help="draw a scenario in Meshcat and save it as static HTML",
        epilog="examples:\n  arplace scene                                   the built-in kitchen "
        "scene and the B21\n  arplace scene --scenario my.yaml --robot ridgeback_panda "
        "--html out/rp_scene.html",
        formatter_class=HelpFormatter,
    )
    add_scenario_arg(p)
    add_task_arg(p)
    add_robot_arg(p)
    p.add_argument("--html", type=pathlib.Path, default=pathlib.Path("out/scene.html"), help="the HTML file written")
    add_pdm_arg(p, "the ARPLACE model whose map of the scenario's cup (and its goal) is drawn on the floor")
    add_cov_arg(p)
    p.add_argument("--no-map", action="store_true", help="draw the scene alone, without the ARPLACE map and goal")
    add_meshcat_host(p)
    p.set_defaults(func=_scene)


def _scene(args) -> int:
    import sys

    import numpy as np

    from arplace_drake.files import check_output_file
    from arplace_drake.goals import arplace_goal
    from arplace_drake.probability_map import probability_map
    from arplace_drake.task import load_task
    from arplace_drake.viz.meshcat import RecordSceneHtml

    robot = load_robot_arg(args)
    scenario = scenario_of(args, robot)
    check_output_file(args.html, "--html page")
    grid = None
    if not args.no_map:
        try:
            model = pdm_of(args, robot, task=load_task(scenario.task))
        except CliError as e:  # no --pdm, no out/pdm.npz, no shipped model
            print(f"arplace scene: no map drawn: {e}", file=sys.stderr)
        else:
            grid = probability_map(
                model, (scenario.cup.x, scenario.cup.y), np.diag([args.cov, args.cov]), table=scenario.table
            )
    goal = arplace_goal(grid) if grid is not None else None
    RecordSceneHtml(
        scenario,
        robot,
        args.html,
        probability_map=grid,
        goal=goal,
        host=args.meshcat_host,
        notes=f"red ring: the ARPLACE goal for the scenario's cup (belief variance {args.cov:g} m^2)",
    )
    print(f"wrote {args.html}")
    return 0
