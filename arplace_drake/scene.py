"""The kitchen scene in Drake: the B21 with two arms, a table and a cup.

Frames (:mod:`arplace_drake.frames`): world W, base B, arm mount A, tool centre point T,
cup O, table top S. The robot's base moves on prismatic x, prismatic y and revolute
theta joints (a planar joint that PD control can drive).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import pathlib

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PrismaticJoint, SpatialInertia
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker
from pydrake.systems.framework import DiagramBuilder

from arplace_drake import frames
from arplace_drake.config import Scenario
from arplace_drake.errors import ArplaceError

ARMS = ("right", "left")
BASE_JOINTS = ("base_x", "base_y", "base_theta")
# Arm folded up beside the body, clear of the table and of the other arm; radians.
TUCK = np.array([0.0, -0.35, 2.4, 0.0, 1.1, 0.0])
# Opening of each finger in the tuck configuration (fully open), metres.
FINGER_OPEN = 0.04
# Base speed when following a path (m/s), and the arms' joint speed (rad/s).
BASE_SPEED = 0.4
ARM_SPEED = 0.8
# The head camera in the base frame (models/b21.urdf, frame "camera"), metres.
CAMERA_IN_BASE = (0.2, 0.0, 1.12)


class ModelError(ArplaceError, RuntimeError):
    """A model file that does not parse or lacks what the project needs."""


@functools.cache
def models_dir() -> pathlib.Path:
    """The folder holding the models and package.xml, in a checkout or an installed wheel."""
    return pathlib.Path(str(importlib.resources.files("arplace_drake.models")))


def MakeParser(plant: MultibodyPlant) -> Parser:
    """A Parser that resolves ``package://arplace/...``."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    return parser


@dataclasses.dataclass
class SceneModels:
    """Model instances and index maps of a scene plant."""

    plant: MultibodyPlant
    robot: object
    table: object
    cup: object

    def _q_index(self, joint: str) -> int:
        return self.plant.GetJointByName(joint, self.robot).position_start()

    @property
    def base_q(self) -> np.ndarray:
        """Indices in q of the base (x, y, theta); the plant must be finalized."""
        return np.array([self._q_index(j) for j in BASE_JOINTS])

    @property
    def arm_q(self) -> dict:
        """Indices in q of each arm's 6 joints, by arm name."""
        return {a: np.array([self._q_index(f"{a}_joint{i + 1}") for i in range(6)]) for a in ARMS}

    @property
    def cup_q(self) -> np.ndarray:
        """Indices in q of the cup's (x, y) on the table top (a plant built with cup="slide")."""
        return np.array([self.plant.GetJointByName(j, self.cup).position_start() for j in ("cup_x", "cup_y")])

    @property
    def finger_q(self) -> dict:
        """Indices in q of each arm's two finger joints, by arm name."""
        return {a: np.array([self._q_index(f"{a}_{s}_finger_joint") for s in ("left", "right")])
                for a in ARMS}

    def robot_positions(self, base=(0.0, 0.0, 0.0), arms: dict | None = None,
                        fingers: float = FINGER_OPEN) -> np.ndarray:
        """A full plant position vector for the robot, cup and table at their defaults.

        Args:
            base: (x, y, theta).
            arms: joint angles per arm name (tuck where missing).
            fingers: opening of every finger joint.
        """
        q = self.plant.GetDefaultPositions().copy()
        q[self.base_q] = base
        for arm in ARMS:
            q[self.arm_q[arm]] = (arms or {}).get(arm, TUCK)
            q[self.finger_q[arm]] = fingers
        return q


def AddScene(plant: MultibodyPlant, scenario: Scenario, *, cup: str = "free") -> SceneModels:
    """Adds the robot, the table and the cup to a plant (not finalized).

    Args:
        plant: the plant to add to.
        scenario: table, cup and robot start pose.
        cup: "free" (a free body), "weld" (welded at the scenario's pose: an obstacle for
            collision checking) or "slide" (on prismatic x and y joints in the table-top
            frame, so that a collision checker can move it: positions ``cup_q``).
    """
    parser = MakeParser(plant)
    try:
        (robot,) = parser.AddModels(url="package://arplace/b21.urdf")
        (table,) = parser.AddModels(url="package://arplace/table.sdf")
        (cup_instance,) = parser.AddModels(url="package://arplace/cup.sdf")
    except Exception as e:
        raise ModelError(f"cannot parse the scene models: {e}") from None
    t = scenario.table
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table", table),
                     RigidTransform(RollPitchYaw(0, 0, t.yaw), [t.x, t.y, 0.0]))
    cup_body = plant.GetBodyByName("cup", cup_instance)
    X_WO = frames.rigid(frames.X_WO(t, (scenario.cup.x, scenario.cup.y)))
    if cup == "weld":
        plant.WeldFrames(plant.world_frame(), cup_body.body_frame(), X_WO)
    elif cup == "slide":
        S = plant.AddFrame(FixedOffsetFrame("cup_slide_origin", plant.world_frame(), frames.rigid(frames.X_WS(t))))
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
    for name, value in zip(BASE_JOINTS, (s.x, s.y, s.theta)):
        plant.GetJointByName(name, robot).set_default_positions([value])
    for arm in ARMS:
        for i in range(6):
            plant.GetJointByName(f"{arm}_joint{i + 1}", robot).set_default_positions([TUCK[i]])
        for side in ("left", "right"):
            plant.GetJointByName(f"{arm}_{side}_finger_joint", robot).set_default_positions([FINGER_OPEN])
    return SceneModels(plant=plant, robot=robot, table=table, cup=cup_instance)


def MakeSceneDiagram(scenario: Scenario, *, time_step: float = 0.002, meshcat: Meshcat | None = None):
    """A diagram with the plant and scene graph of the scenario (and Meshcat if given).

    Returns:
        (diagram, SceneModels)
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    models = AddScene(plant, scenario)
    plant.Finalize()
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(role=Role.kIllustration))
    return builder.Build(), models


def MakeCollisionChecker(scenario: Scenario, *, cup: str = "weld", env_padding: float = 0.0,
                         edge_step_size: float = 0.02) -> tuple[SceneGraphCollisionChecker, SceneModels]:
    """A collision checker for the robot against the table and the cup.

    Args:
        scenario: the scene.
        cup: "weld" (the cup is an obstacle at the scenario's pose) or "slide" (the cup's
            position on the table top is part of the configuration, at ``models.cup_q``, so
            that each trial can place it; set it far off the table to leave it out).
            Collisions between the sliding cup and the table it stands on are filtered out.
        env_padding: extra clearance between robot and environment, metres.
        edge_step_size: step when checking edges, in configuration-space units.
    """
    if cup not in ("weld", "slide"):
        raise ValueError(f"cup must be 'weld' or 'slide', not {cup!r}")
    builder = RobotDiagramBuilder(time_step=0.0)
    models = AddScene(builder.plant(), scenario, cup=cup)
    builder.plant().Finalize()
    diagram = builder.Build()
    robots = [models.robot] + ([models.cup] if cup == "slide" else [])
    checker = SceneGraphCollisionChecker(
        model=diagram, robot_model_instances=robots,
        edge_step_size=edge_step_size, env_collision_padding=env_padding)
    # The checker owns a copy of the diagram; keep the plant handle it uses.
    models.plant = checker.plant()
    if cup == "slide":
        checker.SetCollisionFilteredBetween(models.plant.GetBodyByName("cup"), models.plant.GetBodyByName("table"),
                                            True)
    return checker, models


class SceneChecker:
    """Collision checks of robot configurations in a scene whose cup slides on the table.

    A configuration is the base pose, optionally one arm's joints (the other arm tucked)
    and the cup's position on the table top; the cup is left out (moved far away) when
    no position is given.

    Args:
        scenario: the scene (its table; the cup's position is per query).
    """

    # Where a cup that is not part of a query is parked, in the table-top frame, metres.
    CUP_AWAY = (50.0, 50.0)

    def __init__(self, scenario: Scenario):
        self.checker, self.models = MakeCollisionChecker(scenario, cup="slide")
        self._q0 = self.models.robot_positions()
        self._base_q, self._arm_q, self._cup_q = self.models.base_q, self.models.arm_q, self.models.cup_q

    def q(self, base, arm: str = "right", arm_q=None, cup_xy=None) -> np.ndarray:
        """Checker positions: base, one arm (others tucked), the cup (far away when None)."""
        q = self._q0.copy()
        q[self._base_q] = base
        if arm_q is not None:
            q[self._arm_q[arm]] = arm_q
        q[self._cup_q] = cup_xy if cup_xy is not None else self.CUP_AWAY
        return q

    def free(self, q) -> bool:
        """Is the configuration collision free?"""
        return bool(self.checker.CheckConfigCollisionFree(q))

    def edge_free(self, q0, q1) -> bool:
        """Is the straight segment between two configurations collision free (Drake's edge step)?"""
        return bool(self.checker.CheckEdgeCollisionFree(q0, q1))

    def arm_of(self, q, arm: str) -> np.ndarray:
        """An arm's joints in checker positions q."""
        return q[self._arm_q[arm]]


@functools.cache
def _X_BA_matrices() -> dict:
    plant = MultibodyPlant(0.0)
    MakeParser(plant).AddModels(url="package://arplace/b21.urdf")
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    base = plant.GetFrameByName("base")
    return {arm: plant.CalcRelativeTransform(ctx, base, plant.GetFrameByName(f"{arm}_arm_mount")).GetAsMatrix4()
            for arm in ARMS}


def X_BA(arm: str = "right") -> np.ndarray:
    """4x4 pose of an arm's mount frame A in the base frame B, read from b21.urdf."""
    if arm not in ARMS:
        raise ValueError(f"arm must be one of {ARMS}, not {arm!r}")
    return _X_BA_matrices()[arm].copy()


@dataclasses.dataclass
class ArmModel:
    """An arm on its own, for inverse kinematics: the plant and its named frames."""

    plant: MultibodyPlant
    mount_frame: object
    tcp_frame: object
    # Position indices of the arm joints in q (the fingers are excluded).
    arm_q: np.ndarray


def MakeArmPlant(model_url: str = "package://arplace/powercube_arm.urdf", *,
                 mount_frame: str = "arm_arm_mount", tcp_frame: str = "arm_tcp",
                 joint_names: tuple[str, ...] | None = None) -> ArmModel:
    """A finalized plant holding one arm, with its arm-mount and TCP frames.

    Args:
        model_url: a ``package://`` URL or a file path of an URDF/SDF arm model.
        mount_frame: the frame the capability map is expressed in (A).
        tcp_frame: the tool centre point frame (T), z along the approach direction.
        joint_names: the arm's joints, in chain order (all revolute joints when None).

    Raises:
        ModelError: the file does not parse or lacks the named frames or joints.
    """
    plant = MultibodyPlant(time_step=0.0)
    parser = MakeParser(plant)
    try:
        if "://" in model_url:
            parser.AddModels(url=model_url)
        else:
            parser.AddModels(file_name=str(model_url))
    except Exception as e:
        raise ModelError(f"cannot parse arm model {model_url}: {str(e).splitlines()[0]}") from None
    named = {}
    for role, name in (("mount", mount_frame), ("tcp", tcp_frame)):
        if not plant.HasFrameNamed(name):
            raise ModelError(f"arm model {model_url} has no frame named {name!r} (the {role} frame)")
        named[role] = plant.GetFrameByName(name)
    # A model whose root body hangs free (no joint to a parent) is welded at its mount.
    mount_body = named["mount"].body()
    if not any(plant.get_joint(j).child_body().index() == mount_body.index()
               for j in plant.GetJointIndices()) and mount_body.index() != plant.world_body().index():
        plant.WeldFrames(plant.world_frame(), named["mount"])
    plant.Finalize()
    if joint_names is None:
        joints = [plant.get_joint(j) for j in plant.GetJointIndices()
                  if plant.get_joint(j).type_name() == "revolute"]
    else:
        missing = [n for n in joint_names if not plant.HasJointNamed(n)]
        if missing:
            raise ModelError(f"arm model {model_url} has no joints named {missing}")
        joints = [plant.GetJointByName(n) for n in joint_names]
    return ArmModel(plant=plant, mount_frame=plant.GetFrameByName(mount_frame),
                    tcp_frame=plant.GetFrameByName(tcp_frame),
                    arm_q=np.array([j.position_start() for j in joints]))
