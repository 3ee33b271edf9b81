"""Robots: the description (one YAML per robot), its models in a plant, and its arms' kinematics.

* :mod:`.description`: :class:`RobotDescription`, the schema of ``models/robots/NAME.yaml``;
* :mod:`.plant`: :func:`AddRobot` (the model files, welded where the description says) and
  :func:`MakeArmPlant` (one arm's model on its own);
* :mod:`.arm`: :class:`Arm`, an arm's mount, limits and kinematics (closed form or numeric);
* :mod:`.loaded`: :func:`load_robot`, a description checked against its models: a :class:`Robot`.
"""

from arplace_drake.robot.arm import Arm
from arplace_drake.robot.arm_description import ArmDescription, GripperDescription
from arplace_drake.robot.description import (
    BUILTIN,
    BaseDescription,
    Footprint,
    ModelFile,
    Rectangle,
    RobotDescription,
)
from arplace_drake.robot.loaded import GRASP_HEIGHT, Robot, load_robot, make_robot
from arplace_drake.robot.plant import AddRobot, ArmModel, MakeArmPlant, RobotModels

__all__ = [
    "BUILTIN",
    "GRASP_HEIGHT",
    "AddRobot",
    "Arm",
    "ArmDescription",
    "ArmModel",
    "BaseDescription",
    "Footprint",
    "GripperDescription",
    "MakeArmPlant",
    "ModelFile",
    "Rectangle",
    "Robot",
    "RobotDescription",
    "RobotModels",
    "load_robot",
    "make_robot",
]
