"""Goal rules: where the base should go, from an ARPLACE map or by the FIXED rule (§VII)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt

from arplace_drake import frames
from arplace_drake.cache import default_cache_dir
from arplace_drake.capability_map import build_or_load, config_for_arm
from arplace_drake.config import TablePose
from arplace_drake.grasp import SideGrasp
from arplace_drake.grid import Grid2D
from arplace_drake.probability_map import ProbabilityMap
from arplace_drake.table import TABLE_SIZE


def arm_to_use(grid: ProbabilityMap, xy) -> np.ndarray:
    """The arm to use from each position.

    For a map of several arms, the index of the arm most likely to succeed alone from
    each position (N, 2) (ties: the first arm); 0 for a one-arm map.
    """
    ij, inside = grid.index_of(xy)
    if grid.arm_values is None:
        return np.zeros(len(ij), int)
    ij = np.clip(ij, 0, np.array(grid.shape) - 1)
    return np.argmax([v[ij[:, 0], ij[:, 1]] for v in grid.arm_values], axis=0)


def _deepest_best(score: np.ndarray) -> tuple[int, int]:
    """The cell of the highest score, the deepest among ties.

    The cell of the highest score; ties go to the tied cell farthest from any lower one,
    then to the lowest flat index.
    """
    top = score >= score.max() - 1e-12
    depth = distance_transform_edt(np.pad(top, 1))[1:-1, 1:-1]
    i, j = np.unravel_index(int(np.argmax(np.where(top, depth, -1.0))), score.shape)
    return int(i), int(j)


def arplace_goal(grid: ProbabilityMap) -> np.ndarray:
    """The most probable cell's centre (x, y).

    The cell of the highest (blurred) share, when the map has one, else of the highest
    value. Ties (a certain cup gives a whole region of probability 1) go to the tied cell
    deepest inside the tied region, farthest from any less probable cell, and then to the
    lowest flat index: the edge of a region is where a small error of the base turns into
    failure.
    """
    i, j = _deepest_best(grid.share if grid.share is not None else grid.values)
    return grid.centres()[i, j]


def goal_probability(grid: ProbabilityMap, goal) -> float:
    """The success probability a map reports for a goal its selector chose.

    With a calibrated map, the goal calibration of the share there (the best cell's share is
    biased upwards, being the maximum of many); else the map's value there.
    """
    xy = np.asarray(goal, float).reshape(1, 2)
    if grid.calibration is None:
        return float(grid.value_at(xy)[0])
    share = Grid2D(grid.origin, grid.cell_size, grid.share).value_at(xy)[0]
    return float(grid.calibration.goal(share))


# FIXED (§VII): the paper's hand-coded goal, always the same offset from the believed cup,
# moved back so that the base keeps clear of the table edge. Two offsets:
# * FIXED a priori (:func:`fixed_offset_a_priori`): from the capability map alone, before any
#   trial, by a rule written down before its numbers were seen;
# * FIXED_TUNED_OFFSET: the offset this project first used, which was set after Table I and the
#   PDM had been seen (the centre of the learnt success region). It is kept, as "FIXED tuned on
#   the learnt region", so that the comparison stays transparent; it is not a baseline.
FIXED_TUNED_OFFSET = (-0.1, -0.55)
FIXED_EDGE_CLEARANCE = 0.30  # base centre to the robot-side table edge, metres


def fixed_goal(
    cup_mean, table: TablePose | None = None, offset=FIXED_TUNED_OFFSET, clearance: float = FIXED_EDGE_CLEARANCE
) -> np.ndarray:
    """FIXED's base goal (x, y) in the world.

    FIXED's base goal (x, y) in the world: the offset (table-top frame) from the believed cup
    (x, y), moved back from the table's robot-side edge to ``clearance`` (the B21's
    FIXED_EDGE_CLEARANCE by default; :attr:`arplace_drake.robot.Robot.edge_clearance`).
    """
    table = table or TablePose()
    x, y = np.asarray(cup_mean, float) + np.asarray(offset, float)
    y = min(y, -TABLE_SIZE[1] / 2 - clearance)
    return frames.X_WO(table, (x, y))[:2, 3]


def fixed_offset_a_priori(
    cmap, X_BA: np.ndarray, X_OT: np.ndarray, lower, upper, *, standoff: float = 0.10, step: float = 0.025
) -> tuple[np.ndarray, dict]:
    """FIXED's offset from the believed cup by analysis alone: no trial is used.

    The rule: among base positions on a ``step`` grid over [lower, upper] (relative to the
    cup, the base facing it), those from which the capability map reaches the grasp (any of
    the equivalent grasp frames X_OT) and the pre-grasp (``standoff`` back along the
    approach); of those, the one whose grasp position lies where the arm is most dexterous:
    the highest reachability index D (§III, interpolated between voxels). Ties go to the
    position deepest inside the tied set. The table is not considered here:
    :func:`fixed_goal` moves the goal back from the table's edge at run time, as the paper's
    FIXED does.

    Args:
        cmap: the arm's capability map.
        X_BA: 4x4 pose of the arm's mount in the base frame.
        X_OT: (G, 4, 4) equivalent grasp frames of the TCP in the cup frame.
        lower: the grid box's lower corner (dx, dy) relative to the cup, metres.
        upper: its upper corner.
        standoff: the pre-grasp's distance before the grasp along the approach, metres.
        step: the grid step, metres.

    Returns:
        (offset (dx, dy), {"reachability_index": D there, "candidates": positions reaching the grasp}).
    """
    X_WO = frames.X_WO(TablePose(), (0.0, 0.0))
    grid = Grid2D.covering(X_WO[:2, 3] + np.asarray(lower, float), X_WO[:2, 3] + np.asarray(upper, float), step)
    score, candidates = reachability_scores(cmap, X_BA, X_OT, X_WO, grid.centres().reshape(-1, 2), standoff=standoff)
    if not candidates:
        raise ValueError("the capability map reaches the grasp from no base position of the box")
    i, j = _deepest_best(score.reshape(grid.shape))
    offset = grid.centres()[i, j] - X_WO[:2, 3]
    return offset, {"reachability_index": round(float(score.reshape(grid.shape)[i, j]), 2), "candidates": candidates}


def reachability_scores(cmap, X_BA, X_OT, X_WO, xy, *, standoff: float = 0.10) -> tuple[np.ndarray, int]:
    """The inverse-reachability score of base positions facing the cup: D of the grasp, -1 where not feasible.

    A base position (N, 2, world) is feasible when the capability map reaches the grasp (any of
    the equivalent grasp frames X_OT) and its pre-grasp (``standoff`` back along the approach)
    from it, the base facing the cup X_WO; its score is then the reachability index D (§III,
    interpolated between voxels) at the grasp's position in the arm's frame. No trial is used.

    Returns:
        (the scores (N,), how many positions are feasible).
    """
    xy = np.atleast_2d(np.asarray(xy, float))
    X_OT = np.asarray(X_OT, float).reshape(-1, 4, 4)
    X_OP = X_OT.copy()
    X_OP[:, :3, 3] -= standoff * X_OT[:, :3, 2]
    grasp = cmap.reachable_from_bases(xy, X_WO, X_BA, X_OT)
    pregrasp = cmap.reachable_from_bases(xy, X_WO, X_BA, X_OP)
    feasible = grasp & pregrasp
    X_WT = X_WO @ X_OT[0]
    theta = np.arctan2(X_WO[1, 3] - xy[:, 1], X_WO[0, 3] - xy[:, 0])
    X_WB = np.zeros((len(xy), 4, 4))
    X_WB[:, :3, :3] = frames.rotz(theta)
    X_WB[:, :2, 3], X_WB[:, 3, 3] = xy, 1.0
    p_AT = (np.linalg.inv(X_WB @ np.asarray(X_BA, float)) @ X_WT[:, 3])[:, :3]
    return np.where(feasible, cmap.index_at(p_AT), -1.0), int(feasible.sum())


def reachability_goal(
    cmap, robot, cup_mean, table: TablePose | None = None, arm: str = "", *, step: float = 0.025
) -> tuple[np.ndarray, dict]:
    """The reachability-only baseline's goal: the best inverse-reachability cell for the believed cup.

    What a user would pick instead of learnt places (reuleaux-style inverse reachability, RM4D):
    on a ``step`` grid over the robot's exploration rectangle around the believed cup (table-top
    frame), the base positions whose centre keeps FIXED's clearance from the table's robot-side
    edge (:attr:`arplace_drake.robot.Robot.edge_clearance`), the base facing the cup; of those the
    one of highest :func:`reachability_scores` (ties: the deepest inside the tied set). No trial
    is used, and the belief's uncertainty is not: the mean pose alone.

    Returns:
        (goal (x, y) in the world, {"reachability_index": D there, "candidates": feasible positions}).

    Raises:
        ValueError: the map reaches the grasp from no position clear of the table.
    """
    table = table or TablePose()
    lower, upper = robot.exploration_box()
    grasp = SideGrasp()
    cup = np.asarray(cup_mean, float).reshape(2)
    box = Grid2D.covering(cup + np.asarray(lower, float), cup + np.asarray(upper, float), step)
    rel = box.centres().reshape(-1, 2)  # table-top frame
    clear = rel[:, 1] <= -TABLE_SIZE[1] / 2 - robot.edge_clearance
    xy_W = np.array([frames.X_WO(table, p)[:2, 3] for p in rel])
    X_BA = robot.arm(robot.default_arm(arm)).X_BA
    score, _ = reachability_scores(cmap, X_BA, grasp.X_OT(), frames.X_WO(table, cup), xy_W, standoff=grasp.standoff)
    score = np.where(clear, score, -1.0)
    if not (score >= 0).any():
        raise ValueError(
            f"the capability map reaches the grasp of the cup at {cup.tolist()} from no base position "
            f"{robot.edge_clearance:g} m clear of the table"
        )
    i, j = _deepest_best(score.reshape(box.shape))
    k = i * box.shape[1] + j
    return xy_W[k], {"reachability_index": round(float(score[k]), 2), "candidates": int((score >= 0).sum())}


def robot_fixed_offset(cmap, robot, arm: str = "") -> tuple[np.ndarray, dict]:
    """FIXED's a-priori offset for a robot's arm and the side grasp (no trial is used).

    :func:`fixed_offset_a_priori` over the robot's exploration rectangle
    (:meth:`arplace_drake.robot.Robot.exploration_box`), for its arm's mount and the side grasp.

    Args:
        cmap: the arm's capability map.
        robot: an :class:`arplace_drake.robot.Robot`.
        arm: the arm ("": the robot's first).

    Returns:
        (offset (dx, dy) from the believed cup in the table-top frame, what the rule found).
    """
    lower, upper = robot.exploration_box()
    grasp = SideGrasp()
    return fixed_offset_a_priori(
        cmap, robot.arm(robot.default_arm(arm)).X_BA, grasp.X_OT(), lower, upper, standoff=grasp.standoff
    )


def scenario_fixed_offset(scenario, robot, *, cache_dir=None, quiet: bool = True) -> np.ndarray:
    """FIXED's offset for a scenario: its ``fixed_offset`` when given, else the robot's a-priori rule.

    The rule (:func:`robot_fixed_offset`) reads the scenario's arm's capability map from the cache
    folder (:mod:`arplace_drake.cache`; built there on first use); nothing is written elsewhere.

    Args:
        scenario: an :class:`arplace_drake.scenario.ArplaceScenario`.
        robot: its robot (:func:`arplace_drake.scenario.scenario_robot`).
        cache_dir: the cache folder (None: the default).
        quiet: no progress output while a map is built.
    """
    if scenario.fixed_offset:
        return np.asarray(scenario.fixed_offset, float)
    cmap = build_or_load(
        None, config_for_arm(robot, scenario.arm), cache_dir=cache_dir or default_cache_dir(), quiet=quiet
    )
    return robot_fixed_offset(cmap, robot, scenario.arm)[0]
