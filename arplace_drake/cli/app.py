"""The ``arplace`` command line.

Every subcommand has ``--help`` with examples. Errors print one line to stderr and exit
with status 2; ``--debug`` shows the traceback instead.

The command modules import the library inside their command functions: pydrake,
scikit-learn and matplotlib take seconds to import, and ``arplace --help`` should not wait.
"""

from __future__ import annotations

import argparse
import logging
import sys

from arplace_drake.cli import capmap, demo, experiment, humans, scene, trials
from arplace_drake.errors import ArplaceError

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


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command."""
    parser = argparse.ArgumentParser(
        prog="arplace", description="Learn where a mobile manipulator should stand to grasp.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (demo, scene, capmap, trials, humans, experiment):
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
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
        kind = "" if isinstance(e, ArplaceError) else f"{type(e).__name__}: "
        print(f"arplace: error: {kind}{e}".splitlines()[0], file=sys.stderr)
        return 2
