"""``arplace robot import``: a robot folder from a URDF (and SRDF) as it ships."""

from __future__ import annotations

import argparse
import pathlib

from arplace_drake.cli.common import CliError, HelpFormatter

EPILOG = """examples:
  arplace robot import reachback.urdf --out robots/reachback      the SRDF beside it (reachback.srdf) is read
  arplace robot import gen3.urdf --srdf gen3.srdf --package kortex_description=/opt/ros/share/kortex_description \\
      --out robots/gen3
  arplace robot import arm.urdf --arm base_link:tool0 --camera-frame head_camera --out robots/mine
  arplace robot import ur5.urdf --hand robotiq_2f85.urdf --out robots/ur5   a hand in its own file
then: arplace demo --robot robots/gen3/robot.yaml --profile tiny
"""


def add_parser(sub) -> None:
    """Adds the ``robot`` command and its ``import`` subcommand."""
    r = sub.add_parser(
        "robot", help="robots: import a URDF/SRDF robot as it ships", epilog=EPILOG, formatter_class=HelpFormatter
    )
    rs = r.add_subparsers(dest="robot_command", required=True)
    i = rs.add_parser(
        "import",
        help="write a robot folder (robot.yaml, a URDF copy Drake reads, OBJ meshes) from a URDF and its SRDF",
        description=(
            "Writes OUT/robot.yaml, OUT/NAME.urdf and OUT/meshes/ from a URDF as it ships: package:// meshes "
            "resolved, STL/DAE converted to OBJ, the base's planar joint replaced by joints the loader adds, "
            "arms from the SRDF's chain groups, the TCP and fingers from its end effector, the tuck from a "
            "group_state, SRDF disable_collisions as Drake collision filters. Every derived value is commented "
            "in robot.yaml. Nothing is written to OUT unless the result loads as --robot would load it."
        ),
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    i.add_argument("urdf", type=pathlib.Path, help="the robot's URDF")
    i.add_argument(
        "--srdf", type=pathlib.Path, default=None, help="its SRDF (default: NAME.srdf beside the URDF, if any)"
    )
    i.add_argument(
        "--package",
        action="append",
        default=[],
        metavar="NAME=DIR",
        help="where package://NAME/ lies (repeatable; else a package.xml or a folder named NAME above the "
        "URDF, or ROS_PACKAGE_PATH)",
    )
    i.add_argument(
        "--arm",
        action="append",
        default=[],
        metavar="GROUP|BASE:TIP",
        help="an arm: an SRDF group or a BASE_LINK:TIP_LINK chain (repeatable; default: the SRDF's groups "
        "with an end effector)",
    )
    i.add_argument(
        "--camera-frame", default="", help="the link the cup is observed from (empty: one named camera, else added)"
    )
    i.add_argument("--tuck", default="", help="the SRDF group_state to tuck the arm in (empty: chosen and said)")
    i.add_argument("--name", default="", help="the robot's name (empty: the URDF's)")
    i.add_argument(
        "--hand",
        type=pathlib.Path,
        default=None,
        metavar="HAND.urdf",
        help="a hand in its own URDF, welded to the arm; its moving joints are the fingers "
        "(its package:// meshes are found as the robot's are, from the hand's file)",
    )
    i.add_argument(
        "--hand-parent", default="", metavar="LINK", help="the link the hand is welded to (default: the arm's tip)"
    )
    for flag, names, what in (
        ("--hand-xyz", ("X", "Y", "Z"), "the hand's root link in that link, m"),
        ("--hand-rpy", ("R", "P", "Y"), "its roll, pitch, yaw, rad (URDF's <origin rpy>)"),
    ):
        i.add_argument(flag, type=float, nargs=3, default=[0.0, 0.0, 0.0], metavar=names, help=what)
    i.add_argument("--out", type=pathlib.Path, required=True, help="the robot folder written")
    i.set_defaults(func=_import)


def package_pair(text: str) -> tuple[str, str]:
    """NAME=DIR of --package."""
    name, sep, folder = text.partition("=")
    if not sep or not name or not folder:
        raise CliError(f"--package {text!r}: give NAME=DIR")
    return name, folder


def _import(args: argparse.Namespace) -> int:
    import time

    from arplace_drake.robot.importer import import_robot

    start = time.perf_counter()
    path = import_robot(
        args.urdf,
        args.out,
        srdf=args.srdf,
        packages=dict(package_pair(t) for t in args.package),
        arms=tuple(args.arm),
        camera_frame=args.camera_frame,
        tuck=args.tuck,
        name=args.name,
        hand=args.hand,
        hand_parent=args.hand_parent,
        hand_origin=(*args.hand_xyz, *args.hand_rpy),
        progress=lambda line: print(f"arplace robot import: {line}", flush=True),
    )
    print(f"arplace robot import: done in {time.perf_counter() - start:.1f} s; use --robot {path}")
    return 0
