"""The ARPLACE probability map as a Drake system."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from arplace_drake.config import TablePose
from arplace_drake.grid import Grid2D
from arplace_drake.probability_map import ArplaceConfig, probability_map


class ArplaceSystem(LeafSystem):
    """Probability map of successful grasp base positions (§VI-B).

    .. pydrake_system::
        name: ArplaceSystem
        input_ports:
        - cup_mean
        - cup_covariance
        output_ports:
        - probability_map

    The output is a :class:`arplace_drake.grid.Grid2D` in the world frame with values in
    [0, 1]. The Monte-Carlo draws come from the config's seed, so the calc is pure and
    cached per context. A covariance that is not symmetric positive semi-definite, NaN in
    the mean or a cup off the table raise an error naming the problem.

    Args:
        pdm: a fitted PointDistributionModel.
        config: samples, cell size, extent and seed.
        table: the table's pose.
    """

    def __init__(self, pdm, config: ArplaceConfig | None = None, table: TablePose | None = None):
        super().__init__()
        self._pdm, self._config, self._table = pdm, config or ArplaceConfig(), table or TablePose()
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self._cov = self.DeclareVectorInputPort("cup_covariance", 4)
        empty = Grid2D((0.0, 0.0), self._config.cell_size, np.zeros((1, 1)))
        self.DeclareAbstractOutputPort(
            "probability_map", lambda: AbstractValue.Make(empty), self._CalcProbabilityMap,
            prerequisites_of_calc={self.input_port_ticket(self._mean.get_index()),
                                   self.input_port_ticket(self._cov.get_index())})

    def _CalcProbabilityMap(self, context, output) -> None:
        grid = probability_map(self._pdm, self._mean.Eval(context), np.reshape(self._cov.Eval(context), (2, 2)),
                               self._config, self._table)
        output.set_value(grid)
