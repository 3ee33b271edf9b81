"""``arplace experiment table1``."""

from __future__ import annotations

import argparse
import json
import pathlib

EPILOG = """examples:
  arplace experiment table1                       demo profile (12 x 150 training, 12 x 75 test trials)
  arplace experiment table1 --profile full        the paper's scale (12 x 300 and 12 x 150)
  arplace experiment table1 --json --seed 3       one JSON object with the rows
"""


def add_parser(sub) -> None:
    e = sub.add_parser("experiment", help="the paper's experiments (Table I)", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    es = e.add_subparsers(dest="experiment", required=True)
    t = es.add_parser("table1", help="exploration strategies: training set size and accuracy", epilog=EPILOG,
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    t.add_argument("--profile", choices=["tiny", "demo", "full"], default="demo")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out"), help="artefact folder")
    t.add_argument("--workers", type=int, default=0)
    t.add_argument("--sigma", type=float, help="SVM kernel width, m (default: cross-validated)")
    t.add_argument("-q", "--quiet", action="store_true")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.set_defaults(func=_table1)


def _table1(args) -> int:
    from arplace_drake.cli import print_json
    from arplace_drake.evaluation import public, table1
    from arplace_drake.viz.plots import plot_exploration
    result = table1(profile=args.profile, seed=args.seed, out_dir=args.out, workers=args.workers,
                    quiet=args.quiet or args.json, sigma=args.sigma)
    figures = plot_exploration(result, args.out)
    summary = {**public(result), "figures": [str(p) for p in figures]}
    (args.out / f"table1_{args.profile}.json").write_text(json.dumps(summary, indent=1, sort_keys=True))
    if args.json:
        print_json(summary)
    elif not args.quiet:
        print(format_table1(summary))
    return 0


def format_table1(summary: dict) -> str:
    """Table I next to the paper's numbers, as Markdown."""
    lines = ["| strategy | training set | % less | % correct | paper: training set | % less | % correct |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r, p in zip(summary["rows"], summary["paper_rows"]):
        lines.append(f"| {r['strategy']} | {r['training_set_size']} | {r['percent_less']:.1f} | "
                     f"{r['percent_correct']:.1f} | {p['training_set_size']} | {p['percent_less']:.1f} | "
                     f"{p['percent_correct']:.1f} |")
    lines.append(f"\nSVM: sigma = {summary['sigma']} m (cross-validated accuracy by sigma: "
                 f"{summary['cv_accuracy_by_sigma']}), C = {summary['C']}. Capability map: "
                 f"{summary['capability_map_discarded_successes']} of {summary['capability_map_discarded']} "
                 f"discarded samples would have succeeded.")
    return "\n".join(lines)
