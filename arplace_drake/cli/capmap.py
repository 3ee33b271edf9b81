"""``arplace capmap ...``: build, inspect, validate and draw capability maps."""

from __future__ import annotations

import argparse
import dataclasses
import pathlib

from arplace_drake.cli.common import add_meshcat_host, positive_float, positive_int, print_json, seed, workers

DEFAULT_MAP = pathlib.Path("out/capmap.npz")

EPILOG = """examples:
  arplace capmap build                                   default map (5 cm, 200 points, 12 rolls) to out/capmap.npz
  arplace capmap build --voxel-size 0.025 --out out/capmap_fine.npz
  arplace capmap build --backend drake --voxel-size 0.1 --points 50 --rolls 8 --out out/capmap_drake.npz
  arplace capmap build --config my_arm.yaml              a user's arm (drake backend, named frames)
  arplace capmap info out/capmap.npz --json
  arplace capmap validate out/capmap.npz --samples 2000 --json
  arplace capmap show out/capmap.npz --out-dir out/      Meshcat HTML (Fig. 5/6) and PNGs (Fig. 6, Fig. 7)

A killed build continues where it stopped when run again with the same --out.
"""


def add_parser(sub) -> None:
    """Adds the ``capmap`` commands."""
    p = sub.add_parser("capmap", help="capability map of the arm (paper §III)", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    cs = p.add_subparsers(dest="capmap_command", required=True)

    b = cs.add_parser("build", help="build a map (resumable)", epilog=EPILOG,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    b.add_argument("--out", type=pathlib.Path, default=DEFAULT_MAP, help=f"map file (default {DEFAULT_MAP})")
    b.add_argument("--config", type=pathlib.Path, help="CapabilityMapConfig YAML (flags override it)")
    b.add_argument("--voxel-size", type=positive_float, help="voxel edge, metres (default 0.05)")
    b.add_argument("--points", type=positive_int, help="points per sphere (default 200)")
    b.add_argument("--rolls", type=positive_int, help="rolls per point (default 12)")
    b.add_argument("--backend", choices=["analytic", "drake"], help="IK backend (default analytic)")
    b.add_argument("--workers", type=workers, default=0, help="processes for the drake backend (default: cores)")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    b.add_argument("--json", action="store_true", help="print the map's info as one JSON object")
    b.set_defaults(func=_build)

    i = cs.add_parser("info", help="size, D_max and build time of a map")
    i.add_argument("map", type=pathlib.Path, nargs="?", default=DEFAULT_MAP)
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.set_defaults(func=_info)

    v = cs.add_parser("validate", help="compare the map's queries with a Drake IK oracle")
    v.add_argument("map", type=pathlib.Path, nargs="?", default=DEFAULT_MAP)
    v.add_argument("--samples", type=positive_int, default=2000, help="random workspace poses (default 2000)")
    v.add_argument("--restarts", type=positive_int, default=30, help="random starts of the oracle (default 30)")
    v.add_argument("--seed", type=seed, default=0)
    v.add_argument("-q", "--quiet", action="store_true")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.set_defaults(func=_validate)

    s = cs.add_parser("show", help="draw a map: Meshcat HTML of the spheres, PNG slices, inverse map")
    s.add_argument("map", type=pathlib.Path, nargs="?", default=DEFAULT_MAP)
    s.add_argument("--out-dir", type=pathlib.Path, default=pathlib.Path("out"))
    s.add_argument("--scenario", type=pathlib.Path, help="scenario YAML for the inverse map's cup")
    add_meshcat_host(s)
    s.set_defaults(func=_show)


def _load_config(args):
    from arplace_drake.capability_map import CapabilityMapConfig
    from arplace_drake.config import load_yaml
    config = load_yaml(CapabilityMapConfig, args.config) if args.config else CapabilityMapConfig()
    overrides = {k: v for k, v in (("voxel_size", args.voxel_size), ("n_points", args.points),
                                   ("n_rolls", args.rolls), ("backend", args.backend)) if v is not None}
    return dataclasses.replace(config, **overrides).validate()


def _build(args) -> int:
    from arplace_drake import capability_map as cm
    config = _load_config(args)
    m = cm.build_or_load(args.out, config, quiet=args.quiet or args.json, workers=args.workers)
    if args.json:
        print_json({**m.info(), "path": str(args.out)})
    elif not args.quiet:
        info = m.info()
        print(f"{args.out}: {info['voxels']} voxels ({info['voxels_reachable']} reachable), "
              f"D_max {info['d_max']:.1f} %, built in {info['build_seconds']:.1f} s")
    return 0


def _info(args) -> int:
    from arplace_drake.capability_map import CapabilityMap
    info = CapabilityMap.load(args.map, check_hash=False).info()      # information only: no model file is read
    if args.json:
        print_json(info)
    else:
        for k, v in info.items():
            print(f"{k:>24}: {v}")
    return 0


def _validate(args) -> int:
    from arplace_drake.capability_map import CapabilityMap, compare_with_ik_oracle
    result = compare_with_ik_oracle(CapabilityMap.load(args.map), n_samples=args.samples, restarts=args.restarts,
                      seed=args.seed, quiet=args.quiet or args.json)
    pose = result["pose"]
    if args.json:
        print_json({**pose, "position": result["position"], "n_samples": result["n_samples"],
                    "restarts": result["restarts"]})
    else:
        for name in ("pose", "position"):
            r = result[name]
            print(f"{name:>8} query: agreement {100 * r['agreement']:.2f} %  "
                  f"(tp {r['tp']}, tn {r['tn']}, fp {r['fp']}, fn {r['fn']})")
    return 0


def _show(args) -> int:
    from arplace_drake import frames
    from arplace_drake.capability_map import CapabilityMap
    from arplace_drake.config import load_scenario
    from arplace_drake.files import atomic_write_text
    from arplace_drake.grasp import SideGrasp
    from arplace_drake.scene import X_BA
    from arplace_drake.viz import plots
    from arplace_drake.viz.meshcat import AddCapabilityMapToMeshcat, MakeMeshcat
    m = CapabilityMap.load(args.map)
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    meshcat = MakeMeshcat(args.meshcat_host)
    AddCapabilityMapToMeshcat(meshcat, m)
    atomic_write_text(out / "capmap_spheres.html", meshcat.StaticHtml())
    plots.plot_capability_slices(m, out / "fig6_capability_slices.png")
    sc = load_scenario(args.scenario)
    X_WO, X_WS = frames.X_WO(sc.table, (sc.cup.x, sc.cup.y)), frames.X_WS(sc.table)
    grid = m.base_placements(X_WO, X_BA(sc.arm), SideGrasp().X_OT())
    plots.plot_base_placements(grid, X_WO, X_WS, out / "fig7_base_placements.png",
                               title="Base positions, facing the cup, from which the side grasp is "
                                     "reachable\n(capability map, arm kinematics only)")
    for name in ("capmap_spheres.html", "fig6_capability_slices.png", "fig7_base_placements.png"):
        print(f"wrote {out / name}")
    return 0
