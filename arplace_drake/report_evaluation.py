"""The report's sections of the evaluations beyond the paper, as Markdown.

Table I over seeds, the map's calibration and the checks that it can fail, the FIXED sweep and
the free heading; :mod:`arplace_drake.report` puts them into the report.
"""

from __future__ import annotations


def format_table1_seeds(summary: dict) -> str:
    """Table I over several seeds (``arplace experiment table1 --seeds``), as Markdown: mean +- sd."""
    lines = [
        f"Table I over seeds {', '.join(map(str, summary['seeds']))} ({summary['profile']} profile)",
        "",
        "| strategy | training set (mean) | % less | % correct |",
        "| --- | --- | --- | --- |",
    ]
    lines += [
        f"| {r['strategy']} | {r['training_set_size_mean']:.0f} | {r['percent_less_mean']:.1f} +- "
        f"{r['percent_less_sd']:.1f} | {r['percent_correct_mean']:.1f} +- {r['percent_correct_sd']:.1f} |"
        for r in summary["rows"]
    ]
    return "\n".join(lines)


def calibration_check_lines(summary: dict) -> list[str]:
    """Can the measurement tell? The calibrated map's ECE against its null, smoothed ECE, Spiegelhalter's test."""
    if "random_cells" not in summary:
        return []
    lines = [
        "| calibrated map | trials | ECE | null ECE: median | 95th pct. | smoothed ECE (95 % CI) | Spiegelhalter p |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key, label in (("random_cells", "random cells"), ("chosen_goals", "chosen goals")):
        groups = [("all", summary[key]), *summary[key]["by_covariance"].items()]
        for name, c in groups:
            lo, hi = c["smooth_ece_ci"]
            lines.append(
                f"| {label}, {name} | {c['trials']} | {c['expected_calibration_error']:.3f} | "
                f"{c['null_ece_median']:.3f} | {c['null_ece_p95']:.3f} | {c['smooth_ece']:.3f} ({lo:.3f}-{hi:.3f}) | "
                f"{c['calibration_test_p']:.3f} |"
            )
    return lines + [
        "",
        "The null ECE is what a perfectly calibrated map would read on these predictions and this many trials "
        "(outcomes drawn from the map's own predictions); an ECE above its 95th percentile, or a small "
        "Spiegelhalter p, is evidence of miscalibration.",
        "",
    ]


def format_calibration(summary: dict) -> str:
    """The calibration measured: today's map against the calibrated one, as Markdown."""
    base = summary["baseline"]
    keys = (
        ("expected_calibration_error", "ECE, random cells"),
        ("brier_score", "Brier score, random cells"),
        ("goal_expected_calibration_error", "ECE, chosen goals"),
        ("goal_brier_score", "Brier score, chosen goals"),
        ("max_cell_gap", "largest gap at Table II's cells"),
    )
    lines = ["| | calibrated map | the paper's map (100 pseudo-random draws, raw share) |", "| --- | --- | --- |"]
    lines += [f"| {label} | {summary[k]:.3f} | {base[k]:.3f} |" for k, label in keys]
    lines += [
        "",
        f"{summary['trials']} trials at random cells, {summary['goal_trials']} at chosen goals, "
        f"{summary['table2_cells'][0]['trials']} per Table II cell and map; all held out from the calibration "
        f"(fitted on {summary['calibration']['n_cell']} and {summary['calibration']['n_goal']} trials of its "
        f"own, blur {summary['calibration']['blur']} m).",
        "",
        *calibration_check_lines(summary),
        "| cup | C | calibrated: reported | realized | paper's map: reported | realized | draws beyond range |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {c['cup']} | {c['covariance']:.2f} | {c['calibrated_reported']:.2f} | "
        f"{c['calibrated_realized']:.2f} | {c['baseline_reported']:.2f} | {c['baseline_realized']:.2f} | "
        f"{100 * c['calibrated_clipped_share']:.0f} % |"
        for c in summary["table2_cells"]
    ]
    return "\n".join(lines)


def format_fixed_sweep(summary: dict) -> str:
    """The FIXED sweep's headline, as Markdown."""
    lines = [
        "| C | ARPLACE | best FIXED (offset) | ARPLACE - best | offsets ARPLACE beats |",
        "| --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {s['covariance']:.2f} | {100 * s['arplace']:.0f} % | {100 * s['best_fixed']:.0f} % "
        f"({s['best_fixed_offset'][0]:+.2f}, {s['best_fixed_offset'][1]:+.2f}) | "
        f"{100 * s['arplace_minus_best_fixed']:+.0f} points | {100 * s['share_of_offsets_arplace_beats']:.0f} % "
        f"of {s['offsets']} |"
        for s in summary["summary"]
    ]
    lines.append(
        f"\n{summary['summary'][0]['trials_per_offset']} trials per offset and covariance over the cups "
        f"{summary['cups']}, the same seeds for every offset and for ARPLACE."
    )
    return "\n".join(lines)


def format_heading(summary: dict) -> str:
    """The free-heading comparison as Markdown."""
    lines = [
        "| base heading | goal | heading offset | chosen by | training successes | successes | rate |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in summary["rows"]:
        lines.append(
            f"| {r['strategy']} | {r['goal']} | {r['heading_offset']:.2f} rad | {r['rule']} | "
            f"{100 * r['training_success_rate']:.1f} % of {r['training_trials']} | "
            f"{r['successes']}/{r['trials']} | {r['success_rate']:.2f} |"
        )
    lines.append(
        f"\nCup {summary['cup']} on the table top; evaluation trials with belief variance "
        f"{summary['evaluation_variance']} m^2; Fisher's exact test, free against facing: "
        f"p = {summary['p_value']:.2g}."
    )
    return "\n".join(lines)
