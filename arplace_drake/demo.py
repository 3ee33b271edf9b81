"""``arplace demo``: the main job, stage by stage, and the report.

Stages (each cached under the output folder, keyed by what made it):

1. the capability map (out/capmap.npz; built once per arm model and config, kept by its hash
   in the cache folder and copied from there);
2. human demonstrations (out/humans/seed-N/*.csv; simulated once) and their places;
3. Table I: trials of the exploration strategies (out/trials.sqlite; a trial is never run
   twice), SVM boundaries and learning curves;
4. Table II: the PDM over the Default boundaries with its map calibration (out/pdm.npz), its
   generalisation, and ARPLACE against FIXED (a priori, and tuned) under three belief
   covariances (trials in the same store);
5. the map's calibration measured on held-out trials (reliability diagram);
6. FIXED at a grid of offsets against ARPLACE;
7. one recorded ARPLACE trial over its probability map, as a Meshcat HTML file, and the same
   cup as one closed-loop episode in contact simulation (out/episode.html);
8. beyond the paper: free base heading against facing the cup (the far-cup scenario);

then out/report.md, out/report.html and out/summary.json.
"""

from __future__ import annotations

import json
import time

import numpy as np

from arplace_drake import humans
from arplace_drake.config import TablePose
from arplace_drake.experiments import (
    RunSettings,
    fit_arplace_model,
    run_calibration,
    run_fixed_sweep,
    run_heading,
    run_table1,
    run_table2,
)
from arplace_drake.files import atomic_write
from arplace_drake.report import format_table1, format_table2, write_report
from arplace_drake.report_evaluation import format_calibration, format_fixed_sweep, format_heading
from arplace_drake.scenario import load_scenario
from arplace_drake.systems import EpisodeConfig, EpisodeResult
from arplace_drake.systems.diagrams import run as run_fetch
from arplace_drake.trials import TrialRunner, TrialSpec
from arplace_drake.viz import evaluation, plots
from arplace_drake.viz.meshcat import (
    MakeMeshcat,
    RecordCapabilityMapHtml,
    RecordTrialHtml,
)

# The recorded ARPLACE trial: the middle Table II cup (the task's second test position) at this
# belief variance (m^2).
RECORDED_VARIANCE = 0.01


def run_demo(run: RunSettings) -> dict:
    """Runs the main job into ``run.out_dir``; returns the summary (also in summary.json)."""
    out = run.out_dir
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    say = (lambda *a: None) if run.quiet else (lambda *a: print(*a, flush=True))
    figures = {}

    # 1. Capability map.
    cmap = run.capmap()
    info = cmap.info()
    say(f"capability map: {info['voxels']} voxels, D_max {info['d_max']:.0f} %, built in {info['build_seconds']:.1f} s")
    figures["fig6"] = plots.plot_capability_slices(cmap, out / "fig6_capability_slices.png")
    task = run.task
    sc = demo_scenario(run)
    X_WO, X_WS = task.X_WO(sc.table, (sc.cup.x, sc.cup.y)), task.X_WS(sc.table)
    grid = cmap.base_placements(X_WO, run.robot.arm(run.robot.default_arm(sc.arm)).X_BA, task.X_OT)
    figures["fig7"] = plots.plot_base_placements(
        grid,
        X_WO,
        X_WS,
        out / "fig7_base_placements.png",
        clearance=run.robot.description.base.footprint.front(),
        task=task,
    )
    RecordCapabilityMapHtml(cmap, sc, out / "capmap_spheres.html", robot=run.robot, arm=sc.arm, host=run.meshcat_host)

    # 2. Human demonstrations.
    tracks, events = humans.load_or_simulate(
        out / "humans" / (f"seed-{run.seed}" + (f"-{task.name}" if task.spec_name else "")),
        humans.DemonstrationConfig.for_task(task, random_seed=run.seed),
    )
    model = humans.HumanPlaceModel().fit(tracks, events)
    attributed = sum(s is not None for _, s in model.attributions_)
    say(
        f"human data: {len(model.places_)} places ({len(model.action_places)} with actions), "
        f"{attributed}/{len(events)} events attributed"
    )
    figures["fig8"] = plots.plot_human_places(
        model, task.X_WS(TablePose()), out / "fig8_human_places.png", cups=run.task_positions, task=task
    )

    # 3. Table I.
    first = run_table1(run, capmap=cmap, human_model=model)
    for p in plots.plot_exploration(first, out):
        figures[p.stem] = p
    t1 = first.summary
    say("Table I:\n" + format_table1(t1))

    # 4. Table II, with the calibrated ARPLACE model.
    arplace_model = fit_arplace_model(run, first)
    second = run_table2(run, table1_result=first, model=arplace_model, capmap=cmap)
    arplace_model.save(out / "pdm.npz")
    for p in plots.plot_arplace(second, out):
        figures[p.stem] = p
    t2 = second.summary
    say("Table II:\n" + format_table2(t2))

    # 5. The map's calibration, measured.
    calibration = run_calibration(run, arplace_model)
    figures["fig_calibration"] = evaluation.plot_reliability(calibration, out / "fig_calibration.png")
    say("Calibration:\n" + format_calibration(calibration.summary))

    # 6. FIXED at a grid of offsets.
    sweep = run_fixed_sweep(
        run, arplace_model, fixed_offset=t2["fixed_offset"], fixed_tuned_offset=t2["fixed_tuned_offset"]
    )
    figures["fig_fixed_sweep"] = evaluation.plot_fixed_sweep(sweep, out / "fig_fixed_sweep.png")
    say("FIXED sweep:\n" + format_fixed_sweep(sweep.summary))

    # 7. One ARPLACE trial, recorded over its map.
    recorded_cup = run.test_positions[min(1, len(run.test_positions) - 1)]
    row = second.row(recorded_cup, RECORDED_VARIANCE, "arplace")
    var = row["covariance"]
    spec = TrialSpec(
        cup_mean=list(row["cup"]),
        cup_cov=[var, 0.0, 0.0, var],
        base_goal=row["goal"],
        seed=run.seed,
        arm=row["arm"],
        robot=run.robot.spec_robot,
        task=task.spec_name,
    )
    trial = TrialRunner(robot=run.robot, task=task).run(spec)
    RecordTrialHtml(
        spec,
        trial,
        out / "trial.html",
        probability_map=second.map_of(recorded_cup, RECORDED_VARIANCE),
        host=run.meshcat_host,
    )
    say(f"recorded ARPLACE trial: {trial.outcome.value} ({trial.detail}) -> {out / 'trial.html'}")
    episode = record_episode(run, arplace_model, trial.cup_true, row["arm"], out / "episode.html", recorded_cup)
    say(f"recorded closed-loop episode: {episode.outcome} ({episode.detail}) -> {out / 'episode.html'}")

    # 8. Free heading.
    free = run_heading(run)
    figures["fig_heading"] = evaluation.plot_heading(free, out / "fig_heading.png")
    heading = free.summary
    say("Free heading:\n" + format_heading(heading))

    summary = {
        "profile": run.profile,
        "seed": run.seed,
        "robot": run.robot.name,
        "task": run.task.name,
        "seconds": round(time.perf_counter() - t0, 1),
        "stages": run.stage_times(),
        "capability_map": {k: info[k] for k in ("voxels", "voxel_size", "voxels_reachable", "d_max", "build_seconds")},
        "human_places": len(model.places_),
        "human_action_places": len(model.action_places),
        "table1": {
            k: t1[k]
            for k in (
                "rows",
                "paper_rows",
                "sigma",
                "C",
                "capability_map_discarded",
                "capability_map_discarded_successes",
                "cv_accuracy_by_sigma",
            )
        },
        "table2": t2,
        "calibration": calibration.summary,
        "fixed_sweep": sweep.summary,
        "heading": heading,
        "trial": {
            "outcome": trial.outcome.value,
            "detail": trial.detail,
            "html": str(out / "trial.html"),
            "cup": row["cup"],
            "covariance": var,
            "goal": row["goal"],
        },
        "episode": {k: getattr(episode, k) for k in ("outcome", "detail", "goal", "estimate", "sim_seconds")}
        | {"html": str(out / "episode.html"), "true_cup": list(trial.cup_true)},
        "figures": {k: str(v) for k, v in figures.items()},
    }
    write_report(summary, out)
    atomic_write(out / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())
    return summary


def demo_scenario(run: RunSettings):
    """The default scenario with the run's robot and task (a task's object at its ``object_at``)."""
    sc = load_scenario(robot=run.robot)
    if not run.task.spec_name:
        return sc
    return sc.with_task(run.task).with_cup(run.task.description.object_at)


def record_episode(run, model, true_cup, arm: str, path, cup_mean) -> EpisodeResult:
    """The recorded trial's cup and belief as one closed-loop episode (systems/diagrams.py), saved as HTML."""
    cov = np.diag([RECORDED_VARIANCE, RECORDED_VARIANCE])
    sc = demo_scenario(run).with_cup(true_cup).with_belief(cup_mean, cov)
    return run_fetch(
        scenario=sc,
        model=model,
        config=EpisodeConfig(arm=arm, seed=run.seed),
        seed=run.seed,
        meshcat=MakeMeshcat(run.meshcat_host),
        html=path,
    )
