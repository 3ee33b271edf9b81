"""The ARPLACE probability map as a Drake system."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from arplace_drake.config import ArplaceConfig, TablePose
from arplace_drake.errors import ArplaceError
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.probability_map import ProbabilityMap, probability_map
from arplace_drake.task import load_task

log = logging.getLogger(__name__)


class ArplaceSystem(LeafSystem):
    """Probability map of successful grasp base positions (§VI-B).

    .. pydrake_system::
        name: ArplaceSystem
        input_ports:
        - cup_mean
        - cup_covariance
        output_ports:
        - probability_map
        - valid

    Ports and their frames: ``cup_mean`` (2) is the believed cup's (x, y) in the **table-top
    frame** and ``cup_covariance`` (4, a row-major 2x2) its covariance in that frame, m^2;
    ``probability_map`` is a :class:`arplace_drake.probability_map.ProbabilityMap` in the **world frame** with
    values in [0, 1]; ``valid`` (1) is 1 when the map was computed from the belief and 0
    when the belief could not be used.

    The system never raises in a Calc, so a user's ``Simulator`` keeps running: a belief it
    cannot use (a covariance that is not symmetric positive semi-definite, NaN, a cup off the
    table top) gives an empty map (``ProbabilityMap.empty`` at the table's centre) and ``valid``
    0, and the reason is logged once per new reason. The Monte-Carlo draws come from the
    config's seed, so the calc is pure and cached per context.

    Args:
        model: the ARPLACE model (or a fitted PDM, a one-arm model).
        config: samples, cell size, extent and seed.
        table: the table's (the task's furniture's) pose in the world (the map's frame depends on it).
        task: the task the model was learnt for (:func:`arplace_drake.task.load_task` takes it;
            None: the cup): where its object may stand.
    """

    def __init__(self, model, config: ArplaceConfig | None = None, table: TablePose | None = None, task=None):
        super().__init__()
        self.set_name("arplace")  # a readable default name, as Drake's own systems have
        self._model, self._config, self._table = ArplaceModel.of(model), config or ArplaceConfig(), table or TablePose()
        self._task = load_task(task)
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self._cov = self.DeclareVectorInputPort("cup_covariance", 4)
        depends = {self.input_port_ticket(self._mean.get_index()), self.input_port_ticket(self._cov.get_index())}
        self._empty = ProbabilityMap.empty((self._table.x, self._table.y), self._config.cell_size)
        self._result = self.DeclareCacheEntry(
            "map_and_validity",
            ValueProducer(allocate=AbstractValue.Make((self._empty, 0.0)).Clone, calc=self._CalcResult),
            prerequisites_of_calc=depends,
        )
        self._last_reason = None
        self.DeclareAbstractOutputPort(
            "probability_map",
            lambda: AbstractValue.Make(self._empty),
            lambda c, o: o.set_value(self._result.Eval(c)[0]),
            prerequisites_of_calc={self._result.ticket()},
        )
        self.DeclareVectorOutputPort(
            "valid",
            1,
            lambda c, o: o.SetFromVector([self._result.Eval(c)[1]]),
            prerequisites_of_calc={self._result.ticket()},
        )

    @property
    def table(self) -> TablePose:
        """The table's pose in the world."""
        return self._table

    def _CalcResult(self, context, value) -> None:
        mean, cov = self._mean.Eval(context), np.reshape(self._cov.Eval(context), (2, 2))
        try:
            value.set_value((probability_map(self._model, mean, cov, self._config, self._table, self._task), 1.0))
        except (ArplaceError, ValueError, np.linalg.LinAlgError) as e:
            reason = str(e)
            if reason != self._last_reason:
                log.warning(
                    "ArplaceSystem: belief not usable (mean %s): %s; the map is empty and valid = 0",
                    np.round(mean, 3).tolist(),
                    reason,
                )
                self._last_reason = reason
            value.set_value((self._empty, 0.0))
