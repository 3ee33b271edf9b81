"""``arplace demo``: the main job."""

from __future__ import annotations

from arplace_drake.cli.common import HelpFormatter, add_run_options, print_json, run_settings


def add_parser(sub) -> None:
    """Adds the ``demo`` command."""
    d = sub.add_parser(
        "demo",
        help="the main job: capability map, human data, Table I, Table II, report",
        description="The main job, in 8 stages: the capability map, human demonstrations, Table I, "
        "Table II with the calibrated ARPLACE map, the map's calibration, the FIXED sweep, "
        "a recorded trial and the free-heading experiment; then report.md, report.html "
        "and summary.json in --out. Trials and the map are kept: a second run reuses "
        "them.",
        epilog="examples:\n"
        "  arplace demo                         the B21, demo profile: about 9 minutes "
        "on 2 cores\n"
        "  arplace demo --robot ridgeback_panda --out out/rp\n"
        "                                       the second robot: about 42 minutes, its map "
        "included\n"
        "  arplace demo --profile tiny -q --json --out /tmp/out     about 2 minutes\n"
        "  arplace demo --profile full          the paper's scale (hours)",
        formatter_class=HelpFormatter,
    )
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
