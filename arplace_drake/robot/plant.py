"""Putting a robot's model files into a Drake plant, and an arm's model on its own."""

from __future__ import annotations

import dataclasses
import pathlib

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from arplace_drake.errors import ConfigError, reason, shown
from arplace_drake.model_files import ModelFileError, ModelParseError, ModelRoots, check_model_tree
from arplace_drake.packages import MakeParser, ModelError
from arplace_drake.robot.description import RobotDescription


@dataclasses.dataclass
class RobotModels:
    """The robot's model instances in a plant, by model name (in the description's order)."""

    instances: dict

    def all(self) -> list:
        """Every model instance of the robot."""
        return list(self.instances.values())


def AddRobot(plant: MultibodyPlant, robot: RobotDescription) -> RobotModels:
    """Adds the robot's model files to a plant (not finalized), each welded where its entry says.

    Raises:
        ConfigError: a model file that does not parse, or a weld frame it does not have,
            named by the description's field.
    """
    parser = MakeParser(plant)
    for name, folder in robot.model_roots().packages.items():
        if not parser.package_map().Contains(name):
            parser.package_map().Add(name, str(folder))
    instances = {}
    where = robot.source or robot.name
    for k, m in enumerate(robot.models):
        try:
            path = robot.model_file(k)
        except ModelFileError as e:
            raise ConfigError(str(e)) from None
        try:
            (instance,) = parser.AddModels(file_name=str(path))
        except Exception as e:
            raise ConfigError(f"{where}: models[{k}] ({shown(m.url)}) does not parse: {reason(e)}") from None
        if plant.GetModelInstanceName(instance) != m.name:
            plant.RenameModelInstance(instance, m.name)
        instances[m.name] = instance
        if not k:
            continue
        parent_model, parent_frame = m.parent.split("::", 1)
        if not plant.HasFrameNamed(parent_frame, instances[parent_model]):
            raise ConfigError(f"{where}: models[{k}].parent: model {parent_model} has no frame {shown(parent_frame)}")
        if m.child and not plant.HasFrameNamed(m.child, instance):
            raise ConfigError(f"{where}: models[{k}].child: model {m.name} has no frame {shown(m.child)}")
        child = plant.GetFrameByName(m.child, instance) if m.child else \
            plant.get_body(plant.GetBodyIndices(instance)[0]).body_frame()
        plant.WeldFrames(plant.GetFrameByName(parent_frame, instances[parent_model]), child)
    return RobotModels(instances)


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
    if "://" not in str(model_url):
        # The arm's file and every file it names lie in its folder (or a package, ARPLACE_MODEL_PATH).
        path = pathlib.Path(model_url).resolve()
        try:
            check_model_tree(path, ModelRoots.for_description(path.parent), f"arm model {path}")
        except ModelParseError as e:
            raise ModelError(f"cannot parse arm model {model_url}: {reason(e)}") from None
        except ModelFileError as e:
            raise ModelError(str(e)) from None
    plant = MultibodyPlant(time_step=0.0)
    parser = MakeParser(plant)
    try:
        if "://" in model_url:
            parser.AddModels(url=model_url)
        else:
            parser.AddModels(file_name=str(model_url))
    except Exception as e:
        raise ModelError(f"cannot parse arm model {model_url}: {reason(e)}") from None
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
