"""The ``arplace`` command line.

Every subcommand has ``--help`` with examples. Errors print one line to stderr and exit
with status 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import logging
import pathlib
import sys

EPILOG = """examples:
  arplace demo                                  the main job; writes out/report.md and out/report.html
  arplace scene --html out/scene.html          draw the default scene to a static HTML file
  arplace capmap build --out out/capmap.npz     build the arm's capability map
  arplace capmap info out/capmap.npz --json     size, D_max and build time of a map
  arplace trial --goal 0.05 -0.8 --show out/trial.html
  arplace collect --random 300 --store out/trials.sqlite
  arplace humans simulate && arplace humans learn --figure out/fig8_places.png
  arplace experiment table1 --profile demo
"""


def _add_scenario_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", type=pathlib.Path, default=None,
                   help="scenario YAML (default: the built-in kitchen scene)")


def _cmd_scene(args) -> int:
    from pydrake.geometry import StartMeshcat

    from arplace_drake.config import load_scenario
    from arplace_drake.scene import MakeSceneDiagram

    scenario = load_scenario(args.scenario)
    meshcat = StartMeshcat()
    diagram, _ = MakeSceneDiagram(scenario, meshcat=meshcat)
    ctx = diagram.CreateDefaultContext()
    diagram.ForcedPublish(ctx)
    args.html.parent.mkdir(parents=True, exist_ok=True)
    args.html.write_text(meshcat.StaticHtml())
    print(f"wrote {args.html}")
    return 0


def _cmd_demo(args) -> int:
    from arplace_drake.demo import run_demo
    summary = run_demo(profile=args.profile, out_dir=args.out, seed=args.seed, workers=args.workers,
                       quiet=args.quiet or args.json)
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"wrote {args.out / 'report.md'} and {args.out / 'report.html'} in {summary['seconds']} s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="arplace", description="Learn where a mobile manipulator should stand to grasp.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="the main job: capability map, human data, Table I, report",
                       epilog="examples:\n  arplace demo                    the default (demo) profile, about 3 minutes\n"
                              "  arplace demo --profile full     the paper's scale\n"
                              "  arplace demo --profile tiny -q --json --out /tmp/out",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    d.add_argument("--profile", choices=["tiny", "demo", "full"], default="demo")
    d.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out"))
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--workers", type=int, default=0)
    d.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    d.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    d.set_defaults(func=_cmd_demo)

    p = sub.add_parser("scene", help="draw a scenario in Meshcat and save it as static HTML",
                       epilog="example:\n  arplace scene --scenario my.yaml --html out/scene.html",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_scenario_arg(p)
    p.add_argument("--html", type=pathlib.Path, default=pathlib.Path("out/scene.html"))
    p.set_defaults(func=_cmd_scene)

    from arplace_drake import capability_map_cli, experiment_cli, humans_cli, trials_cli
    capability_map_cli.add_parser(sub)
    trials_cli.add_parsers(sub)
    humans_cli.add_parser(sub)
    experiment_cli.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("drake").setLevel(logging.WARNING)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("arplace: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # one clear line unless --debug
        if args.debug:
            raise
        from arplace_drake.errors import ArplaceError
        kind = "" if isinstance(e, ArplaceError) else f"{type(e).__name__}: "
        print(f"arplace: error: {kind}{e}".splitlines()[0], file=sys.stderr)
        return 2


def print_json(obj) -> None:
    """Prints one JSON object on stdout."""
    print(json.dumps(obj, sort_keys=True))


if __name__ == "__main__":
    sys.exit(main())
