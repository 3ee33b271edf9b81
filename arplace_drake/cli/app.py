"""The ``arplace`` command line.

Every subcommand has ``--help`` with its defaults and examples. Output is quiet by default
(progress lines and one summary per stage); ``-v`` lets Drake's and the libraries' INFO logs
through, ``-vv`` DEBUG. Errors print one line to stderr and exit with status 2; ``--debug``
shows the traceback instead. Ctrl-C or SIGTERM stop a run with status 130 and say what was
kept (every finished trial and capability-map chunk is stored; run the same command again).

The command modules import the library inside their command functions: pydrake,
scikit-learn and matplotlib take seconds to import, and ``arplace --help`` should not wait.
"""

from __future__ import annotations

import argparse
import logging
import re
import signal
import sys

from arplace_drake._version import __version__
from arplace_drake.cli import capmap, demo, episode, experiment, humans, robot, scene, trials
from arplace_drake.cli.common import HelpFormatter, resolve_cache_dir
from arplace_drake.errors import ArplaceError

EPILOG = """examples:
  arplace demo                                  the main job; writes out/report.md and out/report.html
  arplace demo --robot ridgeback_panda --out out/rp    the same for the second robot
  arplace robot import my.urdf --out robots/mine   a URDF + SRDF robot as it ships (then --robot robots/mine/robot.yaml)
  arplace scene --html out/scene.html           draw the default scene to a static HTML file
  arplace capmap build --out out/capmap.npz     build the arm's capability map
  arplace capmap info out/capmap.npz --json     size, D_max and build time of a map
  arplace trial --goal 0.05 -0.8 --show out/trial.html
  arplace episode --meshcat                     one closed-loop fetch, live in Meshcat
  arplace collect --random 300 --store out/trials.sqlite
  arplace humans simulate && arplace humans learn --figure out/fig8_places.png
  arplace experiment table1 --profile demo
  arplace -v demo --profile tiny                show Drake's and the libraries' INFO logs too
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command."""
    parser = argparse.ArgumentParser(
        prog="arplace",
        description="Learn where a mobile manipulator should stand to grasp.",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="more output: -v Drake's and the libraries' INFO logs, -vv DEBUG",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in (demo, scene, robot, capmap, trials, episode, humans, experiment):
        module.add_parser(sub)
    _describe(parser)
    return parser


def _describe(parser: argparse.ArgumentParser) -> None:
    """Gives every command without a description of its own its one-line help, as a sentence."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                if not sub.description and helps.get(name):
                    text = helps[name]
                    sub.description = text[0].upper() + text[1:] + ("" if text.endswith(".") else ".")
                _describe(sub)


def main(argv: list[str] | None = None) -> int:
    """Runs the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        resolve_cache_dir(args)
        return args.func(args)
    except KeyboardInterrupt:
        print(
            "arplace: interrupted; everything finished so far is stored (trials, map chunks): run the same "
            "command again to go on from there",
            file=sys.stderr,
        )
        return 130
    except Exception as e:  # one clear line unless --debug
        if args.debug:
            raise
        kind = "" if isinstance(e, ArplaceError) else f"{type(e).__name__}: "
        print(f"arplace: error: {kind}{e}".splitlines()[0], file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)


def _terminate(signum, frame):
    """SIGTERM ends a run as Ctrl-C does: the same clean stop and the same message."""
    raise KeyboardInterrupt


def configure_logging(verbose: int) -> None:
    """Quiet by default, -v for INFO, -vv for DEBUG.

    By default warnings only: Drake's INFO lines ("Allocating contexts", "Meshcat listening")
    and Dask's are silenced.

    pydrake sets its logger's level when first imported, so it is imported here first.
    """
    import pydrake.common  # noqa: F401  (configures the "drake" logger; it is set below)

    level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    for name in ("drake", "distributed", "numba", "matplotlib"):
        logging.getLogger(name).setLevel(level if verbose else logging.WARNING)
    drake = logging.getLogger("drake")
    for f in [f for f in drake.filters if isinstance(f, ParserWarnings)]:
        drake.removeFilter(f)
    if not verbose:
        drake.addFilter(ParserWarnings())


class ParserWarnings(logging.Filter):
    """One line per model file for Drake's parser warnings ("FILE:LINE: warning: ..."), not one per element.

    A third-party URDF can carry dozens of elements Drake ignores (``safety_controller``,
    ``calibration``, zero masses); the first warning of a file is replaced by one line saying
    how to see them all (``-v``), the rest of that file's are dropped.
    """

    _WARNING = re.compile(r"^(?P<file>.+?):\d+: warning: (?P<text>.*)$", re.S)

    def __init__(self):
        super().__init__()
        self._seen: set = set()

    def filter(self, record: logging.LogRecord) -> bool:
        """Keeps a record that is not a parser warning, and the first of each file (rewritten)."""
        m = self._WARNING.match(record.getMessage())
        if m is None:
            return True
        if m["file"] in self._seen:
            return False
        self._seen.add(m["file"])
        first = m["text"].strip().splitlines()[0][:160]
        record.msg, record.args = (
            (
                f"{m['file']}: Drake ignores parts of this model (first: {first}); "
                f"`arplace -v ...` lists every parser warning"
            ),
            (),
        )
        return True
