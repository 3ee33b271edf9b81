"""Table I (§VII-a): the exploration strategies' training set sizes and accuracies.

For each of the 12 training cups the Default strategy's uniform base samples are tried
(training and test trials); each strategy then picks, from the training samples in their
order, those it would have tried, and an SVM boundary fitted to its picks classifies the
test trials. The strategies: Default, CapabilityMap, HumanData (the paper's) and Active
(beyond the paper). The two that filter by the capability map predict failure where the map
says the cup is out of reach (§V-A: "the discarded positions do not influence the
classification boundary"); the SVM never saw a sample there. For the B21 this changes no
prediction (the SVM already predicts failure there); for a robot whose rectangle is large
against its success region it keeps the SVM from extrapolating success into the discarded area.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from arplace_drake import exploration
from arplace_drake.capability_map import CapabilityMap
from arplace_drake.config import TablePose
from arplace_drake.experiments.common import ExperimentError, RunSettings, run_stored
from arplace_drake.goals import reachability_scores
from arplace_drake.grid import Grid2D
from arplace_drake.humans import DemonstrationConfig, HumanPlaceModel, simulate
from arplace_drake.learning.rbf import BoundaryError, fit_or_constant
from arplace_drake.learning.svm_boundary import PAPER, SvmBoundary
from arplace_drake.trials.seeds import trial_seeds
from arplace_drake.trials.spec import TrialSpec, specs_around

# Training / test samples per cup position.
PROFILES = {"tiny": (40, 20), "demo": (150, 75), "full": (300, 150)}
# Kernel widths tried by cross-validation (metres).
SIGMAS = (0.03, 0.05, 0.08, 0.12)
PAPER_TABLE1 = [
    {"strategy": "default", "training_set_size": 3600, "percent_less": 0.0, "percent_correct": 94.0},
    {"strategy": "capability_map", "training_set_size": 2213, "percent_less": 38.5, "percent_correct": 93.8},
    {"strategy": "human_data", "training_set_size": 2034, "percent_less": 43.5, "percent_correct": 94.0},
]


@dataclasses.dataclass
class Table1Result:
    """Table I: a JSON-able summary, and the samples and picks it was computed from."""

    # rows, paper_rows, sigma, C, learning_curves, tasks, ... (see :func:`table1`).
    summary: dict
    # Per task: training and test base positions relative to the cup, and their outcomes.
    train_rel: list
    train_ok: list
    test_rel: list
    test_ok: list
    # Per strategy name, per task: the indices of the training samples it picked, in order.
    selections: dict
    # The human place model the HumanData and Active strategies used.
    human_model: HumanPlaceModel
    # The task (object, grasps, furniture: arplace_drake.task.Task; None: the cup); ``tasks`` are
    # its training positions, the paper's task parameters.
    task: object = None

    @property
    def tasks(self) -> list:
        """The cup positions (x, y) on the table top."""
        return self.summary["tasks"]


def task_specs(
    rel, cup, seeds, *, arm: str = "right", heading_offset: float = 0.0, robot: str = "", task: str = ""
) -> list[TrialSpec]:
    """Trial specs around a cup.

    Trial specs at base positions rel (N, 2) relative to the believed cup, facing it
    (turned by heading_offset), one seed each, for the arm of the robot (a spec's ``robot``)
    and the task (a spec's ``task``: "" for the cup).
    """
    specs = specs_around(cup, rel, seeds, arm=arm, robot=robot, task=task)
    return [dataclasses.replace(s, heading_offset=heading_offset) for s in specs] if heading_offset else specs


def check_task_in_reach(run: RunSettings, cmap: CapabilityMap, arm: str, step: float = 0.05) -> None:
    """Refuses a task whose grasps the arm reaches from no base position, by its capability map.

    For each training position, the base positions of a ``step`` grid over the robot's
    exploration rectangle around the object, facing it; a position counts when the map reaches
    some grasp of the task and that grasp's pre-grasp (:func:`arplace_drake.goals.reachability_scores`).
    None at all: every trial would fail, and no boundary could be learnt.

    Raises:
        ExperimentError: naming the robot, the arm and the task.
    """
    lower, upper = run.robot.exploration_box()
    X_BA, task = run.robot.arm(arm).X_BA, run.task
    for cup in run.task_positions:
        X_WO = task.X_WO(TablePose(), cup)
        grid = Grid2D.covering(X_WO[:2, 3] + np.asarray(lower), X_WO[:2, 3] + np.asarray(upper), step)
        _, feasible = reachability_scores(
            cmap,
            X_BA,
            task.X_OT,
            X_WO,
            grid.centres().reshape(-1, 2),
            standoff=task.standoffs,
            grasp_numbers=task.grasp_numbers,
        )
        if feasible:
            return
    raise ExperimentError(
        f"robot {run.robot.name}'s arm {arm} reaches none of task {task.name}'s grasps (with its pre-grasp) from "
        f"any base position around any of its {len(run.task_positions)} training positions, by the arm's "
        f"capability map: every trial would fail and no boundary could be learnt"
    )


def cross_validate_sigma(data, C=PAPER["C"], folds=5, seed=0) -> dict:
    """Mean k-fold accuracy of each kernel width over the tasks' training data."""
    rng = np.random.default_rng(seed)
    scores = {}
    for sigma in SIGMAS:
        acc = []
        for X, y in data:
            fold = rng.permutation(len(X)) % folds
            for f in range(folds):
                tr, te = fold != f, fold == f
                acc.append(np.mean(fit_or_constant(SvmBoundary(sigma, C), X[tr], y[tr]).predict(X[te]) == y[te]))
        scores[sigma] = float(np.mean(acc))
    return scores


def run_table1(
    run: RunSettings,
    *,
    sigma: float | None = None,
    capmap: CapabilityMap | None = None,
    human_model: HumanPlaceModel | None = None,
    arm: str = "",
    heading_offset: float = 0.0,
) -> Table1Result:
    """Runs the Table I experiment; returns rows, learning curves and the checks.

    Strategies (rows): ``default``; ``capability_map``, the paper's (§V-A: a sample is kept when
    the grasp's position lies in a voxel with a reachable sphere point); ``capability_map_grasps``
    (beyond the paper: kept when the map reaches some grasp of the task's set *and* its pre-grasp,
    as poses, :func:`arplace_drake.goals.reachability_scores`); ``human_data``; ``active`` (which
    explores what the grasp-set query keeps). Each map strategy's model predicts failure where its
    query says the object is out of reach.

    Args:
        run: profile ("tiny", "demo" or "full": the paper's 12 x 300 training and 12 x 150
            test trials), seed (of samples, trials and the human demonstrations), folders, robot.
        sigma: the SVM kernel width; None chooses it by cross-validation on the Default data.
        capmap: the capability map of the arm (default: built or loaded in the output folder).
        human_model: the human place model (default: learnt from simulated demonstrations).
        arm: the arm of every trial ("": the robot's first, the B21's right arm as in the paper;
            another arm gets the same base samples).
        heading_offset: the base's heading off facing the cup in every trial, radians (the
            paper's: 0).
    """
    run.check_profile(PROFILES)
    n_train, n_test = PROFILES[run.profile]
    config = run.exploration(n_train=n_train, n_test=n_test)
    arm = run.robot.default_arm(arm)
    cmap = capmap or run.capmap(arm)
    check_task_in_reach(run, cmap, arm)
    if human_model is None:
        demos = simulate(DemonstrationConfig.for_task(run.task, random_seed=run.seed))
        human_model = HumanPlaceModel().fit(demos.tracks, demos.events)
    tasks = run.task_positions
    rng = np.random.default_rng(run.seed)
    train_rel = [exploration.uniform(n_train, config, rng) for _ in tasks]
    test_rel = [exploration.uniform(n_test, config, rng) for _ in tasks]
    specs = []
    for k, cup in enumerate(tasks):
        for part, rel in ((1, train_rel[k]), (2, test_rel[k])):
            specs += task_specs(
                rel,
                cup,
                trial_seeds("table1", run.seed, len(rel), block=k, part=part),
                arm=arm,
                heading_offset=heading_offset,
                robot=run.robot.spec_robot,
                task=run.task.spec_name,
            )
    tag = run.tag(
        f"table1-{run.profile}"
        + ("" if arm == run.robot.arm_names()[0] else f"-{arm}")
        + (f"-h{heading_offset:g}" if heading_offset else "")
    )
    results = run_stored(specs, run, tag)
    per_task = n_train + n_test
    train_ok = [
        np.array([r.success for r in results[k * per_task : k * per_task + n_train]]) for k in range(len(tasks))
    ]
    test_ok = [
        np.array([r.success for r in results[k * per_task + n_train : (k + 1) * per_task]]) for k in range(len(tasks))
    ]
    X_BA_arm = run.robot.arm(arm).X_BA

    def reachable_for(cup):  # the paper's query (§V-A): the grasp position in a voxel with a reachable sphere point
        X_WO = run.task.X_WO(TablePose(), cup)
        return lambda rel: cmap.reachable_from_bases(
            X_WO[:2, 3] + np.asarray(rel), X_WO, X_BA_arm, run.task.X_OT, mode="position", heading_offset=heading_offset
        )

    def grasps_reachable_for(cup):  # beyond the paper: some grasp of the set and its pre-grasp, as poses
        X_WO = run.task.X_WO(TablePose(), cup)
        return lambda rel: (
            reachability_scores(
                cmap,
                X_BA_arm,
                run.task.X_OT,
                X_WO,
                X_WO[:2, 3] + np.asarray(rel),
                standoff=run.task.standoffs,
                grasp_numbers=run.task.grasp_numbers,
                heading_offset=heading_offset,
            )[0]
            >= 0
        )

    cv = cross_validate_sigma(list(zip(train_rel, train_ok)), seed=run.seed)
    chosen = sigma if sigma is not None else max(cv, key=lambda s: (round(cv[s], 3), s))
    strategies = {
        "default": lambda cup: exploration.DefaultStrategy(config),
        "capability_map": lambda cup: exploration.CapabilityMapStrategy(config, reachable_for(cup)),
        "capability_map_grasps": lambda cup: exploration.CapabilityMapStrategy(config, grasps_reachable_for(cup)),
        "human_data": lambda cup: exploration.HumanDataStrategy(
            config, human_model.place_for("picked_up", cup).distance
        ),
        # Stops after two rings in a row without a success, not one (an isolated success short
        # of the region no longer ends the search there).
        "human_data_patient": lambda cup: exploration.HumanDataStrategy(
            config, human_model.place_for("picked_up", cup).distance, patience=2
        ),
        "active": lambda cup: exploration.ActiveStrategy(
            config,
            grasps_reachable_for(cup),
            human_model.place_for("picked_up", cup).distance,
            chosen,
            PAPER["C"],
            seed=run.seed,
        ),
    }
    rows, curves, selections = [], {}, {}
    sizes = np.unique(np.linspace(10, n_train, 8).astype(int))
    # The strategies that filter by the capability map keep that knowledge in their model: where
    # the map says the cup is out of reach, they predict failure (no trial was needed to know it;
    # the SVM, which never saw a sample there, would otherwise extrapolate).
    known_of = {
        "capability_map": [reachable_for(cup)(test_rel[k]) for k, cup in enumerate(tasks)],
        "capability_map_grasps": [grasps_reachable_for(cup)(test_rel[k]) for k, cup in enumerate(tasks)],
    }
    known_of["active"] = known_of["capability_map_grasps"]
    for name, make in strategies.items():
        chosen_idx = [make(cup).select(train_rel[k], train_ok[k]) for k, cup in enumerate(tasks)]
        selections[name] = chosen_idx
        correct = total = 0
        curve = np.zeros(len(sizes))
        for k in range(len(tasks)):
            idx = chosen_idx[k]
            known = known_of[name][k] if name in known_of else np.ones(n_test, bool)
            model = fit_or_constant(SvmBoundary(chosen, PAPER["C"]), train_rel[k][idx], train_ok[k][idx])
            correct += int(np.sum((model.predict(test_rel[k]) & known) == test_ok[k]))
            total += n_test
            for j, n in enumerate(sizes):
                sub = idx[:n]
                m = fit_or_constant(SvmBoundary(chosen, PAPER["C"]), train_rel[k][sub], train_ok[k][sub])
                curve[j] += np.mean((m.predict(test_rel[k]) & known) == test_ok[k]) / len(tasks)
        size = int(sum(len(i) for i in chosen_idx))
        rows.append({"strategy": name, "training_set_size": size, "percent_correct": round(100.0 * correct / total, 1)})
        curves[name] = {"sizes": sizes.tolist(), "percent_correct": [round(100 * c, 2) for c in curve]}
    base = rows[0]["training_set_size"]
    for r in rows:
        r["percent_less"] = round(100.0 * (1.0 - r["training_set_size"] / base), 1)
    # The capability map is an upper bound: how many discarded samples would have succeeded?
    discards = {}
    for name in ("capability_map", "capability_map_grasps"):
        keep = [np.isin(np.arange(n_train), selections[name][k]) for k in range(len(tasks))]
        discards[name] = (sum(int((~m).sum()) for m in keep), sum(int(ok[~m].sum()) for m, ok in zip(keep, train_ok)))
    summary = {
        "profile": run.profile,
        "seed": run.seed,
        "task": run.task.name,
        "arm": arm,
        "heading_offset": heading_offset,
        "rows": rows,
        "paper_rows": PAPER_TABLE1,
        "sigma": chosen,
        "C": PAPER["C"],
        "cv_accuracy_by_sigma": {str(k): round(v, 4) for k, v in cv.items()},
        "learning_curves": curves,
        "tasks": tasks,
        "capability_map_discarded": discards["capability_map"][0],
        "capability_map_discarded_successes": discards["capability_map"][1],
        "capability_map_grasps_discarded": discards["capability_map_grasps"][0],
        "capability_map_grasps_discarded_successes": discards["capability_map_grasps"][1],
        "success_rate_default": round(float(np.mean(np.concatenate(train_ok))), 3),
    }
    return Table1Result(
        summary=summary,
        train_rel=train_rel,
        train_ok=train_ok,
        test_rel=test_rel,
        test_ok=test_ok,
        selections=selections,
        human_model=human_model,
        task=run.task,
    )


def boundaries_from_table1(result: Table1Result, strategy: str = "default") -> list:
    """The SVM boundary of each training task.

    SVM boundaries (relative to the cup) of each training task, from a Table I result; a
    region that reaches the edge of the sampled rectangle is clipped to it.

    Raises:
        ExperimentError: a training position with no success (or no failure) among its trials,
            naming it: the PDM needs a boundary at every position.
    """
    out = []
    for k in range(len(result.tasks)):
        idx = result.selections[strategy][k]
        svm = SvmBoundary(result.summary["sigma"], result.summary["C"], open_regions="clip")
        try:
            out.append(svm.fit(result.train_rel[k][idx], result.train_ok[k][idx]).boundary)
        except BoundaryError as e:
            raise ExperimentError(
                f"training position {k} {list(result.tasks[k])} of task {result.summary.get('task', 'cup')}: {e}; "
                f"the PDM needs a boundary at every position: move the task's positions to where the robot "
                f"can succeed from some base position (or away from an obstacle)"
            ) from None
    return out


def summarise_seeds(summaries: list[dict]) -> dict:
    """Table I over several seeds: each strategy's % less and % correct, mean and sample standard deviation.

    Args:
        summaries: Table I summaries of the same profile and robot, one per seed (``seed`` in each).

    Returns:
        {"seeds", "rows": [{strategy, percent_less_mean, percent_less_sd, percent_correct_mean,
        percent_correct_sd, training_set_size_mean, per_seed: [{seed, training_set_size,
        percent_less, percent_correct, learning_curve: {sizes, percent_correct}}]}]} (sd 0 for one
        seed; a seed's learning curve where its summary has one).
    """
    if not summaries:
        raise ValueError("summarise_seeds needs at least one Table I summary")
    rows = []
    for strategy in [r["strategy"] for r in summaries[0]["rows"]]:
        picked = [next(r for r in s["rows"] if r["strategy"] == strategy) for s in summaries]
        row = {"strategy": strategy}
        for key in ("percent_less", "percent_correct", "training_set_size"):
            v = np.array([r[key] for r in picked], float)
            row[f"{key}_mean"] = round(float(v.mean()), 2)
            if key != "training_set_size":
                row[f"{key}_sd"] = round(float(v.std(ddof=1)) if len(v) > 1 else 0.0, 2)
        row["per_seed"] = []
        for s, r in zip(summaries, picked):
            entry = {"seed": s["seed"], **{k: r[k] for k in ("training_set_size", "percent_less", "percent_correct")}}
            if strategy in s.get("learning_curves", {}):
                entry["learning_curve"] = s["learning_curves"][strategy]
            row["per_seed"].append(entry)
        rows.append(row)
    return {"seeds": [s["seed"] for s in summaries], "profile": summaries[0].get("profile"), "rows": rows}
