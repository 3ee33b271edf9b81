"""Table II (§VII-b): ARPLACE against FIXED under cup uncertainty, and the PDM's generalisation.

The PDM is fitted to the Default strategy's 12 SVM boundaries of Table I (same profile and
seed) and its map calibrated on trials of its own (:mod:`arplace_drake.experiments.model`);
a second PDM is fitted to the same base samples tried with the left arm, a third to them
tried with the base turned by the heading offset :func:`choose_turn` picks. For every cup and
covariance:

* ARPLACE goes to the best cell of the (calibrated) map for the belief;
* FIXED to its offset from the believed cup, set by the a-priori rule
  (:func:`arplace_drake.goals.fixed_offset_a_priori`: from the capability map alone, before
  any trial);
* FIXED tuned to the offset this project first used, which was placed after the learnt
  region had been seen (kept for transparency: it is not a baseline);
* reachability only (beyond the paper: what a user would pick instead) to the cell of highest
  inverse-reachability score for the mean pose, clear of the table by FIXED's clearance
  (:func:`arplace_drake.goals.reachability_goal`: the capability map alone, no trial);
* two-arm ARPLACE to the best cell of the map of either arm succeeding, turned ARPLACE to
  the best cell of its own map.

For a robot other than the B21, FIXED tuned is left out (its offset was tuned on the B21) and
so is two-arm ARPLACE when the robot has one arm; "the right arm" below is the robot's first.

The true cup is drawn from the belief in every trial, and the robot looks again on arrival
(and turns to face the cup) before it reaches.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from arplace_drake import exploration
from arplace_drake.capability_map import CapabilityMap
from arplace_drake.config import ArplaceConfig, TablePose
from arplace_drake.experiments.boundaries import generalisation
from arplace_drake.experiments.common import RunSettings, fisher, run_stored
from arplace_drake.experiments.model import fit_arplace_model, share_at
from arplace_drake.experiments.table1 import PROFILES, Table1Result, boundaries_from_table1, run_table1, task_specs
from arplace_drake.goals import (
    FIXED_TUNED_OFFSET,
    arm_to_use,
    arplace_goal,
    fixed_goal,
    goal_probability,
    reachability_goal,
    robot_clearance,
    robot_fixed_offset,
)
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.learning.pdm import PointDistributionModel
from arplace_drake.probability_map import ProbabilityMap, probability_map
from arplace_drake.trials.seeds import trial_seeds
from arplace_drake.trials.spec import TrialSpec

# Table II: trials per cell (cup x covariance x strategy) and the judge, by profile.
TABLE2_PROFILES = {"tiny": (10, "kinematic"), "demo": (60, "kinematic"), "full": (400, "physics")}
TABLE2_CUPS = [[-0.2, -0.25], [0.0, -0.2], [0.2, -0.15]]  # off the training grid
TABLE2_VARIANCES = [0.0, 0.01, 0.04]  # m^2, diagonal (the paper's)
PAPER_TABLE2 = {"arplace": [89, 73, 65], "fixed": [84, 58, 27], "p": [">0.1", "<0.001", "<0.001"]}
# Table II strategies: ARPLACE (right arm, the paper's), FIXED, and beyond the paper:
# ARPLACE with both arms (the map of either arm succeeding; on arrival the arm that can
# reach), and ARPLACE with the base turned by a learnt heading offset (its own Table I and PDM).
TABLE2_STRATEGIES = ("arplace", "fixed", "fixed_tuned", "reachability_only", "arplace_both_arms", "arplace_turned")
# Fisher's exact tests reported: (key, strategy, against).
TABLE2_TESTS = (
    ("p_value", "arplace", "fixed"),
    ("p_value_tuned", "arplace", "fixed_tuned"),
    ("p_value_both_arms", "arplace_both_arms", "arplace"),
    ("p_value_turned", "arplace_turned", "fixed"),
    ("p_value_reachability", "arplace", "reachability_only"),
)
# Heading offsets (radians, counter-clockwise from facing the cup) tried for the turned base.
TURN_CANDIDATES = (0.25, 0.5, 0.75)


@dataclasses.dataclass
class Table2Result:
    """Table II: a JSON-able summary, and the models and maps it was computed from."""

    # rows, pairs, summary, paper, generalisation, turn, pdm, ... (see :func:`table2`).
    summary: dict
    # The calibrated ARPLACE model of the first arm (the paper's right), and the second arm's PDM
    # (None: a one-armed robot).
    model: ArplaceModel
    pdm_left: PointDistributionModel | None
    # The Default strategy's 12 boundaries the PDM was fitted to, and their cups.
    boundaries: list
    tasks: list
    # The probability maps, keyed by (cup (x, y) on the table top, variance): one arm, both arms.
    maps: dict
    maps_both_arms: dict
    # How the maps were computed, and the table they are of.
    arplace_config: ArplaceConfig
    table: TablePose
    # The task (arplace_drake.task.Task; None: the cup).
    task: object = None

    def map_of(self, cup, variance: float, *, both_arms: bool = False) -> ProbabilityMap:
        """The probability map of a Table II cup and variance."""
        return (self.maps_both_arms if both_arms else self.maps)[(tuple(float(c) for c in cup), float(variance))]

    def row(self, cup, covariance: float, strategy: str) -> dict:
        """The row of a cup, covariance and strategy."""
        return table2_row(self.summary, cup, covariance, strategy)


def choose_turn(run: RunSettings) -> dict:
    """The heading offset of the turned-base ARPLACE.

    The heading offset whose success region is largest for the middle training cup: the
    same uniform base samples (Table I's training budget) tried at each of TURN_CANDIDATES.
    """
    n_train, _ = PROFILES[run.profile]
    positions = run.task_positions
    cup = positions[min(5, len(positions) - 1)]
    rel = exploration.uniform(n_train, run.exploration(), np.random.default_rng(run.seed + 5))
    specs = []
    for j, h in enumerate(TURN_CANDIDATES):
        specs += task_specs(
            rel,
            cup,
            trial_seeds("turn", run.seed, n_train, block=j),
            heading_offset=h,
            arm=run.robot.default_arm(),
            robot=run.robot.spec_robot,
            task=run.task.spec_name,
        )
    ok = np.array([r.success for r in run_stored(specs, run, run.tag(f"turn-{run.profile}"))])
    share = ok.reshape(len(TURN_CANDIDATES), n_train).mean(axis=1)
    return {
        "cup": cup,
        "candidates": list(TURN_CANDIDATES),
        "success_share": np.round(share, 3).tolist(),
        "chosen": float(TURN_CANDIDATES[int(np.argmax(share))]),
    }


def strategies_for(run: RunSettings) -> tuple[str, ...]:
    """The Table II strategies of the run's robot (see the module docstring)."""
    return tuple(
        s
        for s in TABLE2_STRATEGIES
        # FIXED tuned is the B21's offset tuned on its cup's learnt region: no baseline elsewhere.
        if (s != "fixed_tuned" or (run.robot.is_default and not run.task.spec_name))
        and (s != "arplace_both_arms" or len(run.robot.arm_names()) > 1)
    )


def cell_specs(
    run: RunSettings, cup, var: float, goal, seeds, *, judge: str, arm: str, heading: float = 0.0
) -> list[TrialSpec]:
    """The trial specs of a Table II cell's goal, one per seed (the calibration measures its cells with them)."""
    return [
        TrialSpec(
            cup_mean=list(cup),
            cup_cov=[var, 0.0, 0.0, var],
            base_goal=[float(goal[0]), float(goal[1])],
            judge=judge,
            table=TablePose(),
            arm=arm,
            heading_offset=heading,
            seed=s,
            robot=run.robot.spec_robot,
            task=run.task.spec_name,
        )
        for s in seeds
    ]


def run_table2(
    run: RunSettings,
    *,
    table1_result: Table1Result | None = None,
    judge: str | None = None,
    model: ArplaceModel | None = None,
    capmap: CapabilityMap | None = None,
) -> Table2Result:
    """ARPLACE against FIXED (Table II): success rates per cup and belief covariance.

    Args:
        run: profile ("tiny", "demo" or "full"), seed, folders (see the module docstring).
        table1_result: the right arm's Table I of the same profile and seed (run when None).
        judge: "kinematic" or "physics"; None takes the profile's (physics for "full").
        model: the calibrated ARPLACE model (fitted and calibrated when None).
        capmap: the capability map FIXED's a-priori offset comes from (the output folder's when None).
    """
    run.check_profile(TABLE2_PROFILES)
    n, profile_judge = TABLE2_PROFILES[run.profile]
    judge = judge or profile_judge
    t1 = table1_result or run_table1(run)
    strategies, arms = strategies_for(run), run.robot.arm_names()
    boundaries = boundaries_from_table1(t1)
    model = model or fit_arplace_model(run, t1)
    cmap = capmap or run.capmap()
    task, cups = run.task, run.test_positions
    fixed_offset, fixed_info = robot_fixed_offset(cmap, run.robot, task=task)
    pdm_left = both_arms = None
    if "arplace_both_arms" in strategies:
        t1_left = run_table1(run, human_model=t1.human_model, arm=arms[1])
        pdm_left = PointDistributionModel().fit(boundaries_from_table1(t1_left), t1.tasks)
        both_arms = ArplaceModel({arms[0]: model.first, arms[1]: pdm_left})
    turn = choose_turn(run)
    t1_turned = run_table1(run, human_model=t1.human_model, heading_offset=turn["chosen"])
    pdm_turned = PointDistributionModel().fit(boundaries_from_table1(t1_turned), t1.tasks)
    config, table = ArplaceConfig(random_seed=run.seed), TablePose()
    cells, specs, maps, maps_both = [], [], {}, {}
    for ci, cup in enumerate(cups):
        for vi, var in enumerate(TABLE2_VARIANCES):
            cov = np.diag([var, var])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # far draws are clipped to the training range
                grid = probability_map(model, cup, cov, config, table, task)
                both = probability_map(both_arms, cup, cov, config, table, task) if both_arms else None
                turned = probability_map(pdm_turned, cup, cov, config, table, task)
            maps[(tuple(cup), float(var))] = grid
            if both is not None:
                maps_both[(tuple(cup), float(var))] = both
            h, first = turn["chosen"], arms[0]
            fixed = fixed_goal(cup, table, fixed_offset, robot_clearance(run.robot, task), task)
            reach = reachability_goal(cmap, run.robot, cup, table, task=task)[0]
            # (map, goal, arm, heading, chosen by that map's selector)
            plans = {
                "arplace": (grid, arplace_goal(grid), first, 0.0, True),
                "fixed": (grid, fixed, first, 0.0, False),
                "fixed_tuned": (grid, fixed_goal(cup, table, FIXED_TUNED_OFFSET, task=task), first, 0.0, False),
                "reachability_only": (grid, reach, first, 0.0, False),
                "arplace_both_arms": (both, arplace_goal(both) if both else None, "either", 0.0, True),
                "arplace_turned": (turned, arplace_goal(turned), first, h, True),
            }
            seeds = trial_seeds("table2", run.seed, n, block=ci * 3 + vi)
            for strategy in strategies:
                m, goal, arm, heading, chosen = plans[strategy]
                probability = goal_probability(m, goal) if chosen else float(m.value_at(goal[None])[0])
                cell = {
                    "cup": cup,
                    "covariance": var,
                    "strategy": strategy,
                    "arm": arm,
                    "heading_offset": heading,
                    "goal": [round(float(v), 4) for v in goal],
                    "map_probability": round(probability, 4),
                    "map_share": round(share_at(m, goal), 4),
                    "map_calibrated": m.calibration is not None,
                    "map_clipped_share": round(float(m.clipped_share), 3),
                }
                if m.arm_values is not None:
                    cell["map_arm"] = arms[int(arm_to_use(m, goal[None])[0])]
                cell["specs"] = cell_specs(run, cup, var, goal, seeds, judge=judge, arm=arm, heading=heading)
                cells.append(cell)
                specs += cell["specs"]
    results = run_stored(specs, run, run.tag(f"table2-{run.profile}"))
    by_id = {r.trial_id: r for r in results}
    rows = []
    for cell in cells:
        ok = [by_id[s.trial_id].success for s in cell.pop("specs")]
        rows.append(
            {**cell, "trials": len(ok), "successes": int(sum(ok)), "success_rate": round(float(np.mean(ok)), 3)}
        )
    pairs, summary = _tests(rows, strategies, cups)
    gen = generalisation(t1, run)
    result = {
        "profile": run.profile,
        "judge": judge,
        "seed": run.seed,
        "robot": run.robot.name,
        "task": task.name,
        "strategies": list(strategies),
        "cups": cups,
        "rows": rows,
        "pairs": pairs,
        "summary": summary,
        "paper": PAPER_TABLE2,
        "generalisation": gen,
        "turn": turn,
        "fixed_offset": [round(float(v), 4) for v in fixed_offset],
        "fixed_offset_rule": fixed_info,
        "fixed_edge_clearance": run.robot.edge_clearance(task.furniture_top),
        "fixed_tuned_offset": list(FIXED_TUNED_OFFSET) if "fixed_tuned" in strategies else None,
        "pdm": {
            "n_modes": int(model.first.n_modes_),
            "explained_variance": [round(float(v), 4) for v in model.first.explained_variance_ratio_[:4]],
            "correlations": np.round(model.first.correlations_, 3).tolist(),
            "n_modes_left": int(pdm_left.n_modes_) if pdm_left else None,
        },
    }
    return Table2Result(
        summary=result,
        model=model,
        pdm_left=pdm_left,
        boundaries=boundaries,
        tasks=t1.tasks,
        maps=maps,
        maps_both_arms=maps_both,
        arplace_config=config,
        table=table,
        task=task,
    )


def _tests(rows: list, strategies=TABLE2_STRATEGIES, cups=TABLE2_CUPS) -> tuple[list, list]:
    """Fisher's exact tests of Table II.

    Fisher's exact tests of Table II (those of TABLE2_TESTS whose strategies were run) per
    (cup, covariance) and per covariance over the cups.
    """
    tests = [(key, a, b) for key, a, b in TABLE2_TESTS if a in strategies and b in strategies]
    pairs, summary = [], []
    for var in TABLE2_VARIANCES:
        agg = {k: (0, 0) for k in strategies}
        for cup in cups:
            r = {x["strategy"]: x for x in rows if x["cup"] == cup and x["covariance"] == var}
            st = {k: (r[k]["successes"], r[k]["trials"]) for k in strategies}
            pairs.append({"cup": cup, "covariance": var, **{key: fisher(st[a], st[b]) for key, a, b in tests}})
            agg = {k: (agg[k][0] + st[k][0], agg[k][1] + st[k][1]) for k in strategies}
        summary.append(
            {
                "covariance": var,
                **{k: round(agg[k][0] / agg[k][1], 3) for k in strategies},
                "trials_per_cell": agg["arplace"][1],
                **{key: fisher(agg[a], agg[b]) for key, a, b in tests},
            }
        )
    return pairs, summary


def table2_row(summary: dict, cup, covariance: float, strategy: str) -> dict:
    """The row of a Table II summary for a cup, covariance and strategy."""
    for r in summary["rows"]:
        if list(r["cup"]) == list(cup) and r["covariance"] == covariance and r["strategy"] == strategy:
            return r
    raise KeyError((tuple(cup), covariance, strategy))
