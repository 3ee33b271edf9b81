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
from arplace_drake.probability_map import ProbabilityMap
from arplace_drake.task import load_task


class _HeldGoal(LeafSystem):
    """A selector whose answer holds its last good value while its inputs cannot give one.

    The answer (a vector whose first two entries are the goal (x, y)) is computed once per
    input change into a cache entry (:meth:`_Answer`: the answer, or NaN when the inputs
    cannot give one). Every ``period`` seconds a good answer is copied into discrete state,
    with a flag that one was seen; the outputs read the cached answer when it is good, else
    the held one. ``goal_valid`` (1) is 1 whenever ``base_goal`` holds a goal from a good
    input (now, or held from an earlier one), from the first evaluation on: 0 only until the
    first good goal.
    """

    def _DeclareHeldAnswer(self, period: float, width: int, inputs) -> None:
        """Declares the answer's cache entry (depending on ``inputs``), the held state and ``goal_valid``."""
        self._width = width
        self._held = self.DeclareDiscreteState(width + 1)
        self._now = self.DeclareCacheEntry(
            "answer",
            ValueProducer(allocate=AbstractValue.Make(np.full(width, np.nan)).Clone, calc=self._CalcNow),
            prerequisites_of_calc={self.input_port_ticket(p.get_index()) for p in inputs},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Refresh)
        self.DeclareVectorOutputPort(
            "goal_valid",
            1,
            lambda c, o: o.SetAtIndex(0, self._answer(c)[1]),
            prerequisites_of_calc={self._now.ticket(), self.discrete_state_ticket(self._held)},
        )

    def _Answer(self, context) -> np.ndarray | None:
        """The answer from the inputs now, or None when they cannot give one."""
        raise NotImplementedError

    def _CalcNow(self, context, value) -> None:
        answer = self._Answer(context)
        ok = answer is not None and np.all(np.isfinite(answer[:2]))
        value.set_value(np.asarray(answer, float) if ok else np.full(self._width, np.nan))

    def _Refresh(self, context, state) -> None:
        now = self._now.Eval(context)
        if np.all(np.isfinite(now[:2])):
            state.get_mutable_vector(self._held).SetFromVector([*now, 1.0])

    def _answer(self, context) -> tuple[np.ndarray, float]:
        """(the answer the outputs give, 1.0 if it comes from a good input now or before)."""
        now = self._now.Eval(context)
        if np.all(np.isfinite(now[:2])):
            return now, 1.0
        held = context.get_discrete_state(self._held).get_value()
        return held[:-1].copy(), float(held[-1])

    def _DeclareAnswerOutput(self, name: str, indices) -> None:
        self.DeclareVectorOutputPort(
            name,
            len(indices),
            lambda c, o: o.SetFromVector(self._answer(c)[0][list(indices)]),
            prerequisites_of_calc={self._now.ticket(), self.discrete_state_ticket(self._held)},
        )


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

    Ports and their frames: ``probability_map`` a ProbabilityMap in the **world frame** (an
    empty one gives no goal); ``valid`` (1, optional: unconnected means valid) the map's validity, as
    :class:`~arplace_drake.systems.ArplaceSystem` outputs it; ``base_goal`` (2) the goal's
    (x, y) in the **world frame**; ``goal_pose`` (3) the base pose (x, y, heading) in the
    **world frame** there, facing the believed cup (the pose a base controller drives to);
    ``goal_probability`` (1) the success probability the map reports for the goal: with a
    calibrated map, the goal calibration's (:func:`arplace_drake.goals.goal_probability`),
    which corrects the best-of-many-cells bias and so can differ from, even exceed, the
    goal cell's own value in the map; ``goal_valid`` (1) 0 until a valid map gave a goal.
    While the map is not valid the goal, the arm and the probability hold their last values
    (refreshed every ``period`` s). The map is read once per change of its inputs (a cache
    entry), however many outputs are evaluated.
    """

    def __init__(self, period: float = 0.05):
        super().__init__()
        self._map = self.DeclareAbstractInputPort("probability_map", AbstractValue.Make(ProbabilityMap.empty()))
        self._valid = self.DeclareVectorInputPort("valid", 1)
        # The answer: goal x, y, heading facing the believed cup, arm, goal probability.
        self._DeclareHeldAnswer(period, 5, (self._map, self._valid))
        self.set_name("arplace_goal_selector")  # a readable default name, as Drake's own systems have
        self._DeclareAnswerOutput("base_goal", (0, 1))
        self._DeclareAnswerOutput("goal_pose", (0, 1, 2))
        self._DeclareAnswerOutput("arm", (3,))
        self._DeclareAnswerOutput("goal_probability", (4,))

    def _Answer(self, context) -> np.ndarray | None:
        if self._valid.HasValue(context) and self._valid.Eval(context)[0] < 0.5:
            return None
        grid = self._map.Eval(context)
        if grid.is_empty:
            return None
        goal = arplace_goal(grid)
        heading = frames.facing(goal, grid.belief)[2]
        return np.array([*goal, heading, float(arm_to_use(grid, goal[None])[0]), goal_probability(grid, goal)])


class FixedGoalSelector(_HeldGoal):
    """The paper's FIXED: always the same offset from the believed cup, clear of the table.

    Give your robot's a-priori offset
    (:func:`arplace_drake.goals.robot_fixed_offset` of its capability map)
    and its edge clearance (metres, or the function of the base's heading that
    :func:`arplace_drake.goals.robot_clearance` returns); the defaults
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

    def __init__(
        self,
        table: TablePose | None = None,
        offset=FIXED_TUNED_OFFSET,
        clearance=FIXED_EDGE_CLEARANCE,
        period: float = 0.05,
        task=None,
    ):
        super().__init__()
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self._DeclareHeldAnswer(period, 2, (self._mean,))
        self.set_name("fixed_goal_selector")  # a readable default name, as Drake's own systems have
        self._table, self._offset, self._clearance = table or TablePose(), np.asarray(offset, float), clearance
        self._task = load_task(task)  # its furniture's front edge and support frame (None: the cup's table)
        self._DeclareAnswerOutput("base_goal", (0, 1))

    def _Answer(self, context) -> np.ndarray | None:
        mean = self._mean.Eval(context)
        ok = np.all(np.isfinite(mean))
        return fixed_goal(mean, self._table, self._offset, self._clearance, self._task) if ok else None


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
        self.set_name("pose_goal_selector")  # a readable default name, as Drake's own systems have
        self._model, self._headings = model, np.asarray(headings, float)
        self._table, self._rect = table or TablePose(), ExplorationConfig()
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self._pose = self.DeclareCacheEntry(
            "pose",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(3)).Clone, calc=self._CalcPose),
            prerequisites_of_calc={self.input_port_ticket(self._mean.get_index())},
        )
        self.DeclareVectorOutputPort(
            "base_goal",
            2,
            lambda c, o: o.SetFromVector(self._pose.Eval(c)[:2]),
            prerequisites_of_calc={self._pose.ticket()},
        )
        self.DeclareVectorOutputPort(
            "heading_offset",
            1,
            lambda c, o: o.SetFromVector(self._pose.Eval(c)[2:]),
            prerequisites_of_calc={self._pose.ticket()},
        )

    def _CalcPose(self, context, value) -> None:
        pose, _ = self._model.best_pose(self._rect.lower, self._rect.upper, self._headings)
        X = frames.X_WO(self._table, self._mean.Eval(context))
        value.set_value(np.array([*(X[:2, 3] + X[:2, :2] @ pose[:2]), pose[2]]))
