"""``arplace capmap ...``: build, inspect, validate and draw capability maps."""

from __future__ import annotations

import dataclasses
import pathlib

from arplace_drake.cli.common import (
    HelpFormatter,
    add_cache_dir,
    add_meshcat_host,
    add_robot_arg,
    load_robot_arg,
    positive_float,
    positive_int,
    print_json,
    seed,
    workers,
)

DEFAULT_MAP = pathlib.Path("out/capmap.npz")

BUILD_EPILOG = """examples:
  arplace capmap build                                   the B21 arm's map (5 cm, 200 points, 12 rolls, closed form)
  arplace capmap build --voxel-size 0.025 --out out/capmap_fine.npz
  arplace capmap build --robot models/robots/ridgeback_panda.yaml
                                                         a robot's first arm (numeric backend, about 12 minutes),
                                                         to out/capmap-ridgeback_panda-arm.npz
  arplace capmap build --robot robots/mine/robot.yaml --self-collision off
                                                         faster; IK solutions may then touch the robot itself
  arplace capmap build --arm-model my_arm.urdf --mount-frame base_link --tcp-frame tool0
                                                         an arm model of your own (numeric backend)
  arplace capmap build --config my_arm.yaml              a CapabilityMapConfig YAML (flags override it)
  arplace capmap build --backend drake --voxel-size 0.1 --points 50 --rolls 8 --out out/capmap_drake.npz

A killed build continues where it stopped when run again with the same config. Maps are kept by
their hash in --cache-dir, so a map built once is copied, not rebuilt, for another --out.
"""
INFO_EPILOG = """examples:
  arplace capmap info                                    the default map, out/capmap.npz
  arplace capmap info out/capmap-ridgeback_panda-arm.npz --json
"""
VALIDATE_EPILOG = """examples:
  arplace capmap validate                                the default map against Drake IK, 2000 poses
  arplace capmap validate out/capmap.npz --samples 500 --restarts 10 --json
"""
SHOW_EPILOG = """examples:
  arplace capmap show                                    out/capmap.npz to out/: Meshcat HTML (Fig. 5/6), PNG
                                                         slices (Fig. 6) and base placements (Fig. 7)
  arplace capmap show out/capmap-ridgeback_panda-arm.npz --robot ridgeback_panda --out-dir out/rp
"""
EPILOG = (
    BUILD_EPILOG.split("\n\n")[0]
    + "\n"
    + "\n".join(e.split("\n", 1)[1] for e in (INFO_EPILOG, VALIDATE_EPILOG, SHOW_EPILOG))
)
MAP_HELP = f"a capability map file (run `arplace capmap build` to make {DEFAULT_MAP})"


def add_parser(sub) -> None:
    """Adds the ``capmap`` commands."""
    p = sub.add_parser(
        "capmap",
        help="capability map of an arm (paper §III)",
        description="Capability maps of an arm (paper §III): build, inspect, validate against Drake IK, draw.",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    cs = p.add_subparsers(dest="capmap_command", required=True)

    b = cs.add_parser(
        "build",
        help="build a map (resumable)",
        description="Builds an arm's capability map.",
        epilog=BUILD_EPILOG,
        formatter_class=HelpFormatter,
    )
    b.add_argument(
        "--out",
        type=pathlib.Path,
        default=None,
        help=f"map file ({DEFAULT_MAP}; with --robot other than b21, out/capmap-ROBOT-ARM.npz)",
    )
    b.add_argument("--config", type=pathlib.Path, help="CapabilityMapConfig YAML (flags override it)")
    add_robot_arg(b)
    b.add_argument("--arm", default="", help="the robot's arm (empty: its first)")
    b.add_argument("--arm-model", metavar="URDF", help="an arm model file (URDF/SDF) or package:// URL")
    b.add_argument("--mount-frame", help="the arm model's mount frame A (the map's frame)")
    b.add_argument("--tcp-frame", help="the arm model's TCP frame T (z along the approach)")
    b.add_argument(
        "--joints",
        nargs="+",
        metavar="JOINT",
        help="the arm's joints in chain order (none given: every revolute joint of the model)",
    )
    b.add_argument("--voxel-size", type=positive_float, help="voxel edge, metres (none given: 0.05)")
    b.add_argument("--points", type=positive_int, help="points per sphere (none given: 200)")
    b.add_argument("--rolls", type=positive_int, help="rolls per point (none given: 12)")
    b.add_argument(
        "--backend",
        choices=["analytic", "numeric", "drake"],
        help="IK backend: analytic (the PowerCube arm's closed form), numeric (any arm: batched numeric "
        "IK, minutes), drake (any arm: Drake InverseKinematics per frame, hours); none given: "
        "analytic for the PowerCube arm, numeric for any other",
    )
    b.add_argument(
        "--self-collision",
        choices=["on", "off"],
        help="reject IK solutions in which the arm touches itself or its base (numeric backend; none given: "
        "the robot description's self_collision, on for robots arplace robot import wrote)",
    )
    b.add_argument(
        "--turn-symmetry",
        choices=["on", "off"],
        help="an arm that turns its base: solve one row of voxel columns and fill the rest by turning their "
        "frames (on, the default: about 2 x voxels-per-side times fewer voxels solved) or solve every voxel (off)",
    )
    b.add_argument(
        "--workers", type=workers, default=0, help="processes for the numeric and drake backends (0: one per core)"
    )
    add_cache_dir(b)
    b.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    b.add_argument("--json", action="store_true", help="print the map's info as one JSON object")
    b.set_defaults(func=_build)

    i = cs.add_parser(
        "info", help="size, D_max and build time of a map", epilog=INFO_EPILOG, formatter_class=HelpFormatter
    )
    i.add_argument("map", type=pathlib.Path, nargs="?", default=DEFAULT_MAP, help=MAP_HELP)
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=_info)

    v = cs.add_parser(
        "validate",
        help="compare the map's queries with a Drake IK oracle",
        epilog=VALIDATE_EPILOG,
        formatter_class=HelpFormatter,
    )
    v.add_argument("map", type=pathlib.Path, nargs="?", default=DEFAULT_MAP, help=MAP_HELP)
    v.add_argument("--samples", type=positive_int, default=2000, help="random workspace poses")
    v.add_argument("--restarts", type=positive_int, default=30, help="random starts of the oracle per pose")
    v.add_argument("--seed", type=seed, default=0, help="seed of the poses and the starts")
    v.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.set_defaults(func=_validate)

    s = cs.add_parser(
        "show",
        help="draw a map: Meshcat HTML of the spheres, PNG slices, inverse map",
        epilog=SHOW_EPILOG,
        formatter_class=HelpFormatter,
    )
    s.add_argument("map", type=pathlib.Path, nargs="?", default=DEFAULT_MAP, help=MAP_HELP)
    s.add_argument("--out-dir", type=pathlib.Path, default=pathlib.Path("out"), help="where the files go")
    s.add_argument(
        "--scenario",
        type=pathlib.Path,
        help="scenario YAML for the inverse map's cup (none given: the built-in kitchen scene)",
    )
    add_robot_arg(s)
    add_meshcat_host(s)
    s.set_defaults(func=_show)


def _load_config(args):
    """The config: the YAML's, or the robot's arm's, or the default; then the flags."""
    from arplace_drake.capability_map import CapabilityMapConfig, config_for_arm
    from arplace_drake.errors import ConfigError
    from arplace_drake.yaml_io import load_yaml

    robot = load_robot_arg(args)
    if args.config and not robot.is_default:
        raise ConfigError("give --config or --robot, not both (a config names its arm model itself)")
    config = load_yaml(CapabilityMapConfig, args.config) if args.config else config_for_arm(robot, args.arm)
    named = {
        "arm_model": args.arm_model,
        "mount_frame": args.mount_frame,
        "tcp_frame": args.tcp_frame,
        "arm_joints": args.joints,
    }
    if args.arm_model and args.backend is None and config.backend == "analytic":
        named["backend"] = "numeric"  # another arm has no closed form
    overrides = {
        k: v
        for k, v in (
            ("voxel_size", args.voxel_size),
            ("n_points", args.points),
            ("n_rolls", args.rolls),
            ("backend", args.backend),
            ("self_collision", None if args.self_collision is None else args.self_collision == "on"),
            ("turn_symmetry", None if args.turn_symmetry is None else args.turn_symmetry == "on"),
            *named.items(),
        )
        if v is not None
    }
    config = dataclasses.replace(config, **overrides).validate()
    if config.backend == "analytic" and config.arm_model != CapabilityMapConfig().arm_model:
        raise ConfigError(
            f"--backend analytic is the PowerCube arm's closed form; {config.arm_model} needs "
            f"--backend numeric or drake"
        )
    return config


def _default_out(args) -> pathlib.Path:
    if args.out is not None:
        return args.out
    from arplace_drake.files import child_path

    robot = load_robot_arg(args)
    if not robot.is_default:
        return child_path(DEFAULT_MAP.parent, f"capmap-{robot.name}-{robot.default_arm(args.arm)}.npz")
    return DEFAULT_MAP


def _build(args) -> int:
    from arplace_drake import capability_map as cm

    config = _load_config(args)
    args.out = _default_out(args)
    m = cm.build_or_load(
        args.out, config, quiet=args.quiet or args.json, workers=args.workers, cache_dir=args.cache_dir
    )
    if args.json:
        print_json({**m.info(), "path": str(args.out)})
    elif not args.quiet:
        info = m.info()
        print(
            f"{args.out}: {info['voxels']} voxels ({info['voxels_reachable']} reachable), "
            f"D_max {info['d_max']:.1f} %, built in {info['build_seconds']:.1f} s"
        )
    return 0


def _require_map(path: pathlib.Path) -> None:
    """A missing map is a one-line error that says how to make it."""
    from arplace_drake.errors import ConfigError

    if not path.exists():
        how = "arplace capmap build" + ("" if path == DEFAULT_MAP else f" --out {path}")
        raise ConfigError(f"{path}: no such capability map; build it first with `{how}`")


def _info(args) -> int:
    from arplace_drake.capability_map import CapabilityMap

    _require_map(args.map)
    info = CapabilityMap.load(args.map, check_hash=False).info()  # information only: no model file is read
    if args.json:
        print_json(info)
    else:
        for k, v in info.items():
            print(f"{k:>24}: {v}")
    return 0


def _validate(args) -> int:
    from arplace_drake.capability_map import CapabilityMap, compare_with_ik_oracle

    _require_map(args.map)
    result = compare_with_ik_oracle(
        CapabilityMap.load(args.map),
        n_samples=args.samples,
        restarts=args.restarts,
        seed=args.seed,
        quiet=args.quiet or args.json,
    )
    pose = result["pose"]
    if args.json:
        print_json(
            {**pose, "position": result["position"], "n_samples": result["n_samples"], "restarts": result["restarts"]}
        )
    else:
        for name in ("pose", "position"):
            r = result[name]
            print(
                f"{name:>8} query: agreement {100 * r['agreement']:.2f} %  "
                f"(tp {r['tp']}, tn {r['tn']}, fp {r['fp']}, fn {r['fn']})"
            )
    return 0


def _show(args) -> int:
    from arplace_drake import frames
    from arplace_drake.capability_map import CapabilityMap
    from arplace_drake.grasp import SideGrasp
    from arplace_drake.scenario import load_scenario
    from arplace_drake.viz import plots
    from arplace_drake.viz.meshcat import RecordCapabilityMapHtml

    _require_map(args.map)
    m = CapabilityMap.load(args.map)
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    robot = load_robot_arg(args)
    sc = load_scenario(args.scenario, robot=robot)
    RecordCapabilityMapHtml(m, sc, out / "capmap_spheres.html", robot=robot, arm=sc.arm, host=args.meshcat_host)
    plots.plot_capability_slices(m, out / "fig6_capability_slices.png")
    X_WO, X_WS = frames.X_WO(sc.table, (sc.cup.x, sc.cup.y)), frames.X_WS(sc.table)
    grid = m.base_placements(X_WO, robot.arm(robot.default_arm(sc.arm)).X_BA, SideGrasp().X_OT())
    plots.plot_base_placements(
        grid,
        X_WO,
        X_WS,
        out / "fig7_base_placements.png",
        clearance=robot.description.base.footprint.front(),
        title="Base positions, facing the cup, from which the side grasp is "
        "reachable\n(capability map, arm kinematics only)",
    )
    for name in ("capmap_spheres.html", "fig6_capability_slices.png", "fig7_base_placements.png"):
        print(f"wrote {out / name}")
    return 0
