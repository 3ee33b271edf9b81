"""How well boundaries carry over to cups they were not learnt at (§VI-A, and beyond it).

Two models of the boundary as a function of the cup's position are scored on trials of a cup
they were not fitted to: the paper's PDM (per-cup SVM boundaries, shape modes linear in the cup
position; :class:`~arplace_drake.learning.pdm.PointDistributionModel`) and one SVM over every
cup's trials with the cup's position as two more inputs
(:class:`~arplace_drake.learning.pooled_boundary.PooledBoundary`), next to the per-cup SVM
trained on that cup's own trials. The ARPLACE map is built from the PDM.
"""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path

from arplace_drake import exploration
from arplace_drake.experiments.common import RunSettings, run_stored
from arplace_drake.experiments.table1 import PROFILES, Table1Result, boundaries_from_table1, task_specs
from arplace_drake.learning.pdm import PointDistributionModel
from arplace_drake.learning.pooled_boundary import PooledBoundary
from arplace_drake.learning.rbf import fit_or_constant
from arplace_drake.learning.svm_boundary import SvmBoundary
from arplace_drake.trials.seeds import trial_seeds


def _inside(polygon, X) -> np.ndarray:
    return Path(np.asarray(polygon)).contains_points(np.asarray(X))


def _pooled(t1: Table1Result, cups) -> PooledBoundary:
    """The pooled SVM over the Default strategy's training trials of these Table I cups."""
    sel = t1.selections["default"]
    return PooledBoundary(t1.summary["sigma"], t1.summary["C"]).fit(
        [t1.train_rel[k][sel[k]] for k in cups], [t1.train_ok[k][sel[k]] for k in cups], np.asarray(t1.tasks)[cups]
    )


def generalisation(t1: Table1Result, run: RunSettings, off_grid=None) -> dict:
    """How well the PDM and the pooled SVM predict boundaries of cups they were not fitted to.

    Leave-one-out: for each of the 12 tasks, models fitted to the other 11 predict the left-out
    boundary, scored on that task's Table I test trials, next to the per-position SVM (trained
    on the task's own trials). Off the grid: new trials at ``off_grid`` cups (default: Table
    II's), the models fitted to all 12 against an SVM trained there.
    """
    tasks = np.asarray(t1.tasks)
    boundaries = boundaries_from_table1(t1)
    loo_pdm, loo_svm, loo_pooled, scales = [], [], [], []
    for k in range(len(tasks)):
        rest = [i for i in range(len(tasks)) if i != k]
        pdm = PointDistributionModel().fit([boundaries[i] for i in rest], tasks[rest])
        pooled = _pooled(t1, rest)
        X, ok = t1.test_rel[k], t1.test_ok[k]
        loo_pdm.append(float(np.mean(_inside(pdm.predict(tasks[k : k + 1])[0], X) == ok)))
        loo_svm.append(float(np.mean(_inside(boundaries[k], X) == ok)))
        loo_pooled.append(float(np.mean(_inside(pooled.boundary(tasks[k]), X) == ok)))
        scales.append(pooled.cup_scale_)
    pdm = PointDistributionModel().fit(boundaries, tasks)
    pooled = _pooled(t1, list(range(len(tasks))))
    cups = off_grid if off_grid is not None else run.test_positions
    n_train, n_test = PROFILES[t1.summary["profile"]]
    config = run.exploration(n_train=n_train, n_test=n_test)
    rng = np.random.default_rng(run.seed + 1)
    rel = [(exploration.uniform(n_train, config, rng), exploration.uniform(n_test, config, rng)) for _ in cups]
    specs = []
    for k, cup in enumerate(cups):
        for part in (1, 2):
            specs += task_specs(
                rel[k][part - 1],
                cup,
                trial_seeds("offgrid", run.seed, len(rel[k][part - 1]), block=k, part=part),
                arm=run.robot.default_arm(),
                robot=run.robot.spec_robot,
                task=run.task.spec_name,
            )
    results = run_stored(specs, run, run.tag(f"offgrid-{t1.summary['profile']}"))
    off = []
    for k, cup in enumerate(cups):
        part = results[k * (n_train + n_test) : (k + 1) * (n_train + n_test)]
        ok_tr = np.array([r.success for r in part[:n_train]])
        ok_te = np.array([r.success for r in part[n_train:]])
        svm = fit_or_constant(SvmBoundary(t1.summary["sigma"], t1.summary["C"]), rel[k][0], ok_tr)
        pdm_ok = _inside(pdm.predict([cup])[0], rel[k][1]) == ok_te
        pooled_ok = _inside(pooled.boundary(cup), rel[k][1]) == ok_te
        off.append(
            {
                "cup": list(cup),
                "trials": n_train + n_test,
                "pdm_percent_correct": round(100 * float(np.mean(pdm_ok)), 1),
                "pooled_percent_correct": round(100 * float(np.mean(pooled_ok)), 1),
                "svm_percent_correct": round(100 * float(np.mean(svm.predict(rel[k][1]) == ok_te)), 1),
            }
        )
    return {
        "leave_one_out": {
            "pdm_percent_correct": round(100 * float(np.mean(loo_pdm)), 1),
            "svm_percent_correct": round(100 * float(np.mean(loo_svm)), 1),
            "pooled_percent_correct": round(100 * float(np.mean(loo_pooled)), 1),
            "per_task_pdm": [round(100 * v, 1) for v in loo_pdm],
            "per_task_svm": [round(100 * v, 1) for v in loo_svm],
            "per_task_pooled": [round(100 * v, 1) for v in loo_pooled],
            "pooled_cup_scales": scales,
        },
        "pooled_cup_scale": pooled.cup_scale_,
        "off_grid": off,
    }
