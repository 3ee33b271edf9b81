"""The kitchen scene in Drake: a robot (any robot description), the task's furniture, object and obstacles.

The scenario's task (:mod:`arplace_drake.task`; the paper's cup on its table by default) says
which models; the scenario's ``table`` pose places the furniture (and the obstacles with it).

Frames (:mod:`arplace_drake.frames`): world W, base B, arm mount A, tool centre point T,
cup O, table top S. The robot's base moves on prismatic x, prismatic y and revolute
theta joints (a planar joint that PD control can drive); which joints those are, and each
arm's and gripper's, comes from the robot's description (:mod:`arplace_drake.robot`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PrismaticJoint, SpatialInertia
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker
from pydrake.systems.framework import DiagramBuilder

from arplace_drake import frames
from arplace_drake.packages import MakeParser, ModelError
from arplace_drake.robot import AddRobot, Robot, RobotModels, load_robot
from arplace_drake.robot.slots import ArmSlots
from arplace_drake.scenario import ArplaceScenario
from arplace_drake.task import Task, load_task
from arplace_drake.task.geometry import add_model, model_frame


@dataclasses.dataclass
class SceneModels:
    """Model instances and index maps of a scene plant."""

    plant: MultibodyPlant
    robot: Robot
    # The robot's model instances (one per model file of its description).
    robot_instances: RobotModels
    # The task's furniture (the table) and object (the cup) model instances, and its obstacles'.
    table: object
    cup: object
    task: Task = None
    obstacles: list = dataclasses.field(default_factory=list)

    def _q_index(self, joint: str) -> int:
        return self.plant.GetJointByName(joint).position_start()

    @property
    def base_q(self) -> np.ndarray:
        """Indices in q of the base (x, y, theta); the plant must be finalized."""
        return np.array([self._q_index(j) for j in self.robot.description.base.joints])

    @property
    def arm_q(self) -> dict:
        """Indices in q of each arm's joints, by arm name."""
        return {a.name: np.array([self._q_index(j) for j in a.joints]) for a in self.robot.description.arms}

    def arm_slots(self, index_of=None) -> dict:
        """Where each arm's configuration goes (:class:`ArmSlots`), by arm name: in q, or by ``index_of``.

        ``index_of`` maps a joint's name to its place in another vector (the PD controller's).
        """
        index_of = index_of or self._q_index
        d = self.robot.description
        return {a.name: ArmSlots.of(a, d.base.joints, index_of) for a in d.arms}

    @property
    def cup_q(self) -> np.ndarray:
        """Indices in q of the cup's (x, y) on the table top (a plant built with cup="slide")."""
        return np.array([self.plant.GetJointByName(j, self.cup).position_start() for j in ("cup_x", "cup_y")])

    @property
    def finger_q(self) -> dict:
        """Indices in q of each arm's finger joints, by arm name."""
        return {
            a.name: np.array([self._q_index(j) for j in a.gripper.finger_joints]) for a in self.robot.description.arms
        }

    def robot_positions(
        self, base=(0.0, 0.0, 0.0), arms: dict | None = None, fingers: float | None = None
    ) -> np.ndarray:
        """A full plant position vector for the robot, cup and table at their defaults.

        Args:
            base: (x, y, theta).
            arms: joint angles per arm name (tuck where missing).
            fingers: opening of every finger joint (None: each gripper's open position).
        """
        q = self.plant.GetDefaultPositions().copy()
        q[self.base_q] = base
        slots, finger_q = self.arm_slots(), self.finger_q
        for name, arm in self.robot.arms.items():
            slots[name].write(q, (arms or {}).get(name, arm.tuck))
            q[finger_q[name]] = arm.gripper.positions(arm.gripper.open if fingers is None else fingers)
        return q


def AddScene(
    plant: MultibodyPlant,
    scenario: ArplaceScenario,
    *,
    robot: Robot | str | None = None,
    cup: str = "free",
    task: Task | str | None = None,
) -> SceneModels:
    """Adds the robot and the task's furniture, object and obstacles to a plant (not finalized).

    Args:
        plant: the plant to add to.
        scenario: the furniture's pose, the object's and the robot's start pose.
        robot: the robot (anything :func:`arplace_drake.robot.load_robot` takes; None: the B21).
        cup: the object: "free" (a free body), "weld" (welded at the scenario's pose: an obstacle for
            collision checking) or "slide" (on prismatic x and y joints in the support
            frame S, so that a collision checker can move it: positions ``cup_q``).
        task: the task (anything :func:`arplace_drake.task.load_task` takes; None: the scenario's).
    """
    robot = load_robot(robot)
    task = load_task(task if task is not None else scenario.task)
    instances = AddRobot(plant, robot.description)
    parser = MakeParser(plant)
    where = task.description.source or "task"
    try:
        table = add_model(parser, task.model_paths["furniture"], f"{where}: furniture.model")
        cup_instance = add_model(parser, task.model_paths["object"], f"{where}: object.model")
        obstacles = [
            add_model(parser, task.model_paths[f"obstacles[{k}]"], f"{where}: obstacles[{k}].model")
            for k in range(len(task.description.obstacles))
        ]
    except Exception as e:
        raise ModelError(f"cannot add the task's models: {e}") from None
    t = scenario.table
    X_WF = RigidTransform(RollPitchYaw(0, 0, t.yaw), [t.x, t.y, 0.0])
    plant.WeldFrames(plant.world_frame(), model_frame(plant, table), X_WF)
    for instance, o in zip(obstacles, task.description.obstacles):
        X_FP = RigidTransform(RollPitchYaw(0, 0, o.pose.yaw), [o.pose.x, o.pose.y, 0.0])
        plant.WeldFrames(plant.world_frame(), model_frame(plant, instance), X_WF @ X_FP)
    cup_body = plant.GetBodyByName(task.object_body, cup_instance)
    X_WO = frames.rigid(task.X_WO(t, (scenario.cup.x, scenario.cup.y)))
    if cup == "weld":
        plant.WeldFrames(plant.world_frame(), cup_body.body_frame(), X_WO)
    elif cup == "slide":
        S = plant.AddFrame(FixedOffsetFrame("cup_slide_origin", plant.world_frame(), frames.rigid(task.X_WS(t))))
        slider = plant.AddRigidBody("cup_x_slider", cup_instance, SpatialInertia.SolidSphereWithMass(0.01, 0.01))
        plant.AddJoint(PrismaticJoint("cup_x", S, slider.body_frame(), [1.0, 0.0, 0.0]))
        plant.AddJoint(PrismaticJoint("cup_y", slider.body_frame(), cup_body.body_frame(), [0.0, 1.0, 0.0]))
        plant.GetJointByName("cup_x").set_default_positions([scenario.cup.x])
        plant.GetJointByName("cup_y").set_default_positions([scenario.cup.y])
    elif cup == "free":
        plant.SetDefaultFloatingBaseBodyPose(cup_body, X_WO)
    else:
        raise ValueError(f"cup must be 'free', 'weld' or 'slide', not {cup!r}")
    s = scenario.robot_start
    for name, value in zip(robot.description.base.joints, (s.x, s.y, s.theta)):
        plant.GetJointByName(name).set_default_positions([value])
    robot.set_default_tuck(plant)
    return SceneModels(
        plant=plant,
        robot=robot,
        robot_instances=instances,
        table=table,
        cup=cup_instance,
        task=task,
        obstacles=obstacles,
    )


def MakeSceneDiagram(
    scenario: ArplaceScenario,
    *,
    robot: Robot | str | None = None,
    time_step: float = 0.002,
    meshcat: Meshcat | None = None,
):
    """A diagram with the plant and scene graph of the scenario and robot (and Meshcat if given).

    Returns:
        (diagram, SceneModels)
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    models = AddScene(plant, scenario, robot=robot)
    plant.Finalize()
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    return builder.Build(), models


def MakeCollisionChecker(
    scenario: ArplaceScenario,
    *,
    robot: Robot | str | None = None,
    cup: str = "weld",
    task: Task | str | None = None,
    env_padding: float = 0.0,
    edge_step_size: float = 0.02,
) -> tuple[SceneGraphCollisionChecker, SceneModels]:
    """A collision checker for the robot against the table and the cup.

    Args:
        scenario: the scene.
        robot: the robot (None: the B21).
        cup: "weld" (the cup is an obstacle at the scenario's pose) or "slide" (the cup's
            position on the table top is part of the configuration, at ``models.cup_q``, so
            that each trial can place it; set it far off the table to leave it out).
            Collisions between the sliding cup and the table it stands on are filtered out.
        task: the task (None: the scenario's).
        env_padding: extra clearance between robot and environment, metres.
        edge_step_size: step when checking edges, in configuration-space units.
    """
    if cup not in ("weld", "slide"):
        raise ValueError(f"cup must be 'weld' or 'slide', not {cup!r}")
    builder = RobotDiagramBuilder(time_step=0.0)
    models = AddScene(builder.plant(), scenario, robot=robot, cup=cup, task=task)
    builder.plant().Finalize()
    diagram = builder.Build()
    robots = models.robot_instances.all() + ([models.cup] if cup == "slide" else [])
    checker = SceneGraphCollisionChecker(
        model=diagram, robot_model_instances=robots, edge_step_size=edge_step_size, env_collision_padding=env_padding
    )
    # The checker owns a copy of the diagram; keep the plant handle it uses.
    models.plant = checker.plant()
    if cup == "slide":
        plant = models.plant
        obj = plant.GetBodyByName(models.task.object_body, models.cup)
        for i in plant.GetBodyIndices(models.table):
            checker.SetCollisionFilteredBetween(obj, plant.get_body(i), True)
    return checker, models


class SceneChecker:
    """Collision checks of robot configurations in a scene whose cup slides on the table.

    A configuration is the base pose, optionally one arm's configuration (the other arms tucked;
    an arm that turns the base turns it from the pose given)
    and the cup's position on the table top; the cup is left out (moved far away) when
    no position is given.

    Args:
        scenario: the scene (its table; the cup's position is per query).
        robot: the robot (None: the B21).
        task: the task (None: the scenario's).
    """

    # Where a cup that is not part of a query is parked, in the table-top frame, metres.
    CUP_AWAY = (50.0, 50.0)

    def __init__(self, scenario: ArplaceScenario, robot: Robot | str | None = None, task: Task | str | None = None):
        self.checker, self.models = MakeCollisionChecker(scenario, robot=robot, cup="slide", task=task)
        self.robot = self.models.robot
        self._q0 = self.models.robot_positions()
        self._base_q, self._cup_q, self._slots = self.models.base_q, self.models.cup_q, self.models.arm_slots()

    def q(self, base, arm: str = "", arm_q=None, cup_xy=None) -> np.ndarray:
        """Checker positions: base, one arm (others tucked), the cup (far away when None)."""
        q = self._q0.copy()
        q[self._base_q] = base
        if arm_q is not None:
            self._slots[arm].write(q, arm_q)
        q[self._cup_q] = cup_xy if cup_xy is not None else self.CUP_AWAY
        return q

    def free(self, q) -> bool:
        """Is the configuration collision free?"""
        return bool(self.checker.CheckConfigCollisionFree(q))

    def edge_free(self, q0, q1) -> bool:
        """Is the straight segment between two configurations collision free (Drake's edge step)?"""
        return bool(self.checker.CheckEdgeCollisionFree(q0, q1))

    def without_cup(self, q) -> np.ndarray:
        """Checker positions q with the cup moved away."""
        q = np.array(q, float)
        q[self._cup_q] = self.CUP_AWAY
        return q
