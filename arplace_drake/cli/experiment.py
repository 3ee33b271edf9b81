"""``arplace experiment table1|table2|calibration|fixed-sweep|heading``."""

from __future__ import annotations

import argparse
import json
import pathlib

from arplace_drake.cli.common import HelpFormatter, add_run_options, print_json, run_settings, seed_range

EPILOG = """examples:
  arplace experiment table1                       demo profile (12 x 150 training, 12 x 75 test trials)
  arplace experiment table1 --profile full        the paper's scale (12 x 300 and 12 x 150)
  arplace experiment table1 --json --seed 3       one JSON object with the rows
  arplace experiment table2                       ARPLACE against FIXED, 60 kinematic trials per cell
  arplace experiment table2 --profile full        400 physics trials per cell (hours on 2 cores)
  arplace experiment calibration --json           the map's probabilities against held-out trials
  arplace experiment fixed-sweep                  FIXED at a grid of offsets against ARPLACE
  arplace experiment heading                      free base heading against facing the cup (far cup)
  arplace experiment heading --scenario my.yaml   the same for your own table and cup
"""


def _add(es, name: str, help: str, func, description: str | None = None) -> argparse.ArgumentParser:
    """An experiment subcommand with the options every experiment has."""
    p = es.add_parser(name, help=help, description=description, epilog=EPILOG, formatter_class=HelpFormatter)
    add_run_options(p)
    p.set_defaults(func=func)
    return p


def add_parser(sub) -> None:
    """Adds the ``experiment`` commands."""
    e = sub.add_parser(
        "experiment",
        help="the paper's experiments (Tables I and II) and beyond",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    es = e.add_subparsers(dest="experiment", required=True)
    t = _add(es, "table1", "exploration strategies: training set size and accuracy", _table1)
    t.add_argument("--sigma", type=float, help="SVM kernel width, m (none given: cross-validated)")
    t.add_argument(
        "--seeds",
        type=seed_range,
        help="run Table I for each of these seeds (A-B or A,B,...; instead of --seed) and report each "
        "strategy's %% less and %% correct as mean and standard deviation over them",
    )
    t2 = _add(
        es,
        "table2",
        "ARPLACE against FIXED under cup uncertainty",
        _table2,
        "Fits the PDM to the Default strategy's Table I boundaries (same profile and seed; run or reused "
        "from the store) and calibrates its map on trials of its own, writes it to <out>/pdm.npz, then runs "
        "the 3 cups x 3 covariances x {ARPLACE, FIXED a priori, FIXED tuned, two-arm ARPLACE, turned "
        "ARPLACE} trials (FIXED tuned and two-arm ARPLACE for the B21 only).",
    )
    t2.add_argument(
        "--judge",
        choices=["kinematic", "physics"],
        help="judge of the trials (none given: the profile's; physics for full)",
    )
    c = _add(
        es,
        "calibration",
        "the ARPLACE map's probabilities against held-out trials",
        _calibration,
        "Fits (or reuses) the calibrated PDM as table2 does, then measures the map on fresh trials at random "
        "cells, at the goals the selector picks and at Table II's cells, beside the paper's uncalibrated map.",
    )
    c.add_argument(
        "--heldout",
        type=int,
        metavar="N",
        help="random-cell and chosen-goal trials in all, in the profile's proportions (none given: the "
        "profile's: 200 + 60 tiny, 2000 + 800 demo, 4000 + 1600 full); the model is still the profile's",
    )
    c.add_argument(
        "--fit-trials",
        type=int,
        metavar="N",
        help="the map calibration's own fit trials in all, in the profile's proportions (none given: the "
        "profile's: 120 + 60 tiny, 1000 + 1600 demo, 2000 + 3200 full); the PDM is still the profile's",
    )
    _add(
        es,
        "fixed-sweep",
        "FIXED at a grid of offsets against ARPLACE",
        _fixed_sweep,
        "FIXED at depths 0.45-0.80 m and lateral shifts -0.25..0.25 m from the believed cup, at Table II's cups "
        "and C = 0.01 and 0.04, against ARPLACE with the same cups and trial seeds.",
    )
    h = _add(
        es,
        "heading",
        "free base heading against facing the cup (beyond the paper)",
        _heading,
        "Learns where to stand with the heading free and with the base facing the cup, from the same "
        "number of trials, and compares the goals each picks.",
    )
    h.add_argument("--scenario", type=pathlib.Path, help="scenario YAML (none given: models/scenarios/far_cup.yaml)")


def _finish(args, run, result, figures, name: str, fmt) -> int:
    """Writes <out>/<name>.json and prints the result's summary (Markdown, JSON, or nothing).

    The summary also holds the stages the run went through, with their wall and CPU-seconds.
    """
    summary = {**result.summary, "figures": [str(p) for p in figures], "stages": run.stage_times()}
    return _write_summary(args, summary, name, fmt)


def _write_summary(args, summary: dict, name: str, fmt) -> int:
    """Writes <out>/<name>.json and prints the summary (Markdown by ``fmt``, JSON, or nothing)."""
    from arplace_drake.files import atomic_write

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

    run = run_settings(args)
    if args.seeds:
        return _table1_seeds(args, run)
    result = run_table1(run, sigma=args.sigma)
    return _finish(args, run, result, plot_exploration(result, args.out), f"table1_{args.profile}", format_table1)


def _table1_seeds(args, run) -> int:
    """Table I for each seed of --seeds, into one store: the rows as mean and sd, every seed's learning curves.

    The exploration figures are the first seed's; ``fig9d_learning_curves_by_seed.png`` has every seed's.
    """
    import dataclasses

    from arplace_drake.experiments import run_table1
    from arplace_drake.experiments.table1 import summarise_seeds
    from arplace_drake.report_evaluation import format_table1_seeds
    from arplace_drake.viz.plots import plot_exploration, plot_learning_curves_by_seed

    results = [run_table1(dataclasses.replace(run, seed=s, stages=0), sigma=args.sigma) for s in args.seeds]
    summary = {**summarise_seeds([r.summary for r in results]), "robot": run.robot.name}
    figures = plot_exploration(results[0], args.out)
    figures.append(plot_learning_curves_by_seed(summary, args.out / "fig9d_learning_curves_by_seed.png"))
    summary["figures"] = [str(p) for p in figures]
    return _write_summary(
        args, summary, f"table1_{args.profile}_seeds_{args.seeds[0]}-{args.seeds[-1]}", format_table1_seeds
    )


def _table2(args) -> int:
    from arplace_drake.experiments import run_table2
    from arplace_drake.report import format_table2
    from arplace_drake.viz.plots import plot_arplace

    run = run_settings(args)
    result = run_table2(run, judge=args.judge)
    result.model.save(args.out / "pdm.npz")
    return _finish(
        args,
        run,
        result,
        [args.out / "pdm.npz", *plot_arplace(result, args.out)],
        f"table2_{args.profile}_{result.summary['judge']}",
        format_table2,
    )


def _model(args):
    """The run's settings and its calibrated ARPLACE model.

    The run's settings and its calibrated ARPLACE model (the Table I trials and the
    calibration's are read back from the store when they exist; ``--fit-trials`` where the
    command has it sizes the calibration's).
    """
    from arplace_drake.experiments import fit_arplace_model, run_table1

    run = run_settings(args)
    return run, fit_arplace_model(run, run_table1(run), fit_trials=getattr(args, "fit_trials", None))


def _calibration(args) -> int:
    from arplace_drake.experiments import run_calibration
    from arplace_drake.experiments.calibration import heldout_sizes
    from arplace_drake.experiments.model import fit_sizes
    from arplace_drake.report_evaluation import format_calibration
    from arplace_drake.viz.evaluation import plot_reliability

    heldout_sizes(args.profile, args.heldout)  # refuse a bad --heldout or --fit-trials before any trial runs
    fit_sizes(args.profile, args.fit_trials)
    run, model = _model(args)
    result = run_calibration(run, model, heldout=args.heldout)
    return _finish(
        args,
        run,
        result,
        [plot_reliability(result, args.out / "fig_calibration.png")],
        f"calibration_{args.profile}",
        format_calibration,
    )


def _fixed_sweep(args) -> int:
    from arplace_drake.experiments import run_fixed_sweep
    from arplace_drake.goals import FIXED_TUNED_OFFSET, robot_fixed_offset
    from arplace_drake.report_evaluation import format_fixed_sweep
    from arplace_drake.viz.evaluation import plot_fixed_sweep

    run, model = _model(args)
    offset, _ = robot_fixed_offset(run.capmap(), run.robot, task=run.task)
    tuned = FIXED_TUNED_OFFSET if run.robot.is_default and not run.task.spec_name else None
    result = run_fixed_sweep(run, model, fixed_offset=offset, fixed_tuned_offset=tuned)
    return _finish(
        args,
        run,
        result,
        [plot_fixed_sweep(result, args.out / "fig_fixed_sweep.png")],
        f"fixed_sweep_{args.profile}",
        format_fixed_sweep,
    )


def _heading(args) -> int:
    from arplace_drake.experiments import run_heading
    from arplace_drake.report_evaluation import format_heading
    from arplace_drake.scenario import load_scenario
    from arplace_drake.viz.evaluation import plot_heading

    run = run_settings(args)
    result = run_heading(run, scenario=load_scenario(args.scenario, robot=run.robot) if args.scenario else None)
    return _finish(
        args,
        run,
        result,
        [plot_heading(result, args.out / "fig_heading.png")],
        f"heading_{args.profile}",
        format_heading,
    )
