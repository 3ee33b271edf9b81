"""``arplace experiment table1|table2|heading``."""

from __future__ import annotations

import argparse
import json
import pathlib

from arplace_drake.cli.common import add_run_options, print_json, run_settings

EPILOG = """examples:
  arplace experiment table1                       demo profile (12 x 150 training, 12 x 75 test trials)
  arplace experiment table1 --profile full        the paper's scale (12 x 300 and 12 x 150)
  arplace experiment table1 --json --seed 3       one JSON object with the rows
  arplace experiment table2                       ARPLACE against FIXED, 60 kinematic trials per cell
  arplace experiment table2 --profile full        400 physics trials per cell (hours on 2 cores)
  arplace experiment heading                      free base heading against facing the cup (far cup)
  arplace experiment heading --scenario my.yaml   the same for your own table and cup
"""


def _add(es, name: str, help: str, func, description: str | None = None) -> argparse.ArgumentParser:
    """An experiment subcommand with the options every experiment has."""
    p = es.add_parser(name, help=help, description=description, epilog=EPILOG,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    add_run_options(p)
    p.set_defaults(func=func)
    return p


def add_parser(sub) -> None:
    """Adds the ``experiment`` commands."""
    e = sub.add_parser("experiment", help="the paper's experiments (Tables I and II) and beyond", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    es = e.add_subparsers(dest="experiment", required=True)
    t = _add(es, "table1", "exploration strategies: training set size and accuracy", _table1)
    t.add_argument("--sigma", type=float, help="SVM kernel width, m (default: cross-validated)")
    t2 = _add(es, "table2", "ARPLACE against FIXED under cup uncertainty", _table2,
              "Fits the PDM to the Default strategy's Table I boundaries (same profile and seed; run or reused "
              "from the store), then runs the 3 cups x 3 covariances x {ARPLACE, FIXED, two-arm ARPLACE} trials.")
    t2.add_argument("--judge", choices=["kinematic", "physics"],
                    help="judge of the trials (default: the profile's; physics for full)")
    h = _add(es, "heading", "free base heading against facing the cup (beyond the paper)", _heading,
             "Learns where to stand with the heading free and with the base facing the cup, from the same "
             "number of trials, and compares the goals each picks.")
    h.add_argument("--scenario", type=pathlib.Path, help="scenario YAML (default: models/scenarios/far_cup.yaml)")


def _finish(args, result, figures, name: str, fmt) -> int:
    """Writes <out>/<name>.json and prints the result's summary (Markdown, JSON, or nothing)."""
    from arplace_drake.files import atomic_write
    summary = {**result.summary, "figures": [str(p) for p in figures]}
    atomic_write(args.out / f"{name}.json", json.dumps(summary, indent=1, sort_keys=True).encode())
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(fmt(summary))
    return 0


def _table1(args) -> int:
    from arplace_drake.experiments import run_table1
    from arplace_drake.report import format_table1
    from arplace_drake.viz.plots import plot_exploration
    result = run_table1(run_settings(args), sigma=args.sigma)
    return _finish(args, result, plot_exploration(result, args.out), f"table1_{args.profile}", format_table1)


def _table2(args) -> int:
    from arplace_drake.experiments import run_table2
    from arplace_drake.report import format_table2
    from arplace_drake.viz.plots import plot_arplace
    result = run_table2(run_settings(args), judge=args.judge)
    return _finish(args, result, plot_arplace(result, args.out), f"table2_{args.profile}_{result.summary['judge']}",
                   format_table2)


def _heading(args) -> int:
    from arplace_drake.config import load_scenario
    from arplace_drake.experiments import run_heading
    from arplace_drake.report import format_heading
    from arplace_drake.viz.plots import plot_heading
    result = run_heading(run_settings(args), scenario=load_scenario(args.scenario) if args.scenario else None)
    return _finish(args, result, [plot_heading(result, args.out / "fig_heading.png")], f"heading_{args.profile}",
                   format_heading)
