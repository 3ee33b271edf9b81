"""The report of the main job.

The report: Table I, Table II and the free-heading comparison as Markdown, and the
report files (``report.md`` and ``report.html``) of the main job.
"""

from __future__ import annotations

import html
import pathlib
import re

from arplace_drake.files import atomic_write
from arplace_drake.report_evaluation import format_calibration, format_fixed_sweep, format_heading


def format_table1(summary: dict) -> str:
    """Table I next to the paper's numbers, as Markdown."""
    lines = [
        "| strategy | training set | % less | % correct | paper: training set | % less | % correct |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    paper = {p["strategy"]: p for p in summary["paper_rows"]}
    for r in summary["rows"]:
        p = paper.get(r["strategy"])
        theirs = (
            f"{p['training_set_size']} | {p['percent_less']:.1f} | {p['percent_correct']:.1f}"
            if p
            else "not in the paper | | "
        )
        lines.append(
            f"| {r['strategy']} | {r['training_set_size']} | {r['percent_less']:.1f} | "
            f"{r['percent_correct']:.1f} | {theirs} |"
        )
    lines.append(
        f"\nSVM: sigma = {summary['sigma']} m, chosen by 5-fold cross-validation on this profile's "
        f"Default trials (accuracy by sigma: {summary['cv_accuracy_by_sigma']}; the width that fits "
        f"depends on how densely a profile samples, so the full profile's differs), C = {summary['C']}. "
        f"Capability map: "
        f"{summary['capability_map_discarded_successes']} of {summary['capability_map_discarded']} "
        f"discarded samples would have succeeded."
    )
    return "\n".join(lines)


def _p(p: float) -> str:
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def format_table2(summary: dict) -> str:
    """Table II (success rate per covariance, over the three cups) next to the paper's, as Markdown."""
    paper = summary["paper"]
    head = " | ".join(f"C = {s['covariance']:.2f}" for s in summary["summary"])
    lines = [f"| | {head} |", "| --- |" + " --- |" * len(summary["summary"])]

    def rates(strategy: str, label: str, paper_key: str | None = None) -> None:
        if strategy not in summary["summary"][0]:
            return
        cells = " | ".join(
            f"{100 * s[strategy]:.0f} %" + (f" (paper {p} %)" if paper_key else "")
            for s, p in zip(summary["summary"], paper[paper_key] if paper_key else [None] * 3)
        )
        lines.append(f"| {label} | {cells} |")

    def test(key: str, label: str, with_paper: bool = False) -> None:
        if key not in summary["summary"][0]:
            return
        cells = " | ".join(
            f"p {_p(s[key])}" + (f" (paper p {p})" if with_paper else "")
            for s, p in zip(summary["summary"], paper["p"])
        )
        lines.append(f"| {label} | {cells} |")

    off, tuned = summary["fixed_offset"], summary["fixed_tuned_offset"]
    rates("arplace", "ARPLACE", "arplace")
    rates("fixed", f"FIXED, a priori (offset {off[0]:+.3f}, {off[1]:+.3f} m)", "fixed")
    test("p_value", "ARPLACE vs FIXED, Fisher's exact test", with_paper=True)
    if tuned is not None:
        rates(
            "fixed_tuned",
            f"FIXED tuned on the learnt region (offset {tuned[0]:+.2f}, {tuned[1]:+.2f} m; not a baseline)",
        )
    test("p_value_tuned", "ARPLACE vs FIXED tuned, Fisher's exact test")
    rates("reachability_only", "reachability only: the best inverse-reachability cell for the mean pose (no trial)")
    test("p_value_reachability", "ARPLACE vs reachability only, Fisher's exact test")
    rates("arplace_both_arms", "ARPLACE, both arms (not in the paper)")
    test("p_value_both_arms", "both arms vs one arm, Fisher's exact test")
    rates("arplace_turned", f"ARPLACE, base turned {summary['turn']['chosen']:g} rad (not in the paper)")
    test("p_value_turned", "turned ARPLACE vs FIXED, Fisher's exact test")
    rule = summary["fixed_offset_rule"]
    lines += [
        "",
        f"FIXED a priori: of the {rule['candidates']} base positions (2.5 cm grid, facing the cup) from "
        f"which the capability map reaches the side grasp and its pre-grasp, the one where the grasp lies in the "
        f"most dexterous region (reachability index D = {rule['reachability_index']:.0f} %), then moved back to "
        f"{summary.get('fixed_edge_clearance', 0.3):.2f} m from the table's edge (farther where the robot, turned "
        f"to face the cup, reaches farther); no trial was used."
        + (
            " FIXED tuned is the offset this project first used, placed after the learnt region had been seen."
            if "fixed_tuned" in summary["strategies"]
            else ""
        ),
        "",
    ]
    lines += [
        "",
        f"{summary['summary'][0]['trials_per_cell']} trials per strategy and covariance "
        f"({summary['judge']} judge), over the cups {summary['cups']}.",
        "",
        f"The turn was chosen as the heading offset with the largest success region for the cup "
        f"{summary['turn']['cup']}: success shares {summary['turn']['success_share']} at "
        f"{summary['turn']['candidates']} rad.",
        "",
        "| cup | C | strategy | arm | heading | goal | map says | draws beyond the PDM's range | successes | rate |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in summary["rows"]:
        lines.append(
            f"| {r['cup']} | {r['covariance']:.2f} | {r['strategy']} | {r['arm']} | {r['heading_offset']:g} | "
            f"{r['goal']} | {r['map_probability']:.2f}{'' if r['map_calibrated'] else ' (share)'} | "
            f"{100 * r['map_clipped_share']:.0f} % | {r['successes']}/{r['trials']} | "
            f"{r['success_rate']:.2f} |"
        )
    lines += [
        "",
        '"map says" is the calibrated success probability of the map the strategy used (for a goal the '
        "map's selector chose, its goal calibration; \"(share)\": an uncalibrated map's share of draws). Where "
        "many draws lie beyond the PDM's training range, their boundaries are the nearest trained cup's, so "
        "there the map extrapolates.",
    ]
    pdm, g = summary["pdm"], summary["generalisation"]
    loo = g["leave_one_out"]
    lines += [
        "",
        f"PDM: {pdm['n_modes']} modes kept, explained variance per mode {pdm['explained_variance']}, "
        f"|correlation| of each kept mode with (cup x, cup y) {pdm['correlations']}.",
        "",
        f"Generalisation: leave-one-out over the 12 cups, the PDM of the other 11 classifies the left-out "
        f"cup's test trials {loo['pdm_percent_correct']:.1f} % correctly, one SVM over the other 11 cups' "
        f"trials with the cup's position as input (pooled) {loo['pooled_percent_correct']:.1f} %, that cup's "
        f"own SVM {loo['svm_percent_correct']:.1f} %. Off the training grid:",
        "",
        "| cup | trials | PDM % correct | pooled SVM % correct | SVM trained there % correct |",
        "| --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {o['cup']} | {o['trials']} | {o['pdm_percent_correct']:.1f} | {o['pooled_percent_correct']:.1f} "
        f"| {o['svm_percent_correct']:.1f} |"
        for o in g["off_grid"]
    ]
    return "\n".join(lines)


def capability_map_lines(cmap: dict) -> list[str]:
    """The report's lines on the capability map, from its ``info()``."""
    return [
        f"{cmap['voxels']} voxels of {cmap['voxel_size'] * 100:g} cm, {cmap['voxels_reachable']} with a reachable "
        f"sphere point; D_max = {cmap['d_max']:.0f} % (the paper's arm: 52 %). Built in {cmap['build_seconds']} s."
    ]


def write_report(summary: dict, out: pathlib.Path) -> None:
    """Writes out/report.md and out/report.html from the main job's summary."""
    t1 = summary["table1"]
    cmap = summary["capability_map"]
    lines = [
        "# arplace-drake report",
        "",
        f"Profile `{summary['profile']}`, seed {summary['seed']}; made by "
        f"`arplace demo --profile {summary['profile']}` "
        f"in {summary['seconds']} s.",
        "",
        "## Capability map (§III)",
        "",
        *capability_map_lines(cmap),
        "",
        "![Fig. 6](fig6_capability_slices.png)",
        "",
        "![Fig. 7](fig7_base_placements.png)",
        "",
        "Reachability spheres in Meshcat: [capmap_spheres.html](capmap_spheres.html).",
        "",
        "## Human demonstrations (§IV)",
        "",
        f"{summary['human_places']} places found, {summary['human_action_places']} where objects were handled.",
        "",
        "![Fig. 8](fig8_human_places.png)",
        "",
        "## Table I: exploration strategies (§V)",
        "",
        format_table1({**t1, "rows": t1["rows"], "paper_rows": t1["paper_rows"]}),
        "",
        "![Fig. 9 a-c](fig9abc_exploration.png)",
        "",
        "![Fig. 9 d](fig9d_learning_curves.png)",
        "",
        "![Fig. 10](fig10_human_distance.png)",
        "",
        "## Table II: ARPLACE against FIXED (§VI)",
        "",
        format_table2(summary["table2"]),
        "",
        "![Fig. 11](fig11_boundaries.png)",
        "",
        "![Fig. 12](fig12_arplace.png)",
        "",
        "## Is the map's probability the success rate? (beyond the paper)",
        "",
        "The map's value is calibrated on trials of its own (a cell's value on random goals; the chosen goal's "
        "value on goals the selector chose, since the best of many near-equal cells is biased upwards) and "
        "measured here on fresh ones, beside the paper's map (100 pseudo-random draws, the raw share).",
        "",
        format_calibration(summary["calibration"]),
        "",
        "![Reliability diagram](fig_calibration.png)",
        "",
        "## FIXED at a grid of offsets (beyond the paper)",
        "",
        "How good is the best fixed offset an oracle could pick, and where does ARPLACE, untuned, stand?",
        "",
        format_fixed_sweep(summary["fixed_sweep"]),
        "",
        "![FIXED sweep](fig_fixed_sweep.png)",
        "",
        "## Beyond the paper: free base heading",
        "",
        "The paper's controller always faces the cup. The arm sits off the base's centre line, so turning the "
        "base moves the shoulder towards or away from the cup: with the heading learnt too (an SVM over "
        "(dx, dy, heading)), the goal selector picks a pose the cup-facing model cannot offer. Scenario "
        "`models/scenarios/far_cup.yaml`: the cup 40 cm in from the edge.",
        "",
        format_heading(summary["heading"]),
        "",
        "![Free heading](fig_heading.png)",
        "",
        "## An ARPLACE trial in Meshcat",
        "",
        f"[trial.html](trial.html): cup {summary['trial']['cup']} believed with C = {summary['trial']['covariance']} "
        f"m^2, the base goes to {summary['trial']['goal']} (the map's best cell, drawn on the floor): "
        f"{summary['trial']['outcome']} ({summary['trial']['detail']}).",
        "",
    ]
    if "episode" in summary:
        e = summary["episode"]
        lines += [
            "## The same cup as one closed-loop episode",
            "",
            f"[episode.html](episode.html): one Drake diagram (`MakeArplaceEpisode`): the contact simulation, "
            f"the camera and the Kalman localiser in the loop, the ARPLACE map and its goal selector, and a "
            f"supervisor that drives, looks again, turns, reaches, closes and lifts. The goal "
            f"{[round(v, 3) for v in e['goal'] or []]}; after {e['sim_seconds']:.1f} simulated seconds: "
            f"{e['outcome']} ({e['detail']}).",
            "",
        ]
    md = "\n".join(lines)
    atomic_write(out / "report.md", md.encode())
    atomic_write(out / "report.html", markdown_to_html(md).encode())


def markdown_to_html(md: str) -> str:
    """The few Markdown forms the report uses, as HTML (no dependency)."""
    body, table = [], []

    def flush():
        if table:
            rows = [r for r in table if not set(r.replace("|", "").strip()) <= set("- ")]
            cells = [[html.escape(c.strip()) for c in r.strip().strip("|").split("|")] for r in rows]
            body.append(
                "<table border=1 cellpadding=4><tr>"
                + "".join(f"<th>{c}</th>" for c in cells[0])
                + "</tr>"
                + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in cells[1:])
                + "</table>"
            )
            table.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if line.startswith("#"):
            n = len(line) - len(line.lstrip("#"))
            body.append(f"<h{n}>{html.escape(line[n:].strip())}</h{n}>")
        elif line.startswith("!["):
            m = re.match(r"!\[(.*)\]\((.*)\)", line)
            body.append(f'<p><img src="{m.group(2)}" alt="{html.escape(m.group(1))}" style="max-width:100%"></p>')
        elif line.strip():
            text = html.escape(line)
            text = re.sub(r"\[(.+?)\]\((.+?)\)", r'<a href="\2">\1</a>', text)
            text = re.sub(r"`(.+?)`", r"<code>\1</code>", text)
            body.append(f"<p>{text}</p>")
    flush()
    return (
        "<!doctype html><html><head><meta charset=utf-8><title>arplace-drake report</title></head><body>"
        + "\n".join(body)
        + "</body></html>\n"
    )
