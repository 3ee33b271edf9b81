"""Goal rules: where the base should go, from an ARPLACE map or by the FIXED rule (§VII)."""

from __future__ import annotations

import functools

import numpy as np
from scipy.ndimage import distance_transform_edt

from arplace_drake import frames
from arplace_drake.cache import default_cache_dir
from arplace_drake.capability_map import build_or_load, config_for_arm
from arplace_drake.config import TablePose
from arplace_drake.grid import Grid2D
from arplace_drake.probability_map import ProbabilityMap
from arplace_drake.task import Task, load_task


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
    cup_mean,
    table: TablePose | None = None,
    offset=FIXED_TUNED_OFFSET,
    clearance=FIXED_EDGE_CLEARANCE,
    task: Task | str | None = None,
) -> np.ndarray:
    """FIXED's base goal (x, y) in the world.

    FIXED's base goal (x, y) in the world: the offset (support frame S) from the believed cup
    (x, y), moved back from the furniture's robot-side (front) edge until the base's centre is
    ``clearance`` from it: metres (the B21's FIXED_EDGE_CLEARANCE by default), or the robot's
    clearance as a function of the edge's direction in the base frame facing the cup
    (:func:`robot_clearance`), so that a base turned towards a cup off its side keeps its corners
    clear too. The task (None: the cup) gives the edge and S.
    """
    table, task = table or TablePose(), load_task(task)
    cup = np.asarray(cup_mean, float).reshape(2)
    x, y = cup + np.asarray(offset, float)
    edge = task.front_edge
    y = min(y, edge - _needed(clearance, cup, [[x, y]])[0])
    for _ in range(5000):  # turned, the robot reaches farther: step back a millimetre at a time (5 m at most)
        if y <= edge - _needed(clearance, cup, [[x, y]])[0] + 1e-9:
            break
        y -= 0.001
    return task.X_WO(table, (x, y))[:2, 3]


def robot_clearance(robot, task: Task | str | None = None):
    """FIXED's clearance of a robot from a task's furniture, a function of the edge's direction in the base frame.

    :meth:`arplace_drake.robot.Robot.edge_clearance` at the furniture's top (None: the cup's table).
    """
    return functools.partial(robot.edge_clearance, load_task(task).furniture_top)


def _needed(clearance, cup, xy_S) -> np.ndarray:
    """The clearance each base position (N, 2, support frame) needs, the base facing the cup."""
    xy_S = np.atleast_2d(np.asarray(xy_S, float))
    if not callable(clearance):
        return np.full(len(xy_S), float(clearance))
    # The edge's inward normal is S's +y; facing the cup, the base's x axis points at it.
    yaw = np.pi / 2 - np.arctan2(cup[1] - xy_S[:, 1], cup[0] - xy_S[:, 0])
    return np.array([clearance(float(a)) for a in yaw])


def fixed_offset_a_priori(
    cmap,
    X_BA: np.ndarray,
    X_OT: np.ndarray,
    lower,
    upper,
    *,
    standoff=0.10,
    step: float = 0.025,
    grasp_numbers=None,
    task: Task | str | None = None,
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
        X_OT: (G, 4, 4) grasp frames of the TCP in the cup frame (one grasp's equivalent frames, or
            a task's grasp set with its ``grasp_numbers``: :func:`reachability_scores`).
        lower: the grid box's lower corner (dx, dy) relative to the cup, metres.
        upper: its upper corner.
        standoff: the pre-grasp's distance before the grasp along the approach, metres (or one per frame).
        step: the grid step, metres.
        grasp_numbers: (G,) which grasp each frame is (None: one grasp).
        task: where the object stands (its support frame's height; None: the cup's table).

    Returns:
        (offset (dx, dy), {"reachability_index": D there, "candidates": positions reaching the grasp}).
    """
    X_WO = load_task(task).X_WO(TablePose(), (0.0, 0.0))
    grid = Grid2D.covering(X_WO[:2, 3] + np.asarray(lower, float), X_WO[:2, 3] + np.asarray(upper, float), step)
    score, candidates = reachability_scores(
        cmap, X_BA, X_OT, X_WO, grid.centres().reshape(-1, 2), standoff=standoff, grasp_numbers=grasp_numbers
    )
    if not candidates:
        raise ValueError("the capability map reaches the grasp from no base position of the box")
    i, j = _deepest_best(score.reshape(grid.shape))
    offset = grid.centres()[i, j] - X_WO[:2, 3]
    return offset, {"reachability_index": round(float(score.reshape(grid.shape)[i, j]), 2), "candidates": candidates}


def reachability_scores(
    cmap, X_BA, X_OT, X_WO, xy, *, standoff=0.10, grasp_numbers=None, best_grasp: bool = False, heading_offset=0.0
) -> tuple:
    """The inverse-reachability score of base positions facing the object: D of its best grasp, -1 where none.

    For each grasp of the set (the poses X_OT of one grasp number are equivalent frames of one
    grasp; None: all of X_OT is one grasp, the cup's side grasp), a base position (N, 2, world),
    the base facing the object X_WO, is feasible when the capability map reaches the grasp (any
    of its frames) and its pre-grasp (``standoff``, a number or one per pose, back along the
    approach); its score is the reachability index D (§III, interpolated between voxels) at that
    grasp's position in the arm's frame. A position's score is its best feasible grasp's. No
    trial is used. ``heading_offset`` (radians) turns the base off facing the object.

    Returns:
        (the scores (N,), how many positions are feasible), and with ``best_grasp`` the number
        of each position's best grasp (-1 where none) as a third element.
    """
    xy = np.atleast_2d(np.asarray(xy, float))
    X_OT = np.asarray(X_OT, float).reshape(-1, 4, 4)
    numbers = np.zeros(len(X_OT), int) if grasp_numbers is None else np.asarray(grasp_numbers, int)
    X_OP = X_OT.copy()
    X_OP[:, :3, 3] -= np.broadcast_to(np.asarray(standoff, float), (len(X_OT),))[:, None] * X_OT[:, :3, 2]
    theta = np.arctan2(X_WO[1, 3] - xy[:, 1], X_WO[0, 3] - xy[:, 0]) + heading_offset
    X_WB = np.zeros((len(xy), 4, 4))
    X_WB[:, :3, :3] = frames.rotz(theta)
    X_WB[:, :2, 3], X_WB[:, 3, 3] = xy, 1.0
    X_AW = np.linalg.inv(X_WB @ np.asarray(X_BA, float))
    # One query of every grasp and pre-grasp pose from every position.
    bits = cmap.reachable_from_bases(
        xy, X_WO, X_BA, np.concatenate([X_OT, X_OP]), per_pose=True, heading_offset=heading_offset
    )
    reached, pre_reached = bits[:, : len(X_OT)], bits[:, len(X_OT) :]
    groups = np.unique(numbers)
    feasible = np.stack([reached[:, numbers == g].any(1) & pre_reached[:, numbers == g].any(1) for g in groups], 1)
    # D at each grasp's position (its first pose's), where that grasp is feasible: one lookup for all.
    n, k = np.nonzero(feasible)
    first = np.array([np.flatnonzero(numbers == g)[0] for g in groups])
    p_WT = (X_WO @ X_OT[first])[:, :, 3]  # (groups, 4)
    p_AT = (X_AW[n] @ p_WT[k][:, :, None])[:, :3, 0]
    D = np.full(feasible.shape, -1.0)
    D[n, k] = cmap.index_at(p_AT)
    best_k = np.argmax(D, axis=1)  # the first grasp among equals
    score = D[np.arange(len(xy)), best_k]
    best = np.where(score >= 0, groups[best_k], -1)
    out = (score, int((score >= 0).sum()))
    return (*out, best) if best_grasp else out


def reachability_goal(
    cmap,
    robot,
    cup_mean,
    table: TablePose | None = None,
    arm: str = "",
    *,
    step: float = 0.025,
    task: Task | str | None = None,
) -> tuple[np.ndarray, dict]:
    """The reachability-only baseline's goal: the best inverse-reachability cell for the believed cup.

    What a user would pick instead of learnt places (reuleaux-style inverse reachability, RM4D):
    on a ``step`` grid over the robot's exploration rectangle around the believed cup (support
    frame; grown away from the table when none of it keeps the clearance: a robot whose tucked arm
    reaches far under the table), the base positions whose centre keeps FIXED's clearance from
    the furniture's robot-side edge (:meth:`arplace_drake.robot.Robot.edge_clearance`), the base
    facing the cup; of those the one of highest :func:`reachability_scores` over the task's grasp
    set (ties: the deepest inside the tied set). No trial is used, and the belief's uncertainty is
    not: the mean pose alone.

    Returns:
        (goal (x, y) in the world, {"reachability_index": D there, "candidates": feasible positions}).

    Raises:
        ValueError: no position of the grown rectangle keeps the clearance.
    """
    table, task = table or TablePose(), load_task(task)
    lower, upper = robot.exploration_box()
    cup = np.asarray(cup_mean, float).reshape(2)
    lower, clearance = np.asarray(lower, float), robot_clearance(robot, task)
    for _ in range(8):  # the rectangle grows away from the table until some of it keeps the clearance
        box = Grid2D.covering(cup + lower, cup + np.asarray(upper, float), step)
        rel = box.centres().reshape(-1, 2)  # support frame
        clear = rel[:, 1] <= task.front_edge - _needed(clearance, cup, rel)
        if clear.any():
            break
        lower = lower - [0.0, 0.25]
    xy_W = np.array([task.X_WO(table, p)[:2, 3] for p in rel])
    X_BA = robot.arm(robot.default_arm(arm)).X_BA
    score, _ = reachability_scores(
        cmap,
        X_BA,
        task.X_OT,
        task.X_WO(table, cup),
        xy_W,
        standoff=task.standoffs,
        grasp_numbers=task.grasp_numbers,
    )
    score = np.where(clear, np.maximum(score, 0.0), -1.0)  # (beyond the map: -1, reaches nothing)
    if not (score >= 0).any():
        raise ValueError(
            f"no base position within 2 m of the cup at {cup.tolist()} is "
            f"{robot.edge_clearance(task.furniture_top):g} m or more clear of the table"
        )
    i, j = _deepest_best(score.reshape(box.shape))
    k = i * box.shape[1] + j
    return xy_W[k], {"reachability_index": round(float(score[k]), 2), "candidates": int((score >= 0).sum())}


def robot_fixed_offset(cmap, robot, arm: str = "", task: Task | str | None = None) -> tuple[np.ndarray, dict]:
    """FIXED's a-priori offset for a robot's arm and a task's grasp set (no trial is used).

    :func:`fixed_offset_a_priori` over the robot's exploration rectangle
    (:meth:`arplace_drake.robot.Robot.exploration_box`), for its arm's mount and the task's
    grasps (None: the cup's side grasp).

    Args:
        cmap: the arm's capability map.
        robot: an :class:`arplace_drake.robot.Robot`.
        arm: the arm ("": the robot's first).
        task: the task.

    Returns:
        (offset (dx, dy) from the believed cup in the support frame, what the rule found).
    """
    lower, upper = robot.exploration_box()
    task = load_task(task)
    return fixed_offset_a_priori(
        cmap,
        robot.arm(robot.default_arm(arm)).X_BA,
        task.X_OT,
        lower,
        upper,
        standoff=task.standoffs,
        grasp_numbers=task.grasp_numbers,
        task=task,
    )


def scenario_fixed_offset(scenario, robot, *, cache_dir=None, quiet: bool = True) -> np.ndarray:
    """FIXED's offset for a scenario: its ``fixed_offset`` when given, else the robot's a-priori rule for its task.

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
    return robot_fixed_offset(cmap, robot, scenario.arm, task=scenario.task)[0]
