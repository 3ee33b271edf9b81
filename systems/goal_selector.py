"""Goal selectors: where the base should go, from the ARPLACE map or by the FIXED rule."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.exploration import ExplorationConfig
from arplace_drake.goals import (
    FIXED_EDGE_CLEARANCE,
    FIXED_TUNED_OFFSET,
    arm_to_use,
    arplace_goal,
    fixed_goal,
    goal_probability,
)
from arplace_drake.grid import Grid2D


class _HeldGoal(LeafSystem):
    """A selector whose goal holds its last good value while its input cannot give one.

    The goal is refreshed every ``period`` seconds into discrete state (the goal, then 1 once
    a good goal was seen); in between and while the input is unusable, the outputs read the
    held goal. ``goal_valid`` (1) is 1 whenever ``base_goal`` holds a goal that came from a good
    input (now, or held from an earlier one), from the first evaluation on: 0 only until the
    first good goal.
    """

    def __init__(self, period: float):
        super().__init__()
        self._held = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Refresh)
        self.DeclareVectorOutputPort("goal_valid", 1, lambda c, o: o.SetAtIndex(0, self._valid_now(c)))

    def _valid_now(self, context) -> float:
        goal = self._goal_now(context)
        if goal is not None and np.all(np.isfinite(goal)):
            return 1.0
        return float(context.get_discrete_state(self._held).get_value()[2])

    def _goal_now(self, context):
        """The goal (x, y) from the inputs now, or None when they cannot give one."""
        raise NotImplementedError

    def _Refresh(self, context, state) -> None:
        goal = self._goal_now(context)
        if goal is not None and np.all(np.isfinite(goal)):
            state.get_mutable_vector(self._held).SetFromVector([*goal, 1.0])

    def _goal(self, context) -> np.ndarray:
        goal = self._goal_now(context)
        if goal is not None and np.all(np.isfinite(goal)):
            return np.asarray(goal, float)
        return context.get_discrete_state(self._held).get_value()[:2].copy()


class ArplaceGoalSelector(_HeldGoal):
    """The ARPLACE goal selector.

    The most probable cell of the probability map (ties: the deepest inside the tied
    region, then the lowest flat index), and for a map of several arms the arm to use there
    (the index of the arm most likely to succeed alone; 0 for a one-arm map).

    .. pydrake_system::
        name: ArplaceGoalSelector
        input_ports:
        - probability_map
        - valid
        output_ports:
        - base_goal
        - goal_pose
        - arm
        - goal_probability
        - goal_valid

    Ports and their frames: ``probability_map`` a Grid2D in the **world frame**; ``valid``
    (1, optional: unconnected means valid) the map's validity, as
    :class:`~arplace_drake.systems.ArplaceSystem` outputs it; ``base_goal`` (2) the goal's
    (x, y) in the **world frame**; ``goal_pose`` (3) the base pose (x, y, heading) in the
    **world frame** there, facing the believed cup (the pose a base controller drives to);
    ``goal_probability`` (1) the success probability the map reports for the goal: with a
    calibrated map, the goal calibration's (:func:`arplace_drake.goals.goal_probability`),
    which corrects the best-of-many-cells bias and so can differ from, even exceed, the
    goal cell's own value in the map; ``goal_valid`` (1) 0 until a valid map gave a goal.
    While the map is not valid the goal, the arm and the probability hold their last values
    (refreshed every ``period`` s).
    """

    def __init__(self, period: float = 0.05):
        super().__init__(period)
        self.set_name("arplace_goal_selector")           # a readable default name, as Drake's own systems have
        self._map = self.DeclareAbstractInputPort("probability_map", AbstractValue.Make(Grid2D((0.0, 0.0), 1.0, None)))
        self._valid = self.DeclareVectorInputPort("valid", 1)
        self._extra = self.DeclareDiscreteState(3)           # arm, goal probability, heading
        self.DeclareVectorOutputPort("base_goal", 2, lambda c, o: o.SetFromVector(self._goal(c)))
        self.DeclareVectorOutputPort("goal_pose", 3, lambda c, o: o.SetFromVector(
            [*self._goal(c), self._arm_and_p(c)[2]]))
        self.DeclareVectorOutputPort("arm", 1, lambda c, o: o.SetFromVector(self._arm_and_p(c)[:1]))
        self.DeclareVectorOutputPort("goal_probability", 1, lambda c, o: o.SetFromVector(self._arm_and_p(c)[1:2]))

    def _map_usable(self, context) -> bool:
        if self._valid.HasValue(context) and self._valid.Eval(context)[0] < 0.5:
            return False
        return self._map.Eval(context).values is not None

    def _goal_now(self, context):
        return arplace_goal(self._map.Eval(context)) if self._map_usable(context) else None

    def _Refresh(self, context, state) -> None:
        super()._Refresh(context, state)
        if self._map_usable(context):
            state.get_mutable_vector(self._extra).SetFromVector(self._arm_and_p(context))

    def _arm_and_p(self, context) -> np.ndarray:
        """(arm, goal probability, heading facing the believed cup) at the goal."""
        if not self._map_usable(context):
            return context.get_discrete_state(self._extra).get_value().copy()
        grid = self._map.Eval(context)
        goal = arplace_goal(grid)
        heading = frames.facing(goal, grid.belief)[2] if grid.belief is not None else 0.0
        return np.array([float(arm_to_use(grid, goal[None])[0]), goal_probability(grid, goal), heading])


class FixedGoalSelector(_HeldGoal):
    """The paper's FIXED: always the same offset from the believed cup, clear of the table.

    Give your robot's a-priori offset
    (:func:`arplace_drake.goals.robot_fixed_offset` of its capability map)
    and its edge clearance (:attr:`arplace_drake.robot.Robot.edge_clearance`); the defaults
    are the offset this project first used for the B21, tuned on its learnt region, and the
    B21's clearance.

    .. pydrake_system::
        name: FixedGoalSelector
        input_ports:
        - cup_mean
        output_ports:
        - base_goal
        - goal_valid

    Ports and their frames: ``cup_mean`` (2) the believed cup in the **table-top frame**;
    ``base_goal`` (2) in the **world frame**. A NaN belief holds the last goal.
    """

    def __init__(self, table: TablePose | None = None, offset=FIXED_TUNED_OFFSET,
                 clearance: float = FIXED_EDGE_CLEARANCE, period: float = 0.05):
        super().__init__(period)
        self.set_name("fixed_goal_selector")           # a readable default name, as Drake's own systems have
        self._table, self._offset, self._clearance = table or TablePose(), np.asarray(offset, float), clearance
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self.DeclareVectorOutputPort("base_goal", 2, lambda c, o: o.SetFromVector(self._goal(c)))

    def _goal_now(self, context):
        mean = self._mean.Eval(context)
        return fixed_goal(mean, self._table, self._offset, self._clearance) if np.all(np.isfinite(mean)) else None


class PoseGoalSelector(LeafSystem):
    """Beyond the paper: a base goal *and* heading from a model over (dx, dy, heading).

    The model (a fitted :class:`arplace_drake.learning.pose_svm.PoseSvm`) scores base poses
    relative to the cup; the selector picks the most confident pose on a grid over the
    exploration rectangle and headings, relative to the believed cup. It is fitted for one
    cup position; for other cups it assumes the success region moves with the cup.

    .. pydrake_system::
        name: PoseGoalSelector
        input_ports:
        - cup_mean
        output_ports:
        - base_goal
        - heading_offset

    Args:
        model: the fitted PoseSvm.
        headings: the heading offsets (radians from facing the cup) to choose from.
        table: the table's pose.
    """

    def __init__(self, model, headings, table: TablePose | None = None):
        super().__init__()
        self.set_name("pose_goal_selector")           # a readable default name, as Drake's own systems have
        self._model, self._headings = model, np.asarray(headings, float)
        self._table, self._rect = table or TablePose(), ExplorationConfig()
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self._pose = self.DeclareCacheEntry(
            "pose", ValueProducer(allocate=AbstractValue.Make(np.zeros(3)).Clone, calc=self._CalcPose),
            prerequisites_of_calc={self.input_port_ticket(self._mean.get_index())})
        self.DeclareVectorOutputPort("base_goal", 2, lambda c, o: o.SetFromVector(self._pose.Eval(c)[:2]),
                                     prerequisites_of_calc={self._pose.ticket()})
        self.DeclareVectorOutputPort("heading_offset", 1, lambda c, o: o.SetFromVector(self._pose.Eval(c)[2:]),
                                     prerequisites_of_calc={self._pose.ticket()})

    def _CalcPose(self, context, value) -> None:
        pose, _ = self._model.best_pose(self._rect.lower, self._rect.upper, self._headings)
        X = frames.X_WO(self._table, self._mean.Eval(context))
        value.set_value(np.array([*(X[:2, 3] + X[:2, :2] @ pose[:2]), pose[2]]))
