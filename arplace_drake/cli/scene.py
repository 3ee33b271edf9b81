"""``arplace scene``: draw a scenario in Meshcat and save it as static HTML."""

from __future__ import annotations

import pathlib

from arplace_drake.cli.common import HelpFormatter, add_meshcat_host, add_robot_arg, add_scenario_arg, load_robot_arg


def add_parser(sub) -> None:
    """Adds the ``scene`` command."""
    p = sub.add_parser("scene", help="draw a scenario in Meshcat and save it as static HTML",
                       epilog="examples:\n  arplace scene                                   the built-in kitchen "
                              "scene and the B21\n  arplace scene --scenario my.yaml --robot ridgeback_panda "
                              "--html out/rp_scene.html",
                       formatter_class=HelpFormatter)
    add_scenario_arg(p)
    add_robot_arg(p)
    p.add_argument("--html", type=pathlib.Path, default=pathlib.Path("out/scene.html"), help="the HTML file written")
    add_meshcat_host(p)
    p.set_defaults(func=_scene)


def _scene(args) -> int:
    from arplace_drake.config import load_scenario
    from arplace_drake.files import atomic_write_text
    from arplace_drake.scene import MakeSceneDiagram
    from arplace_drake.viz.meshcat import MakeMeshcat, SetSceneCamera, scene_focus

    robot = load_robot_arg(args)
    scenario = load_scenario(args.scenario, robot=robot)
    meshcat = MakeMeshcat(args.meshcat_host)
    diagram, _ = MakeSceneDiagram(scenario, robot=robot, meshcat=meshcat)
    ctx = diagram.CreateDefaultContext()
    diagram.ForcedPublish(ctx)
    start = scenario.robot_start
    SetSceneCamera(meshcat, scenario.table, scene_focus(scenario.table, (scenario.cup.x, scenario.cup.y),
                                                        (start.x, start.y)))
    atomic_write_text(args.html, meshcat.StaticHtml())
    print(f"wrote {args.html}")
    return 0
