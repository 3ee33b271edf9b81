"""Goal selectors: where the base should go, from the ARPLACE map or by the FIXED rule."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.exploration import ExplorationConfig
from arplace_drake.goals import FIXED_TUNED_OFFSET, arm_to_use, arplace_goal, fixed_goal, goal_probability
from arplace_drake.grid import Grid2D


class ArplaceGoalSelector(LeafSystem):
    """The ARPLACE goal selector.

    The most probable cell of the probability map (ties: the deepest inside the tied
    region, then the lowest flat index), and for a map of several arms the arm to use there
    (the index of the arm most likely to succeed alone; 0 for a one-arm map).

    The base faces the believed cup at the goal, as the trial's controller does.

    .. pydrake_system::
        name: ArplaceGoalSelector
        input_ports:
        - probability_map
        output_ports:
        - base_goal
        - arm
        - goal_probability

    ``goal_probability`` is the success probability the map reports for the goal (with a
    calibrated map, the goal calibration's: :func:`arplace_drake.goals.goal_probability`).
    """

    def __init__(self):
        super().__init__()
        self._map = self.DeclareAbstractInputPort("probability_map", AbstractValue.Make(Grid2D((0.0, 0.0), 1.0, None)))
        depends = {self.input_port_ticket(self._map.get_index())}
        self.DeclareVectorOutputPort("base_goal", 2, self._CalcGoal, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("arm", 1, self._CalcArm, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("goal_probability", 1, self._CalcProbability, prerequisites_of_calc=depends)

    def _CalcGoal(self, context, output: BasicVector) -> None:
        output.SetFromVector(arplace_goal(self._map.Eval(context)))

    def _CalcArm(self, context, output: BasicVector) -> None:
        grid = self._map.Eval(context)
        output.SetFromVector(arm_to_use(grid, arplace_goal(grid)[None]).astype(float))

    def _CalcProbability(self, context, output: BasicVector) -> None:
        grid = self._map.Eval(context)
        output.SetFromVector([goal_probability(grid, arplace_goal(grid))])


class FixedGoalSelector(LeafSystem):
    """The paper's FIXED: always the same offset from the believed cup, clear of the table.

    Give your robot's a-priori offset
    (:func:`arplace_drake.experiments.table2.a_priori_fixed_offset` of its capability map);
    the default is the offset this project first used for the B21, tuned on its learnt region.

    .. pydrake_system::
        name: FixedGoalSelector
        input_ports:
        - cup_mean
        output_ports:
        - base_goal
    """

    def __init__(self, table: TablePose | None = None, offset=FIXED_TUNED_OFFSET):
        super().__init__()
        self._table, self._offset = table or TablePose(), np.asarray(offset, float)
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self.DeclareVectorOutputPort("base_goal", 2, self._CalcGoal,
                                     prerequisites_of_calc={self.input_port_ticket(self._mean.get_index())})

    def _CalcGoal(self, context, output: BasicVector) -> None:
        output.SetFromVector(fixed_goal(self._mean.Eval(context), self._table, self._offset))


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
