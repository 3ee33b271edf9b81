"""Systems that read the plant for the ARPLACE chain (camera position, true cup) and draw its map in Meshcat."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from arplace_drake import frames
from arplace_drake.probability_map import ProbabilityMap
from arplace_drake.viz.meshcat import AddProbabilityMapToMeshcat


class ScenePerception(LeafSystem):
    """The camera's position and the true cup, read from the plant's state.

    .. pydrake_system::
        name: ScenePerception
        input_ports:
        - plant_state
        - body_poses
        output_ports:
        - camera_position
        - true_cup
        - base_pose

    ``plant_state`` is the plant's state and ``body_poses`` its body poses in the world (connect
    the plant's ports of those names; no private plant context is kept, so one diagram may run
    in several contexts). ``camera_position`` (3) is the robot's camera in the **world frame**; ``true_cup`` (2)
    the cup's (x, y) in the **table-top frame**; ``base_pose`` (3) the base's (x, y, theta) in
    the world.
    """

    def __init__(self, plant, models, table):
        super().__init__()
        self.set_name("scene_perception")  # a readable default name, as Drake's own systems have
        self._plant, self._models, self._table = plant, models, table
        self._cup = plant.GetBodyByName(models.task.object_body, models.cup).index()
        self._X_FS = models.task.X_FS  # the task's support frame in its furniture
        self._base_q = models.base_q
        self._camera = np.asarray(models.robot.camera_in_base, float)
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort("camera_position", 3, self._CalcCamera)
        self.DeclareVectorOutputPort("true_cup", 2, self._CalcCup)
        self.DeclareVectorOutputPort("base_pose", 3, self._CalcBase)

    def _CalcBase(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._state.Eval(context)[self._base_q])

    def _CalcCamera(self, context, output: BasicVector) -> None:
        output.SetFromVector(frames.point_in_world(self._state.Eval(context)[self._base_q], self._camera))

    def _CalcCup(self, context, output: BasicVector) -> None:
        p = self._poses.Eval(context)[self._cup].translation()
        output.SetFromVector(frames.world_to_table(self._table, p[:2], self._X_FS))


class ProbabilityMapVisualizer(LeafSystem):
    """Draws the ARPLACE map on Meshcat's floor and the goal, when either changes.

    .. pydrake_system::
        name: ProbabilityMapVisualizer
        input_ports:
        - probability_map
        - base_goal
    """

    def __init__(self, meshcat, period: float = 0.25, goal_radius: float = 0.35):
        super().__init__()
        self.set_name("probability_map_visualizer")  # a readable default name, as Drake's own systems have
        self._meshcat, self._drawn, self._goal_radius = meshcat, None, goal_radius
        self._map = self.DeclareAbstractInputPort("probability_map", AbstractValue.Make(ProbabilityMap.empty()))
        self._goal = self.DeclareVectorInputPort("base_goal", 2)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._Draw)
        self.DeclareForcedPublishEvent(self._Draw)

    def _Draw(self, context) -> EventStatus:
        grid = self._map.Eval(context) if self._map.HasValue(context) else None
        goal = self._goal.Eval(context).copy()
        if grid is None or grid.is_empty:
            return EventStatus.DidNothing()
        key = ((grid.origin, grid.values.tobytes()), tuple(np.round(goal, 4)))
        if key != self._drawn:
            AddProbabilityMapToMeshcat(self._meshcat, grid, goal=goal, goal_radius=self._goal_radius)
            self._drawn = key
        return EventStatus.Succeeded()
