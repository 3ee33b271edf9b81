"""Goal selectors: where the base should go, from the ARPLACE map or by the FIXED rule."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from arplace_drake.arplace import arplace_goal, fixed_goal
from arplace_drake.config import TablePose
from arplace_drake.grid import Grid2D


class ArplaceGoalSelector(LeafSystem):
    """The most probable cell of the probability map (ties: lowest flat index).

    The base faces the believed cup at the goal, as the trial's controller does.

    .. pydrake_system::
        name: ArplaceGoalSelector
        input_ports:
        - probability_map
        output_ports:
        - base_goal
    """

    def __init__(self):
        super().__init__()
        self._map = self.DeclareAbstractInputPort("probability_map", AbstractValue.Make(Grid2D((0.0, 0.0), 1.0, None)))
        self.DeclareVectorOutputPort("base_goal", 2, self._CalcGoal,
                                     prerequisites_of_calc={self.input_port_ticket(self._map.get_index())})

    def _CalcGoal(self, context, output: BasicVector) -> None:
        output.SetFromVector(arplace_goal(self._map.Eval(context)))


class FixedGoalSelector(LeafSystem):
    """The paper's FIXED: always the same offset from the believed cup, clear of the table.

    .. pydrake_system::
        name: FixedGoalSelector
        input_ports:
        - cup_mean
        output_ports:
        - base_goal
    """

    def __init__(self, table: TablePose | None = None):
        super().__init__()
        self._table = table or TablePose()
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self.DeclareVectorOutputPort("base_goal", 2, self._CalcGoal,
                                     prerequisites_of_calc={self.input_port_ticket(self._mean.get_index())})

    def _CalcGoal(self, context, output: BasicVector) -> None:
        output.SetFromVector(fixed_goal(self._mean.Eval(context), self._table))
