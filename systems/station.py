"""The ARPLACE station: a robot, its table and cup in contact simulation, in Drake's station style.

:func:`MakeArplaceStation` is what ``MakeHardwareStation(scenario, meshcat)`` is in Drake's
``examples/hardware_sim`` and the manipulation course's ``station.py``: one builder that takes the
scenario (the robot is the scenario's) and returns a Diagram with named, exported ports, which
a user's own diagram adds and connects to. Inside: the plant (discrete, SAP contact, 2 ms) and
scene graph with the robot, the table and the cup (:func:`arplace_drake.scene.AddScene`), the robot's PD
control of every actuated joint (:func:`arplace_drake.robot.control.AddRobotPdControl`),
:class:`~arplace_drake.systems.perception.ScenePerception`, and a MeshcatVisualizer when given a
Meshcat.

Exported ports (the frames they are in):

* input ``desired_state``: the desired [q; v] of the robot's one-DOF joints (the order of
  :class:`arplace_drake.robot.control.RobotPd`);
* outputs ``plant_state`` (the plant's state), ``body_poses`` (every body's pose in the world),
  ``camera_position`` (3, W), ``true_cup`` (2, the table-top frame S), ``base_pose`` (3, W).
"""

from __future__ import annotations

import dataclasses

from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, DiscreteContactApproximation
from pydrake.systems.framework import Diagram, DiagramBuilder

from arplace_drake.packages import MakeParser
from arplace_drake.robot.control import AddRobotPdControl
from arplace_drake.scenario import ArplaceScenario, scenario_robot
from arplace_drake.scene import AddScene
from arplace_drake.systems.perception import ScenePerception
from arplace_drake.trials.physics import STEP


@dataclasses.dataclass
class ArplaceStation:
    """What :func:`MakeArplaceStation` built: the Diagram to add, and its parts for planners."""

    diagram: Diagram
    plant: object
    scene_graph: object
    models: object
    # The robot's PD control (its joint order, the knots' layout): what a supervisor needs.
    pd: object
    visualizer: object = None

    @property
    def robot(self):
        """The station's robot."""
        return self.models.robot


def MakeArplaceStation(
    scenario: ArplaceScenario, meshcat=None, *, parser_prefinalize_callback=None, name: str = "arplace_station"
) -> ArplaceStation:
    """The station of a scenario (see the module docstring).

    Args:
        scenario: the robot, the table's pose, the *true* cup (table-top frame) and the robot's start.
        meshcat: draw the simulation here when given (illustration geometry).
        parser_prefinalize_callback: called with a Parser of the plant before it is finalized,
            to add models of your own (a shelf, a second cup); it may not move the robot.
        name: the Diagram's name.

    Returns:
        An :class:`ArplaceStation`; add ``station.diagram`` to your builder.
    """
    robot = scenario_robot(scenario)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=STEP)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    models = AddScene(plant, scenario, robot=robot)
    if parser_prefinalize_callback is not None:
        parser_prefinalize_callback(MakeParser(plant))
    plant.Finalize()
    pd = AddRobotPdControl(builder, plant, models)
    perception = builder.AddNamedSystem("perception", ScenePerception(plant, models, scenario.table))
    builder.Connect(plant.get_state_output_port(), perception.GetInputPort("plant_state"))
    builder.Connect(plant.get_body_poses_output_port(), perception.GetInputPort("body_poses"))
    builder.ExportInput(pd.desired_state, "desired_state")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    for port in ("camera_position", "true_cup", "base_pose"):
        builder.ExportOutput(perception.GetOutputPort(port), port)
    viz = None
    if meshcat is not None:
        viz = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration)
        )
    diagram = builder.Build()
    diagram.set_name(name)
    return ArplaceStation(diagram, plant, scene_graph, models, pd, viz)
