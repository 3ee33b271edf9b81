"""Free base heading against always facing the cup (beyond the paper), in a scenario of its own.

Both models get the same number of training trials, uniform in the Table I rectangle around
the scenario's cup: facing the cup (heading offset 0, the paper's controller), or with a
heading offset uniform in HEADING_RANGE. Each learns an RBF-SVM (:class:`PoseSvm`) and picks
its most confident pose; when facing the cup never succeeds, its goal is FIXED's. Both goals
are then tried with fresh seeds under a small belief uncertainty (HEADING_EVAL_VARIANCE), and
Fisher's exact test compares the success rates.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from arplace_drake import exploration
from arplace_drake.experiments.common import RunSettings, fisher, run_stored
from arplace_drake.goals import fixed_goal
from arplace_drake.learning.pose_svm import PoseSvm
from arplace_drake.learning.rbf import BoundaryError
from arplace_drake.packages import models_dir
from arplace_drake.scenario import ArplaceScenario, load_scenario
from arplace_drake.task import load_task
from arplace_drake.trials.seeds import trial_seeds
from arplace_drake.trials.spec import TrialSpec, specs_around

# Training trials per model and evaluation trials per goal, by profile.
HEADING_PROFILES = {"tiny": (60, 30), "demo": (300, 200), "full": (600, 400)}
HEADING_RANGE = (-0.2, 1.2)  # heading offsets tried, radians (counter-clockwise from facing)
HEADING_EVAL_VARIANCE = 0.0025  # belief variance of the evaluation trials, m^2 (sigma 5 cm)
MODELS = ("facing", "free")


@dataclasses.dataclass
class HeadingResult:
    """The free-heading comparison: a JSON-able summary, and the training data and models."""

    # rows (one per model), p_value, cup, table, ... (see :func:`run_heading`).
    summary: dict
    # Per model ("facing", "free"): training base positions relative to the cup, their
    # heading offsets and outcomes, and the fitted PoseSvm (absent when it could not be fitted).
    rel: dict
    heading: dict
    ok: dict
    models: dict
    # The task (arplace_drake.task.Task; None: the cup).
    task: object = None


def run_heading(run: RunSettings, *, scenario: ArplaceScenario | None = None) -> HeadingResult:
    """Free base heading against facing the cup (see the module docstring).

    Args:
        run: profile, seed, folders.
        scenario: an ArplaceScenario (default: ``models/scenarios/far_cup.yaml``, a cup 40 cm from the
            edge; for another task of the run, its training position farthest from the front edge).
    """
    run.check_profile(HEADING_PROFILES)
    if scenario is None and run.task.spec_name:
        far = max(run.task_positions, key=lambda p: p[1])
        scenario = load_scenario(robot=run.robot).with_task(run.task).with_cup(far)
    elif scenario is None:
        scenario = load_scenario(models_dir() / "scenarios" / "far_cup.yaml", robot=run.robot)
    task = load_task(scenario.task)
    n_train, n_eval = HEADING_PROFILES[run.profile]
    cup, table = [scenario.cup.x, scenario.cup.y], scenario.table
    config = run.exploration()
    arm, robot = run.robot.default_arm(scenario.arm), run.robot.spec_robot
    rng = np.random.default_rng(run.seed + 77)
    rel = {"facing": exploration.uniform(n_train, config, rng), "free": exploration.uniform(n_train, config, rng)}
    heading = {"facing": np.zeros(n_train), "free": rng.uniform(*HEADING_RANGE, n_train)}
    specs = []
    for k, name in enumerate(MODELS):
        base = specs_around(
            cup,
            rel[name],
            trial_seeds("heading", run.seed, n_train, block=k, part=0),
            table=table,
            arm=arm,
            robot=robot,
            task=task.spec_name,
        )
        specs += [dataclasses.replace(s, heading_offset=float(h)) for s, h in zip(base, heading[name])]
    results = run_stored(specs, run, run.tag(f"heading-{run.profile}"))
    ok = {
        "facing": np.array([r.success for r in results[:n_train]]),
        "free": np.array([r.success for r in results[n_train:]]),
    }
    o = task.X_WO(table, cup)[:2, 3]
    R = task.X_WS(table)[:2, :2]
    goals, models = {}, {}
    for name, headings in (("facing", [0.0]), ("free", np.arange(HEADING_RANGE[0], HEADING_RANGE[1] + 1e-9, 0.05))):
        X = np.column_stack([rel[name], heading[name]])
        try:
            models[name] = PoseSvm().fit(X, ok[name])
            pose, value = models[name].best_pose(config.lower, config.upper, headings)
            goals[name] = {
                "goal": (o + R @ pose[:2]).round(4).tolist(),
                "heading_offset": round(float(pose[2]), 3),
                "decision": round(value, 3),
                "rule": "most confident pose of the SVM",
            }
        except BoundaryError:  # every training trial had the same outcome
            none = not ok[name].any()
            goals[name] = {
                "goal": fixed_goal(cup, table, task=task).round(4).tolist(),
                "heading_offset": 0.0,
                "decision": None,
                "rule": f"FIXED (no training trial {'succeeded' if none else 'failed'})",
            }
    rows = []
    for k, name in enumerate(MODELS):
        g = goals[name]
        ev = [
            TrialSpec(
                cup_mean=list(cup),
                cup_cov=[HEADING_EVAL_VARIANCE, 0.0, 0.0, HEADING_EVAL_VARIANCE],
                base_goal=g["goal"],
                heading_offset=g["heading_offset"],
                table=table,
                arm=arm,
                seed=s,
                robot=robot,
                task=task.spec_name,
            )
            for s in trial_seeds("heading", run.seed, n_eval, block=k, part=1)
        ]
        res = run_stored(ev, run, run.tag(f"heading-{run.profile}-eval"))
        s = int(sum(r.success for r in res))
        rows.append(
            {
                "strategy": name,
                **g,
                "training_trials": n_train,
                "training_success_rate": round(float(ok[name].mean()), 3),
                "trials": n_eval,
                "successes": s,
                "success_rate": round(s / n_eval, 3),
            }
        )
    p = fisher((rows[1]["successes"], n_eval), (rows[0]["successes"], n_eval))
    summary = {
        "profile": run.profile,
        "seed": run.seed,
        "cup": cup,
        "table": dataclasses.asdict(table),
        "evaluation_variance": HEADING_EVAL_VARIANCE,
        "heading_range": list(HEADING_RANGE),
        "rows": rows,
        "p_value": p,
    }
    return HeadingResult(summary=summary, rel=rel, heading=heading, ok=ok, models=models, task=task)
