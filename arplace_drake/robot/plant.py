"""Putting a robot's model files into a Drake plant, and an arm's model on its own."""

from __future__ import annotations

import dataclasses
import logging
import pathlib

import numpy as np
from pydrake.common.yaml import yaml_dump
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import LoadModelDirectivesFromString, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import (
    JointActuatorIndex,
    ModelInstanceIndex,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import DiagramBuilder

from arplace_drake.errors import ConfigError, reason, shown
from arplace_drake.model_files import ModelFileError, ModelParseError, ModelRoots, check_model_tree
from arplace_drake.packages import MakeParser, ModelError
from arplace_drake.robot.description import RobotDescription
from arplace_drake.robot.slots import Followers
from arplace_drake.robot.tcp_offset import add_tcp_frame

log = logging.getLogger(__name__)


@dataclasses.dataclass
class RobotModels:
    """The robot's model instances in a plant, by model name (in the description's order)."""

    instances: dict

    def all(self) -> list:
        """Every model instance of the robot."""
        return list(self.instances.values())


def AddRobot(plant: MultibodyPlant, robot: RobotDescription) -> RobotModels:
    """Adds the robot's models to a plant (not finalized) with Drake's ProcessModelDirectives.

    Each ``add_model`` file is checked first (it and every file it names lie where they may:
    :meth:`RobotDescription.model_file`). The deprecated ``models:`` list is turned into the same
    directives, one model at a time (a weld without ``child`` takes the model's root body), and
    a message says so once per description.

    Raises:
        ConfigError: a model file that does not parse, a directive Drake refuses, or a weld frame
            a model does not have, named by the description's field.
    """
    parser = _robot_parser(plant, robot)
    where = robot.source or robot.name
    files = {}
    for k, m in enumerate(robot.model_files()):
        try:
            files[m.name] = robot.model_file(k).as_uri()
        except ModelFileError as e:
            raise ConfigError(str(e)) from None
    if robot.models:
        _say_deprecated(where)
        directives = _directives_of_models(robot, files, where)
    else:
        directives = [
            {"add_model": {**d["add_model"], "file": files[d["add_model"]["name"]]}} if "add_model" in d else d
            for d in robot.directives
        ]
    instances = {}
    _process(plant, parser, directives, where, "models" if robot.models else "directives", instances)
    for k, arm in enumerate(robot.arms):
        if arm.tcp_offset.frame:  # on a frame of the arm's model, or of a hand welded to it
            models = [instances[arm.model], *(i for i in instances.values() if i != instances[arm.model])]
            tcp = arm.tcp_offset
            add_tcp_frame(plant, models, arm.tcp_frame, tcp.frame, tcp.numbers(), f"{where}: arms[{k}].tcp_offset")
    if robot.base.add_joints:
        _add_base_joints(plant, robot, instances, where)
    _add_missing_actuators(plant, robot, instances)
    return RobotModels(instances)


# Mass (kg) and rotational inertia (kg m^2) of the two bodies between the added base joints.
BASE_JOINT_BODY_MASS, BASE_JOINT_BODY_INERTIA = 1e-3, 1e-6


def _add_base_joints(plant: MultibodyPlant, robot: RobotDescription, instances: dict, where: str) -> None:
    """Adds prismatic x, prismatic y and revolute theta joints from the world to the base frame's body.

    For a model as it ships, whose base has no such joints (``base.add_joints``): the base frame's
    body must be a root (no joint to a parent yet: the URDF's floating root). Two small bodies
    carry the x and y motions; the joints take the names of ``base.joints``.
    """
    first = next(iter(instances.values()))
    frames = [m for m in instances.values() if plant.HasFrameNamed(robot.base.frame, m)]
    if len(frames) != 1:
        raise ConfigError(f"{where}: base.frame: the models have no frame {shown(robot.base.frame)} (or several)")
    frame = plant.GetFrameByName(robot.base.frame, frames[0])
    body = frame.body()
    if _parent_joint(plant, body) is not None:
        raise ConfigError(
            f"{where}: base.add_joints: the base frame's body {body.name()} already has a joint to a parent; "
            f"add_joints is for a base with none (a planar, floating or fixed URDF root)"
        )
    inertia = SpatialInertia(
        BASE_JOINT_BODY_MASS, np.zeros(3), UnitInertia(*(3 * [BASE_JOINT_BODY_INERTIA / BASE_JOINT_BODY_MASS]))
    )
    x_name, y_name, theta_name = robot.base.joints
    bx = plant.AddRigidBody(f"{x_name}_body", first, inertia)
    by = plant.AddRigidBody(f"{y_name}_body", first, inertia)
    plant.AddJoint(PrismaticJoint(x_name, plant.world_frame(), bx.body_frame(), [1.0, 0.0, 0.0]))
    plant.AddJoint(PrismaticJoint(y_name, bx.body_frame(), by.body_frame(), [0.0, 1.0, 0.0]))
    plant.AddJoint(RevoluteJoint(theta_name, by.body_frame(), frame, [0.0, 0.0, 1.0]))


def _add_missing_actuators(plant: MultibodyPlant, robot: RobotDescription, instances: dict) -> None:
    """Gives every joint the robot drives (base, arms and their followers, fingers) an actuator where its file has none.

    A URDF as it ships often has no ``<transmission>``; Drake's PD control needs an actuator per
    driven joint. Joints the description does not name, or does not find, are left alone (the
    description's own check names a missing joint). The actuator's effort limit is the joint's
    own (URDF ``<limit effort>``) when it has one, else unlimited.
    """
    # Before Finalize only the plant-wide actuator indices are complete (not those per instance).
    actuated = {plant.get_joint_actuator(JointActuatorIndex(i)).joint().index() for i in range(plant.num_actuators())}
    names = [*robot.base.joints, *(j for a in robot.arms for j in (*a.joints, *a.mimic, *a.gripper.finger_joints))]
    for name in dict.fromkeys(names):
        found = [plant.GetJointByName(name, m) for m in instances.values() if plant.HasJointNamed(name, m)]
        if len(found) != 1 or found[0].index() in actuated or found[0].num_velocities() != 1:
            continue
        joint = found[0]
        effort = joint.effort_limits()[0] if hasattr(joint, "effort_limits") else float("inf")
        effort = float(effort) if np.isfinite(effort) and effort > 0 else float("inf")
        plant.AddJointActuator(f"{name}_actuator", joint, effort)


def _parent_joint(plant: MultibodyPlant, body):
    """The joint whose child the body is (before Finalize), or None (it would float)."""
    return next(
        (
            plant.get_joint(j)
            for j in plant.GetJointIndices()
            if plant.get_joint(j).child_body().index() == body.index()
        ),
        None,
    )


def _robot_parser(plant: MultibodyPlant, robot: RobotDescription):
    """A Parser of the plant that resolves the project's package and the description's packages."""
    parser = MakeParser(plant)
    for name, folder in robot.model_roots().packages.items():
        if not parser.package_map().Contains(name):
            parser.package_map().Add(name, str(folder))
    return parser


def _directives_of_models(robot: RobotDescription, files: dict, where: str) -> list:
    """The deprecated ``models:`` list as model directives (a weld without ``child`` takes the model's root body)."""
    directives = []
    for k, m in enumerate(robot.models):
        directives.append({"add_model": {"name": m.name, "file": files[m.name]}})
        if not k:
            continue
        child = m.child
        if not child:  # its root body: parse the file on its own to find it
            scratch = MultibodyPlant(0.0)
            parser = _robot_parser(scratch, robot)
            try:
                (instance,) = parser.AddModels(url=files[m.name])
            except Exception as e:
                raise ConfigError(f"{where}: models[{k}] ({shown(m.url)}) does not parse: {reason(e)}") from None
            child = scratch.get_body(scratch.GetBodyIndices(instance)[0]).name()
        directives.append({"add_weld": {"parent": m.parent, "child": f"{m.name}::{child}"}})
    return directives


def _process(plant, parser, directives: list, where: str, field: str, instances: dict) -> None:
    """Processes directives with Drake's ProcessModelDirectives, adding the models to ``instances``."""
    try:
        parsed = LoadModelDirectivesFromString(yaml_dump({"directives": directives}))
        for info in ProcessModelDirectives(parsed, plant, parser):
            instances[info.model_name] = info.model_instance
    except Exception as e:
        raise ConfigError(f"{where}: {field} does not load: {reason(e)}") from None


_DEPRECATED_SAID: set = set()


def _say_deprecated(where: str) -> None:
    if where not in _DEPRECATED_SAID:
        _DEPRECATED_SAID.add(where)
        log.warning(
            "%s: 'models:' is deprecated: write Drake's model directives instead (directives: "
            "- add_model: {name, file} ... - add_weld: {parent: 'base::frame', child: 'arm::frame'})",
            where,
        )


@dataclasses.dataclass
class ArmModel:
    """An arm on its own, for inverse kinematics: the plant and its named frames."""

    plant: MultibodyPlant
    mount_frame: object
    tcp_frame: object
    # Position indices of the arm's independent joints in q (the fingers are excluded).
    arm_q: np.ndarray
    # With collision geometry: the diagram of the plant and its scene graph (else None).
    diagram: object = None
    scene_graph: object = None
    # The joints that follow the arm's (its mimic couplings), in q.
    followers: Followers = None

    def inverse_kinematics(self):
        """Drake's InverseKinematics of the plant, with joint limits and each follower held to its driver."""
        ik = InverseKinematics(self.plant, with_joint_limits=True)
        f = self.followers
        for i, d, m, o in zip(f.index, f.driver, f.scale, f.shift):  # q_i - m q_d = o
            ik.get_mutable_prog().AddLinearEqualityConstraint(np.array([[1.0, -m]]), [o], ik.q()[[i, d]])
        return ik

    def positions(self, qa, q: np.ndarray) -> np.ndarray:
        """``q`` (a full position vector, changed in place) with the arm's joints at qa, followers too."""
        q[self.arm_q] = qa
        return self.followers.apply(q) if self.followers is not None else q


def _uri(file: str) -> str:
    """A model directive's file: a URL as it is, a path as a file:// URI (Drake's directives take URLs)."""
    return file if "://" in file else pathlib.Path(file).resolve().as_uri()


def MakeArmPlant(
    model_url: str = "package://arplace/powercube_arm.urdf",
    *,
    mount_frame: str = "arm_arm_mount",
    tcp_frame: str = "arm_tcp",
    joint_names: tuple[str, ...] | None = None,
    collision: bool = False,
    tcp_offset: tuple[str, list[float]] | None = None,
    directives: list | None = None,
    mimic: dict | None = None,
    turn: tuple[str, str] | None = None,
) -> ArmModel:
    """A finalized plant holding one arm, with its arm-mount and TCP frames.

    Args:
        model_url: a ``package://`` URL or a file path of an URDF/SDF arm model.
        mount_frame: the frame the capability map is expressed in (A).
        tcp_frame: the tool centre point frame (T), z along the approach direction.
        joint_names: the arm's joints, in chain order (all revolute joints when None).
        collision: register the model's geometry with a scene graph (for self-collision checks).
        tcp_offset: (parent frame, [x, y, z, roll, pitch, yaw]): add the TCP frame there (a
            description's ``tcp_offset``); None: the model has it.
        directives: Drake model directives adding the arm's model and those welded below it (a
            hand in its own file: :meth:`RobotDescription.arm_directives`), in place of
            ``model_url`` alone.
        mimic: joints that follow the arm's (follower -> [driver, multiplier, offset]); None: none.
        turn: (joint name, frame name): the model's root turns about that frame's z axis, by a
            revolute joint of that name from the world (an arm that turns its base; its mount
            frame is then ``world``); None: the root is welded.

    Raises:
        ModelError: the file does not parse or lacks the named frames or joints.
    """
    files = [d["add_model"]["file"] for d in directives if "add_model" in d] if directives else [model_url]
    for url in (f for f in files if "://" not in str(f)):
        # The arm's file and every file it names lie in its folder (or a package, ARPLACE_MODEL_PATH).
        path = pathlib.Path(url).resolve()
        try:
            check_model_tree(path, ModelRoots.for_description(path.parent), f"arm model {path}")
        except ModelParseError as e:
            raise ModelError(f"cannot parse arm model {url}: {reason(e)}") from None
        except ModelFileError as e:
            raise ModelError(str(e)) from None
    builder = scene_graph = None
    if collision:
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    else:
        plant = MultibodyPlant(time_step=0.0)
    parser = MakeParser(plant)
    if directives:
        uris = [
            {"add_model": {**d["add_model"], "file": _uri(d["add_model"]["file"])}} if "add_model" in d else d
            for d in directives
        ]
        try:
            _process(plant, parser, uris, f"arm model {model_url}", "arm_directives", {})
        except ConfigError as e:
            raise ModelError(str(e)) from None
    else:
        try:
            if "://" in model_url:
                parser.AddModels(url=model_url)
            else:
                parser.AddModels(file_name=str(model_url))
        except Exception as e:
            raise ModelError(f"cannot parse arm model {model_url}: {reason(e)}") from None
    if tcp_offset is not None:
        try:
            models = list(map(ModelInstanceIndex, range(plant.num_model_instances())))
            add_tcp_frame(plant, models, tcp_frame, tcp_offset[0], tcp_offset[1], f"arm model {model_url}")
        except ConfigError as e:
            raise ModelError(str(e)) from None
    named = {}
    for role, name in (("mount", mount_frame), ("tcp", tcp_frame), *((("turn", turn[1]),) if turn else ())):
        if not plant.HasFrameNamed(name):
            raise ModelError(f"arm model {model_url} has no frame named {name!r} (the {role} frame)")
        named[role] = plant.GetFrameByName(name)
    # A model whose root body hangs free (no joint to a parent) is welded: at its mount when the
    # mount is on the root, else the root at the origin (an imported robot's base, its mount on the
    # mast above it); either way the mount does not float.
    mount_body = named["mount"].body()
    root = (plant.GetFrameByName(turn[1]) if turn else named["mount"]).body()
    while (up := _parent_joint(plant, root)) is not None:
        root = up.parent_body()
    if turn:
        frame = plant.GetFrameByName(turn[1])
        if root.index() != frame.body().index() or not frame.GetFixedPoseInBodyFrame().IsExactlyIdentity():
            raise ModelError(f"arm model {model_url}: the turn frame {turn[1]} is not its root body's own frame")
        plant.AddJoint(RevoluteJoint(turn[0], plant.world_frame(), frame, [0.0, 0.0, 1.0], -np.pi, np.pi))
    elif root.index() != plant.world_body().index():
        plant.WeldFrames(
            plant.world_frame(), named["mount"] if root.index() == mount_body.index() else root.body_frame()
        )
    plant.Finalize()
    if joint_names is None:
        joints = [plant.get_joint(j) for j in plant.GetJointIndices() if plant.get_joint(j).type_name() == "revolute"]
    else:
        missing = [n for n in (*joint_names, *(mimic or {})) if not plant.HasJointNamed(n)]
        if missing:
            raise ModelError(f"arm model {model_url} has no joints named {missing}")
        joints = [plant.GetJointByName(n) for n in joint_names]
    return ArmModel(
        plant=plant,
        mount_frame=plant.GetFrameByName(mount_frame),
        tcp_frame=plant.GetFrameByName(tcp_frame),
        arm_q=np.array([j.position_start() for j in joints]),
        diagram=builder.Build() if builder else None,
        scene_graph=scene_graph,
        followers=Followers.of(mimic or {}, lambda n: plant.GetJointByName(n).position_start()),
    )
