"""A loaded robot: its description checked against its models, with each arm's kinematics."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import pathlib
import re

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint
from pydrake.systems.framework import DiagramBuilder

from arplace_drake import kinematics
from arplace_drake.config import TablePose
from arplace_drake.errors import ConfigError, shown
from arplace_drake.ik import ChainError, chain_from_plant
from arplace_drake.model_files import check_model_tree, load_listed, remember_file, trust_folder
from arplace_drake.robot.arm import Arm
from arplace_drake.robot.description import BUILTIN, RobotDescription, builtin_path
from arplace_drake.robot.plant import AddRobot
from arplace_drake.table import CUP_RADIUS
from arplace_drake.task import load_task
from arplace_drake.task.geometry import shapes_of
from arplace_drake.yaml_io import load_yaml

# The grasp's height above the floor an arm must reach (the table top plus half a cup), metres.
GRASP_HEIGHT = 0.80


@dataclasses.dataclass
class Robot:
    """A robot description checked against its models, with its arms' kinematics.

    Built by :func:`load_robot`; the description stays the data, this adds what the models say.
    """

    description: RobotDescription
    # Each arm, by name, in the description's order.
    arms: dict
    # The camera frame's origin in the base frame, metres.
    camera_in_base: tuple

    @property
    def name(self) -> str:
        """The robot's name."""
        return self.description.name

    @functools.cached_property
    def content_hash(self) -> str:
        """A hash of the description's content and of every model file's bytes (:func:`robot_content_hash`)."""
        return robot_content_hash(self.description)

    @property
    def spec_name(self) -> str:
        """How trial specs name the robot: a built-in's name, else ``NAME@HASH`` of its content.

        The hash (:func:`robot_content_hash`) covers the description and its model files, not where
        they lie: editing the tuck or a model gives new trials; moving the folder keeps them.
        """
        src = self.description.source
        if src.startswith("package://arplace/robots/"):
            return pathlib.Path(src).stem
        return f"{self.name}@{self.content_hash}"

    @property
    def spec_robot(self) -> str:
        """The trial specs' ``robot`` field for this robot ("" for the B21: its ids predate the field)."""
        return "" if self.is_default else self.spec_name

    @property
    def is_default(self) -> bool:
        """Is this the paper's B21 (whose trial specs do not name their robot)?"""
        return self.spec_name == "b21"

    def arm(self, name: str) -> Arm:
        """The arm of that name (a ConfigError naming the robot's arms otherwise)."""
        self.description.arm(name)
        return self.arms[name]

    def arm_names(self) -> list[str]:
        """The arms' names, in order (the order 'either' tries them in)."""
        return list(self.arms)

    def default_arm(self, name: str = "") -> str:
        """An arm's name: the given one (checked), or the robot's first."""
        return self.arm(name).name if name else self.arm_names()[0]

    def grasp_reach(self, arm: str = "") -> float:
        """How far from the base's centre, horizontally, an arm's TCP gets at the grasp height, metres.

        The largest horizontal distance among the arm's forward-kinematics samples whose TCP lies
        within 5 cm of GRASP_HEIGHT, in the base frame.
        """
        a = self.arm(self.default_arm(arm))
        p_A = (
            a.numeric.sample_positions
            if not a.closed_form
            else a.fk(np.random.default_rng(0).uniform(a.lower, a.upper, (20_000, a.dof)))[:, :3, 3]
        )
        p_B = p_A @ a.X_BA[:3, :3].T + a.X_BA[:3, 3]
        near = np.abs(p_B[:, 2] - GRASP_HEIGHT) < 0.05
        return float(np.hypot(p_B[near, 0], p_B[near, 1]).max())

    def exploration_box(self) -> tuple[list, list]:
        """The Table I rectangle of base positions relative to the cup (dx, dy), metres.

        The description's; without one, a rule fixed before any trial: laterally and in depth as
        far as the first arm's :meth:`grasp_reach` (rounded up to 5 cm), and no nearer the cup
        than the base's front plus 5 cm (nearer, the base meets the table's edge).
        """
        ex = self.description.exploration
        if ex.lower:
            return list(ex.lower), list(ex.upper)
        r = round(float(np.ceil(self.grasp_reach() / 0.05)) * 0.05, 2)
        front = round(float(np.ceil((self.description.base.footprint.front() + 0.05) / 0.05)) * 0.05, 2)
        return [-r, -r], [r, -front]

    def edge_clearance(self, height: float = 0.0, yaw: float = 0.0) -> float:
        """How far FIXED keeps the base's centre from the furniture's edge, metres.

        How far the robot in its tuck reaches towards the furniture, plus 4 cm: its footprint, and
        every collision shape of the robot whose lowest point is below ``height`` (the furniture's
        top above the floor: :attr:`arplace_drake.task.Task.furniture_top`), such as arms folded
        above the base that would meet a shelf but pass over a table; ``yaw`` is the direction of
        the furniture (its edge's normal) in the base frame (0: the base faces it squarely). A rule
        of geometry alone.
        """
        key = (round(float(height), 4), round(float(yaw), 3))  # a mrad moves it by under half a mm
        if key not in self._clearances:
            d = np.array([np.cos(key[1]), np.sin(key[1]), 0.0])
            low = [s.support(d) for s in self._tucked_shapes if -s.support([0.0, 0.0, -1.0]) < key[0]]
            self._clearances[key] = round(max([self.description.base.footprint.reach(key[1]), *low]) + 0.04, 3)
        return self._clearances[key]

    @functools.cached_property
    def _clearances(self) -> dict:
        return {}

    def set_default_tuck(self, plant: MultibodyPlant) -> None:
        """Sets the default positions of every arm's joints to its tuck and of its fingers to open."""
        for arm in self.arms.values():
            tuck = dict(zip(arm.description.joints, arm.split(arm.tuck)[1]))  # (no turn at the tuck)
            for joint, value in tuck.items():
                plant.GetJointByName(joint).set_default_positions([value])
            for joint, (driver, multiplier, offset) in arm.description.mimic.items():
                plant.GetJointByName(joint).set_default_positions([multiplier * tuck[driver] + offset])
            for joint, value in zip(arm.gripper.finger_joints, arm.gripper.positions(arm.gripper.open)):
                plant.GetJointByName(joint).set_default_positions([value])

    @functools.cached_property
    def _tucked_shapes(self) -> list:
        """The robot's collision shapes in the base frame, the base at the origin and the arms tucked."""
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        instances = AddRobot(plant, self.description)
        plant.Finalize()
        self.set_default_tuck(plant)
        context = plant.GetMyContextFromRoot(builder.Build().CreateDefaultContext())
        bodies = [plant.get_body(i) for m in instances.all() for i in plant.GetBodyIndices(m)]
        return shapes_of(plant, scene_graph, context, bodies, np.eye(4))

    def check_start(self, table: TablePose, start, where: str = "robot start", task=None) -> None:
        """Refuses a start pose (x, y, theta) whose footprint (its enclosing circle) overlaps furniture.

        The task's furniture and obstacles (anything :func:`arplace_drake.task.load_task` takes;
        None: the cup's table).
        """
        task = load_task(task)
        gap = task.distance_to_furniture(table, start[0], start[1])
        need = self.description.base.footprint.half_extent()
        if gap < need:
            what = "the table" if task.spec_name == "" else f"the {task.name} task's furniture or an obstacle"
            raise ConfigError(
                f"{where} ({start[0]:g}, {start[1]:g}) is {gap:.2f} m from {what}, but robot "
                f"{self.name}'s footprint reaches {need:.2f} m from its centre: it would start in it"
            )


def _joint(plant, robot: RobotDescription, name: str, kinds, field: str):
    if not plant.HasJointNamed(name):
        raise ConfigError(f"{robot.source}: {field}: the models have no joint {shown(name)}")
    joint = plant.GetJointByName(name)
    if not isinstance(joint, kinds):
        raise ConfigError(f"{robot.source}: {field}: joint {name} is a {joint.type_name()} joint")
    return joint


def _frame(plant, robot: RobotDescription, name: str, field: str):
    if not plant.HasFrameNamed(name):
        raise ConfigError(f"{robot.source}: {field}: the models have no frame {shown(name)}")
    return plant.GetFrameByName(name)


def _turn_frame(plant, robot: RobotDescription, ctx, base, where: str):
    """The frame the base turns in (its heading joint's parent frame), for an arm with ``turn_base``.

    The joint must turn the base frame about its own vertical axis, so that the capability map
    (built in the base frame) and the arm's chain (from this frame) are one frame at no turn.
    """
    joint = plant.GetJointByName(robot.base.joints[2])
    F = joint.frame_on_parent()
    X_BF = plant.CalcRelativeTransform(ctx, base, F).GetAsMatrix4()
    if not np.allclose(X_BF, np.eye(4), atol=1e-9) or not np.allclose(joint.revolute_axis(), [0.0, 0.0, 1.0]):
        raise ConfigError(
            f"{where}.turn_base: the base's heading joint {joint.name()} must turn the base frame "
            f"{robot.base.frame} about its own z axis (its parent frame at the base frame when it is at 0)"
        )
    return F


def _check_closed_form(arm: Arm, where: str) -> None:
    """The closed form must be this arm's: equal forward kinematics on random configurations."""
    q = np.random.default_rng(0).uniform(arm.lower, arm.upper, (200, arm.dof)) if arm.dof == 6 else None
    if q is None or np.abs(kinematics.forward_kinematics(q) - arm.fk_of_chain(q)).max() > 1e-9:
        raise ConfigError(
            f"{where}.ik: closed_form is only for the project's PowerCube arm, and this arm's "
            f"kinematics differ from it; use ik: numeric"
        )


def make_robot(robot: RobotDescription) -> Robot:
    """Checks a description against its models and builds its arms (see :func:`load_robot`)."""
    plant = MultibodyPlant(0.0)
    AddRobot(plant, robot)
    plant.Finalize()
    for k, (name, kind) in enumerate(zip(robot.base.joints, (PrismaticJoint, PrismaticJoint, RevoluteJoint))):
        _joint(plant, robot, name, kind, f"base.joints[{k}]")
    base = _frame(plant, robot, robot.base.frame, "base.frame")
    camera = _frame(plant, robot, robot.camera_frame, "camera_frame")
    ctx = plant.CreateDefaultContext()
    arms = {}
    for i, desc in enumerate(robot.arms):
        here = f"{robot.source}: arms[{i}]"
        for k, j in enumerate(desc.joints):
            joint = _joint(plant, robot, j, (RevoluteJoint, PrismaticJoint), f"arms[{i}].joints[{k}]")
            lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            if not lo - 1e-9 <= desc.tuck[k] <= hi + 1e-9:
                raise ConfigError(
                    f"{here}.tuck[{k}] = {desc.tuck[k]} is outside joint {j}'s limits [{lo:.3f}, {hi:.3f}]"
                )
        for k, j in enumerate(desc.gripper.finger_joints):
            joint = _joint(plant, robot, j, (PrismaticJoint, RevoluteJoint), f"arms[{i}].gripper.finger_joints[{k}]")
            if isinstance(joint, RevoluteJoint) and not desc.gripper.jaw_half_width:
                raise ConfigError(
                    f"{here}.gripper.jaw_half_width: finger joint {j} is revolute, so open and closed are "
                    f"angles; give the pads' half width when open (arplace robot import measures it)"
                )
            lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            g = desc.gripper
            ends = (g.positions(g.open)[k], g.positions(g.closed)[k])
            if not all(lo - 1e-9 <= v <= hi + 1e-9 for v in ends):
                raise ConfigError(
                    f"{here}.gripper: open {ends[0]} and closed {ends[1]} must lie within finger "
                    f"joint {j}'s limits [{lo:.3f}, {hi:.3f}]"
                )
        if desc.gripper.half_width() <= CUP_RADIUS:
            raise ConfigError(
                f"{here}.gripper: the open hand's pads lie {desc.gripper.half_width() * 100:.1f} cm from the TCP's "
                f"axis; the cup's radius is {CUP_RADIUS * 100:.1f} cm, so it cannot take the cup"
            )
        mount = _frame(plant, robot, desc.mount_frame, f"arms[{i}].mount_frame")
        tcp = _frame(plant, robot, desc.tcp_frame, f"arms[{i}].tcp_frame")
        joints = tuple(desc.joints)
        if desc.turn_base:  # the chain starts below the base's turn, which is its first joint
            mount, joints = _turn_frame(plant, robot, ctx, base, here), (robot.base.joints[2], *joints)
        try:
            for f in desc.mimic:
                _joint(plant, robot, f, (RevoluteJoint, PrismaticJoint), f"arms[{i}].mimic.{f}")
            chain = chain_from_plant(plant, mount, tcp, joints, desc.mimic)
        except ChainError as e:
            raise ConfigError(f"{here}: {e}") from None
        arm = Arm(desc, chain, plant.CalcRelativeTransform(ctx, base, mount).GetAsMatrix4())
        if arm.closed_form:
            _check_closed_form(arm, here)
        _check_reaches_table_top(robot, arm, here)
        arms[desc.name] = arm
    p = plant.CalcRelativeTransform(ctx, base, camera).translation()
    loaded = Robot(robot, arms, tuple(float(x) for x in p))  # a built-in's name needs no content hash
    _BY_SPEC_NAME[loaded.spec_name] = loaded
    return loaded


def robot_content_hash(robot: RobotDescription) -> str:
    """16 hex digits of SHA-256 over the description's content and the bytes of every file its models name.

    Paths are left out (the files are taken in the order the models name them), so a robot
    folder moved or mounted elsewhere (a Dask worker's) keeps its hash.
    """
    h = hashlib.sha256(robot.key().encode())
    roots = robot.model_roots()
    for k in range(len(robot.model_files())):
        for path in check_model_tree(robot.model_file(k), roots, f"{robot.source}: model {k}"):
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()[:16]


def _check_reaches_table_top(robot: RobotDescription, arm: Arm, where: str) -> None:
    """Refuses an arm whose TCP never comes to the grasp height ahead of its base's front."""
    q = np.random.default_rng(0).uniform(arm.lower, arm.upper, (20_000, arm.dof))
    p_B = arm.fk_of_chain(q)[:, :3, 3] @ arm.X_BA[:3, :3].T + arm.X_BA[:3, 3]
    ok = (np.abs(p_B[:, 2] - GRASP_HEIGHT) < 0.05) & (p_B[:, 0] > robot.base.footprint.front() + 0.02)
    if not ok.any():
        raise ConfigError(
            f"{where}: the arm cannot reach the table top: its TCP never comes within 5 cm of "
            f"{GRASP_HEIGHT} m above the floor ahead of the base's front"
        )


@functools.cache
def _load_file(path: str) -> Robot:
    p = pathlib.Path(path)
    description = load_yaml(RobotDescription, p)
    description.folder = str(p.parent.resolve())
    builtin = p.parent.resolve() == builtin_path("b21").parent.resolve()
    description.source = f"package://arplace/robots/{p.name}" if builtin else str(p.resolve())
    if not builtin:
        trust_folder(p.parent)  # so that this process's workers accept specs naming it
        remember_file(ROBOTS_VARIABLE, p.resolve())
    return make_robot(description)  # load_yaml validated it


_BY_KEY: dict = {}
# Every robot loaded in this process, by its spec name (what trial specs call it).
_BY_SPEC_NAME: dict = {}
# Robot description files this process loaded, for its worker processes to find robots by spec name.
ROBOTS_VARIABLE = "ARPLACE_ROBOTS"


def load_robot(robot: "str | pathlib.Path | RobotDescription | Robot | None" = None) -> Robot:
    """A robot, checked against its models.

    Args:
        robot: a built-in's name (``b21``, ``ridgeback_panda``), a description file's path, a
            ``package://arplace/robots/NAME.yaml`` URL, a description, a Robot, or None (the B21).

    Raises:
        ConfigError: the file does not fit the schema, or names frames, joints or files its
            models do not have; the message names the file and the field.
    """
    if isinstance(robot, Robot):
        return robot
    if isinstance(robot, RobotDescription):
        key = robot.key()
        if key not in _BY_KEY:
            try:
                robot.validate()
            except ConfigError as e:
                raise ConfigError(f"{robot.source or 'robot description'}: {e}") from None
            _BY_KEY[key] = make_robot(robot)
        return _BY_KEY[key]
    text = str(robot) if robot is not None else "b21"
    if SPEC_NAME.fullmatch(text):
        return _by_spec_name(text)
    if text in BUILTIN:
        return _load_file(str(builtin_path(text).resolve()))
    if text.startswith("package://arplace/robots/"):
        return _load_file(str(builtin_path(pathlib.Path(text).stem).resolve()))
    path = pathlib.Path(text).expanduser()
    if not path.is_file():
        raise ConfigError(f"robot {shown(text)}: no such description file (the built-ins: {', '.join(BUILTIN)})")
    return _load_file(str(path.resolve()))


# A user robot's spec name: its name, "@", 16 hex digits of its content hash.
SPEC_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}@[0-9a-f]{16}")


def _by_spec_name(name: str) -> Robot:
    """The robot a trial spec names by ``NAME@HASH``: one loaded here, or one of the files in ARPLACE_ROBOTS."""
    found = load_listed(name, _BY_SPEC_NAME, ROBOTS_VARIABLE, _load_file)
    if found is None:
        raise ConfigError(
            f"robot {shown(name)} is not known here: load its description first (load_robot(PATH), "
            f"--robot PATH) or list the description file in {ROBOTS_VARIABLE} (a Dask worker's own path); "
            f"a robot whose description or model files changed has another hash"
        )
    return found
