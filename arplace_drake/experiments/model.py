"""The ARPLACE model a robot learns: the PDM over its Table I boundaries, and the map's calibration.

The calibration (:class:`~arplace_drake.learning.calibration.MapCalibration`) is fitted on
trials of its own, held out from everything else: beliefs drawn at random (cups in the PDM's
training range, isotropic variances from 0 to MAX_VARIANCE), and for each either a random goal
(half uniform in the exploration rectangle, half a random cell of the map's support) or the
goal the selector picks. :mod:`arplace_drake.experiments.calibration` measures the result on
other, fresh trials.
"""

from __future__ import annotations

import numpy as np

from arplace_drake import exploration
from arplace_drake.config import ArplaceConfig, TablePose
from arplace_drake.errors import ConfigError
from arplace_drake.experiments.common import RunSettings, run_stored
from arplace_drake.experiments.table1 import Table1Result, boundaries_from_table1
from arplace_drake.goals import arplace_goal
from arplace_drake.grid import Grid2D
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.learning.calibration import MapCalibration
from arplace_drake.learning.pdm import PointDistributionModel
from arplace_drake.probability_map import ProbabilityMap, probability_map
from arplace_drake.robot import Robot, load_robot
from arplace_drake.trials.seeds import trial_seeds
from arplace_drake.trials.spec import TrialSpec

# Beliefs of the calibration: the largest isotropic variance (m^2), and the share of certain cups.
MAX_VARIANCE = 0.04
CERTAIN_SHARE = 0.2
# A map cell is in the support when its share is at least this.
SUPPORT = 0.02
# Calibration trials by profile: random-goal trials, and beliefs x trials at the selector's goal.
FIT_PROFILES = {"tiny": (120, 30, 2), "demo": (1000, 400, 4), "full": (2000, 800, 4)}


def scaled_sizes(n_cells: int, n_beliefs: int, per_goal: int, total: int | None, what: str) -> tuple[int, int, int]:
    """(random cells, beliefs with chosen goals, trials per goal) for about ``total`` trials in all.

    In the proportions of (n_cells, n_beliefs x per_goal), the chosen goals' count rounded to whole
    goals; None keeps the given sizes. ``what`` names the option in the error a too small total gets.
    """
    if total is None:
        return n_cells, n_beliefs, per_goal
    if total < 2 * per_goal:
        raise ConfigError(f"{what} must be at least {2 * per_goal} trials, not {total}")
    goal_share = n_beliefs * per_goal / (n_cells + n_beliefs * per_goal)
    beliefs = max(1, round(total * goal_share / per_goal))
    return total - beliefs * per_goal, beliefs, per_goal


def fit_sizes(profile: str, fit_trials: int | None = None) -> tuple[int, int, int]:
    """The calibration fit's (random cells, beliefs with chosen goals, trials per goal).

    The profile's (FIT_PROFILES), or about ``fit_trials`` trials in all in its proportions.
    """
    return scaled_sizes(*FIT_PROFILES[profile], fit_trials, "--fit-trials")


def random_beliefs(pdm: PointDistributionModel, n: int, rng: np.random.Generator) -> list[tuple]:
    """Random beliefs of the calibration.

    N beliefs (cup mean (x, y), isotropic variance): cups uniform in the PDM's training range,
    a share CERTAIN_SHARE of them certain, the others' variance uniform up to MAX_VARIANCE.
    """
    out = []
    for _ in range(n):
        cup = rng.uniform(pdm.T_min_, pdm.T_max_)
        var = 0.0 if rng.random() < CERTAIN_SHARE else float(rng.uniform(0.0005, MAX_VARIANCE))
        out.append((np.round(cup, 4), round(var, 6)))
    return out


def belief_map(
    model, cup, var: float, config: ArplaceConfig, table: TablePose | None = None, task=None
) -> ProbabilityMap:
    """The map of a belief (cup mean, isotropic variance) of a task (None: the cup)."""
    return probability_map(model, cup, np.diag([var, var]), config, table, task)


def random_goal(grid: ProbabilityMap, cup, rng: np.random.Generator, rect: exploration.ExplorationConfig) -> np.ndarray:
    """A random goal for a belief's map.

    Half the time a goal uniform in the exploration rectangle around the cup (the table at
    the origin), else a point uniform in a random cell of the map's support.
    """
    support = grid.centres().reshape(-1, 2)[grid.share.reshape(-1) >= SUPPORT]
    if rng.random() < 0.5 or not len(support):
        return np.asarray(cup, float) + rng.uniform(rect.lower, rect.upper)
    return support[rng.integers(len(support))] + rng.uniform(-0.5, 0.5, 2) * grid.cell_size


def specs_at(cup, var: float, goal, seeds, robot: Robot | None = None, task: str = "") -> list[TrialSpec]:
    """Trial specs of one belief and goal, one per seed (kinematic judge, the robot's first arm; None: the B21).

    ``task`` is the specs' task ("": the cup).
    """
    robot = robot or load_robot()
    return [
        TrialSpec(
            cup_mean=[float(cup[0]), float(cup[1])],
            cup_cov=[var, 0.0, 0.0, var],
            base_goal=[round(float(goal[0]), 4), round(float(goal[1]), 4)],
            seed=s,
            arm=robot.default_arm(),
            robot=robot.spec_robot,
            task=task,
        )
        for s in seeds
    ]


def calibration_trials(
    model: ArplaceModel | PointDistributionModel,
    run: RunSettings,
    n_cells: int,
    n_beliefs: int,
    per_goal: int,
    *,
    part: int,
    tag: str,
    config: ArplaceConfig | None = None,
    random_cells: bool = True,
) -> dict:
    """Trials at random goals and at the selector's goals, for fresh random beliefs.

    Args:
        model: the ARPLACE model (or PDM) whose maps are calibrated or evaluated.
        run: seed and folders.
        n_cells: beliefs with one trial each at a random goal.
        n_beliefs: beliefs with ``per_goal`` trials each at the goal the selector picks.
        per_goal: trials per chosen goal (different seeds).
        part: which set this is (its beliefs and seeds differ from the other parts').
        tag: the store's tag of the trials.
        config: the maps (default: the default map's uncalibrated share, whose Sobol draws and
            blur the calibration is fitted for).
        random_cells: False to run no random-cell trials (their beliefs are still drawn, so that the
            goal beliefs and seeds are the part's: another map's goals for the same beliefs,
            whose trials are shared where the goals coincide).

    Returns:
        {"cells": [(grid, goal, success, cup, variance)], "goals": [(grid, goal, success rate, cup,
        variance)]}.
    """
    config = config or ArplaceConfig(calibrated=False)
    rng = np.random.default_rng([run.seed, 17, part])
    rect = run.exploration()
    pdm = ArplaceModel.of(model).first
    cell_beliefs, goal_beliefs = random_beliefs(pdm, n_cells, rng), random_beliefs(pdm, n_beliefs, rng)
    cell_beliefs = cell_beliefs if random_cells else []
    cells, goals, specs = [], [], []
    cell_seeds = trial_seeds("calibration", run.seed, n_cells, block=2 * part)
    for (cup, var), seed in zip(cell_beliefs, cell_seeds):
        grid = belief_map(model, cup, var, config, task=run.task)
        goal = random_goal(grid, cup, rng, rect)
        cells.append((grid, goal, cup, var))
        specs += specs_at(cup, var, goal, [seed], run.robot, run.task.spec_name)
    goal_seeds = trial_seeds("calibration", run.seed, n_beliefs * per_goal, block=2 * part + 1)
    for b, (cup, var) in enumerate(goal_beliefs):
        grid = belief_map(model, cup, var, config, task=run.task)
        goal = arplace_goal(grid)
        goals.append((grid, goal, cup, var))
        specs += specs_at(cup, var, goal, goal_seeds[b * per_goal : (b + 1) * per_goal], run.robot, run.task.spec_name)
    ok = np.array([r.success for r in run_stored(specs, run, run.tag(tag))], float)
    rates = ok[len(cells) :].reshape(n_beliefs, per_goal).mean(axis=1) if n_beliefs else []
    return {
        "cells": [(g, goal, bool(o), cup, var) for (g, goal, cup, var), o in zip(cells, ok[: len(cells)])],
        "goals": [(g, goal, float(r), cup, var) for (g, goal, cup, var), r in zip(goals, rates)],
    }


def share_at(grid: ProbabilityMap, goal) -> float:
    """The map's (blurred, uncalibrated) share at a point."""
    return float(Grid2D(grid.origin, grid.cell_size, grid.share).value_at(np.asarray(goal, float)[None])[0])


def fit_calibration(
    pdm: PointDistributionModel,
    run: RunSettings,
    config: ArplaceConfig | None = None,
    *,
    fit_trials: int | None = None,
) -> MapCalibration:
    """Fits the map calibration of a PDM on trials of its own.

    FIT_PROFILES' sizes by the run's profile, or about ``fit_trials`` trials in all (see
    :func:`fit_sizes`); the trials are the same for the same sizes and seed.
    """
    config = config or ArplaceConfig(calibrated=False)
    n_cells, n_beliefs, per_goal = fit_sizes(run.profile, fit_trials)
    data = calibration_trials(
        pdm, run, n_cells, n_beliefs, per_goal, part=0, tag=f"calibration-fit-{run.profile}", config=config
    )
    cells, goals = calibration_samples(data)
    goal_u, goal_y, goal_var = (np.repeat(goals[:, k], per_goal) for k in range(3))
    return MapCalibration.fit(
        config.blur, cells[:, 0], cells[:, 1], goal_u, goal_y, goal_var, cell_variance=cells[:, 2]
    )


def calibration_samples(data: dict) -> tuple[np.ndarray, np.ndarray]:
    """What a calibration is fitted on, from :func:`calibration_trials`' result, as arrays.

    Rows (the blurred share at the goal, success, belief variance) of the random cells, and
    (share, success rate over its trials, variance) of the chosen goals.
    """
    cells = [(share_at(g, goal), float(ok), var) for g, goal, ok, _, var in data["cells"]]
    goals = [(share_at(g, goal), rate, var) for g, goal, rate, _, var in data["goals"]]
    return np.array(cells, float).reshape(-1, 3), np.array(goals, float).reshape(-1, 3)


def fit_arplace_model(
    run: RunSettings, t1: Table1Result, *, calibrate: bool = True, fit_trials: int | None = None
) -> ArplaceModel:
    """The ARPLACE model of a Table I result.

    The PDM over the Default strategy's boundaries of a Table I result (of the robot's first
    arm), with its map calibration fitted on trials of its own (when ``calibrate``; about
    ``fit_trials`` of them, None: the profile's).
    """
    pdm = PointDistributionModel().fit(boundaries_from_table1(t1), t1.tasks)
    calibration = fit_calibration(pdm, run, fit_trials=fit_trials) if calibrate else None
    return ArplaceModel({"": pdm}, calibration, run.task.spec_name)
