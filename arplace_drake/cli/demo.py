"""``arplace demo``: the main job."""

from __future__ import annotations

import argparse

from arplace_drake.cli.common import add_run_options, print_json, run_settings


def add_parser(sub) -> None:
    """Adds the ``demo`` command."""
    d = sub.add_parser("demo", help="the main job: capability map, human data, Table I, Table II, report",
                       epilog="examples:\n"
                              "  arplace demo                    the default (demo) profile, about 4 minutes\n"
                              "  arplace demo --profile full     the paper's scale\n"
                              "  arplace demo --profile tiny -q --json --out /tmp/out",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_run_options(d)
    d.set_defaults(func=_demo)


def _demo(args) -> int:
    from arplace_drake.demo import run_demo
    summary = run_demo(run_settings(args))
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(f"wrote {args.out / 'report.md'} and {args.out / 'report.html'} in {summary['seconds']} s")
    return 0
