"""A task as data: the furniture, the object on it, its grasp set, the obstacles, where the object may be.

A task file is YAML of :class:`TaskDescription` (loaded by :func:`arplace_drake.yaml_io.load_yaml`,
as Drake's ``yaml_load_typed`` would). Frames (:mod:`arplace_drake.frames`): the furniture's model
frame F stands on the floor (the scenario's ``table`` pose places it in W); its support frame S
lies on the support surface, z up, and its -y side is the front, where the robot comes from; the
object's frame O is on its base, z up, its axes those of S (the object stands upright, unturned).
A grasp is a TCP pose X_OT (z along the approach, y across the jaws) and a pre-grasp
``standoff`` back along the approach.

No ``from __future__ import annotations`` here (see :mod:`arplace_drake.config`).
"""

import dataclasses
import json
import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from arplace_drake.config import TablePose, check_finite, is_name
from arplace_drake.errors import ConfigError, shown

GRASP_KINDS = ("side", "top")


@dataclasses.dataclass
class FurnitureSpec:
    """The piece of furniture the object stands on."""

    # Its model file (SDF or URDF): package://arplace/... or a path relative to the task file.
    # Its model frame F is on the floor.
    model: str = "package://arplace/table.sdf"
    # The frame of its support surface S in the model (z up, on the surface; -y is the front).
    support_frame: str = "table_top"


@dataclasses.dataclass
class ObjectSpec:
    """The object to grasp."""

    # Its model file (SDF or URDF), as the furniture's.
    model: str = "package://arplace/cup.sdf"
    # The body that is the object; its body frame O is on the object's base, z up. "": the
    # model's only body.
    body: str = ""
    # Its mass, kg; 0: the model's own.
    mass: float = 0.0


@dataclasses.dataclass
class GraspFamily:
    """Grasps generated around the object's vertical axis.

    ``side``: the approach is horizontal at each yaw (in O, from +x towards +y), the jaws close
    horizontally; the gripper is symmetric, so each yaw gives two poses (its x axis up, down).
    ``top``: the approach is straight down, the jaws close across at each yaw.
    """

    kind: str = "side"
    # How many yaws, evenly spaced over yaw_range from its start: yaw_k = lo + (hi - lo) k / count.
    count: int = 1
    # The yaws' range, degrees. For a side grasp, 90 approaches along +y (from the front, into
    # the furniture); a rotationally symmetric object may be taken at any yaw.
    yaw_range: list[float] = dataclasses.field(default_factory=lambda: [90.0, 90.0])
    # Height of the TCP above O (the object's base), metres.
    height: float = 0.05
    # The pre-grasp's distance back along the approach, metres.
    standoff: float = 0.10


@dataclasses.dataclass
class GraspPose:
    """One grasp given as a TCP pose in O."""

    # Position of the TCP in O, metres.
    xyz: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.05])
    # Its roll, pitch, yaw in O, degrees (Drake's RollPitchYaw) ...
    rpy: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # ... or its rotation matrix, three rows (empty: rpy); it must be a rotation.
    rotation: list[list[float]] = dataclasses.field(default_factory=list)
    standoff: float = 0.10


@dataclasses.dataclass
class Region:
    """Where the object's footprint may be on the support surface, a rectangle in S (metres)."""

    x: list[float] = dataclasses.field(default_factory=lambda: [-0.6, 0.6])
    y: list[float] = dataclasses.field(default_factory=lambda: [-0.4, 0.4])


@dataclasses.dataclass
class Obstacle:
    """A model welded in the scene: a chair, a wall, a second table."""

    # A name for messages and the scene's model instance ("": the model's own).
    name: str = ""
    model: str = ""
    # Its model frame on the floor, in the furniture's frame F (it moves with the furniture).
    pose: TablePose = dataclasses.field(default_factory=TablePose)


@dataclasses.dataclass
class TaskDescription:
    """A grasping task (see the module docstring); the defaults are the paper's cup on the table."""

    # The task's name: letters, digits, '_' or '-'.
    name: str = "cup"
    furniture: FurnitureSpec = dataclasses.field(default_factory=FurnitureSpec)
    object: ObjectSpec = dataclasses.field(default_factory=ObjectSpec)
    # Grasp families and single grasp poses; the grasp set is their union, in this order.
    grasps: list[GraspFamily] = dataclasses.field(default_factory=lambda: [GraspFamily()])
    grasp_poses: list[GraspPose] = dataclasses.field(default_factory=list)
    region: Region = dataclasses.field(default_factory=Region)
    obstacles: list[Obstacle] = dataclasses.field(default_factory=list)
    # The training object positions (x, y) in S (the paper's 12 for the cup; §V).
    positions: list[list[float]] = dataclasses.field(
        default_factory=lambda: [[x, y] for y in (-0.3, -0.2, -0.1) for x in (-0.3, -0.1, 0.1, 0.3)]
    )
    # Table II's object positions (x, y) in S, off the training grid (the paper's 3 for the cup).
    test_positions: list[list[float]] = dataclasses.field(
        default_factory=lambda: [[-0.2, -0.25], [0.0, -0.2], [0.2, -0.15]]
    )
    # Where the object stands when nothing else says (x, y) in S (a trial's or the CLI's default).
    object_at: list[float] = dataclasses.field(default_factory=lambda: [0.0, -0.2])
    # Where the task file lies (set by the loader; not a YAML key).
    source: str = ""

    def validate(self) -> "TaskDescription":
        """Checks what YAML types cannot (the models are checked by :func:`arplace_drake.task.load_task`)."""
        check_finite(self, "task")
        if not is_name(self.name):
            raise ConfigError(f"name must be 1 to 64 letters, digits, '_' or '-', not {shown(self.name)}")
        for field, text in (("furniture.model", self.furniture.model), ("object.model", self.object.model)):
            if not isinstance(text, str) or not text.strip():
                raise ConfigError(f"{field} must name a model file")
        if not self.furniture.support_frame:
            raise ConfigError("furniture.support_frame must name a frame of the furniture's model")
        if self.object.mass < 0:
            raise ConfigError(f"object.mass must be >= 0 kg (0: the model's own), not {self.object.mass}")
        if not self.grasps and not self.grasp_poses:
            raise ConfigError("grasps: the grasp set is empty; give a grasp family or a grasp pose")
        for k, g in enumerate(self.grasps):
            where = f"grasps[{k}]"
            if g.kind not in GRASP_KINDS:
                raise ConfigError(f"{where}.kind must be one of {', '.join(GRASP_KINDS)}, not {shown(g.kind)}")
            if isinstance(g.count, bool) or not 1 <= g.count <= 360:
                raise ConfigError(f"{where}.count must be 1 to 360 yaws, not {shown(g.count)}")
            if len(g.yaw_range) != 2:
                raise ConfigError(f"{where}.yaw_range must be [lo, hi] in degrees, not {shown(g.yaw_range)}")
            _check_standoff(g.standoff, f"{where}.standoff")
        for k, p in enumerate(self.grasp_poses):
            where = f"grasp_poses[{k}]"
            if len(p.xyz) != 3 or len(p.rpy) != 3:
                raise ConfigError(f"{where}: xyz and rpy must hold 3 numbers each, not {shown(p.xyz)}, {shown(p.rpy)}")
            if p.rotation and (len(p.rotation) != 3 or any(len(row) != 3 for row in p.rotation)):
                raise ConfigError(f"{where}.rotation must be three rows of three numbers, not {shown(p.rotation)}")
            _check_standoff(p.standoff, f"{where}.standoff")
        for axis in ("x", "y"):
            lo_hi = getattr(self.region, axis)
            if len(lo_hi) != 2 or not lo_hi[0] < lo_hi[1]:
                raise ConfigError(f"region.{axis} must be [lo, hi] with lo < hi, metres, not {shown(lo_hi)}")
        for k, o in enumerate(self.obstacles):
            if not isinstance(o.model, str) or not o.model.strip():
                raise ConfigError(f"obstacles[{k}].model must name a model file")
            if o.name and not is_name(o.name):
                raise ConfigError(f"obstacles[{k}].name must be letters, digits, '_' or '-', not {shown(o.name)}")
        for k, p in enumerate(self.positions):
            if len(p) != 2:
                raise ConfigError(f"positions[{k}] must be (x, y) in S, not {shown(p)}")
        if len(self.object_at) != 2:
            raise ConfigError(f"object_at must be (x, y) in S, not {shown(self.object_at)}")
        for k, p in enumerate(self.test_positions):
            if len(p) != 2:
                raise ConfigError(f"test_positions[{k}] must be (x, y) in S, not {shown(p)}")
        if not self.positions:
            raise ConfigError("positions: a task needs at least one training object position")
        return self

    def key(self) -> str:
        """The description's content (not its source), canonical: a part of the task's hash."""
        d = dataclasses.asdict(self)
        d.pop("source")
        return json.dumps(d, sort_keys=True, separators=(",", ":"))


def _check_standoff(value: float, where: str) -> None:
    if not 0.0 <= value <= 0.5:
        raise ConfigError(f"{where} must be 0 to 0.5 m, not {value}")


def _cos_sin(degrees: float) -> tuple[float, float]:
    """Cos and sin of an angle in degrees, exact at multiples of 90 (a side grasp along +y is exactly (0, 1))."""
    if float(degrees) % 90.0 == 0.0:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(float(degrees) // 90.0) % 4]
    r = math.radians(degrees)
    return math.cos(r), math.sin(r)


def family_poses(g: GraspFamily) -> list[np.ndarray]:
    """The TCP poses X_OT (4x4) of a grasp family, in order: per yaw, (x up, x down) for a side grasp."""
    out = []
    lo, hi = g.yaw_range
    for k in range(g.count):
        c, s = _cos_sin(lo + (hi - lo) * k / g.count)
        if g.kind == "side":
            a = np.array([c, s, 0.0])
            for up in (1.0, -1.0):
                x = np.array([0.0, 0.0, up])
                out.append(_pose(x, np.cross(a, x), a, g.height))
        else:  # top: approach down, jaws across at the yaw
            z, y = np.array([0.0, 0.0, -1.0]), np.array([c, s, 0.0])
            out.append(_pose(np.cross(y, z), y, z, g.height))
    return out


def _pose(x, y, z, height: float) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = np.stack([x, y, z], axis=1)
    X[2, 3] = height
    return X


def grasp_set(task: TaskDescription) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The task's grasps: (G, 4, 4) TCP poses X_OT, (G,) pre-grasp standoffs and (G,) grasp numbers.

    Families come first, then the single poses. Poses that are the same grasp (a side grasp's two,
    with the gripper's x axis up and down: a symmetric gripper cannot tell them apart) share a
    number; the capability map's query treats them as one grasp (:func:`arplace_drake.goals.reachability_scores`).

    Raises:
        ConfigError: a grasp pose that is not a rigid transform.
    """
    poses, standoffs, numbers = [], [], []
    for g in task.grasps:
        p = family_poses(g)
        per_yaw = 2 if g.kind == "side" else 1
        numbers += [(numbers[-1] + 1 if numbers else 0) + k // per_yaw for k in range(len(p))]
        poses += p
        standoffs += [g.standoff] * len(p)
    for k, gp in enumerate(task.grasp_poses):
        numbers.append(numbers[-1] + 1 if numbers else 0)
        if gp.rotation:
            X = np.eye(4)
            X[:3, :3], X[:3, 3] = np.asarray(gp.rotation, float), gp.xyz
        else:
            X = RigidTransform(RollPitchYaw(np.radians(gp.rpy)), np.asarray(gp.xyz, float)).GetAsMatrix4()
        poses.append(X)
        standoffs.append(gp.standoff)
    X_OT = np.array(poses)
    R = X_OT[:, :3, :3]
    bad = (np.abs(np.einsum("gji,gjk->gik", R, R) - np.eye(3)).max(axis=(1, 2)) > 1e-6) | (np.linalg.det(R) < 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0]) - (len(poses) - len(task.grasp_poses))
        raise ConfigError(
            f"grasp_poses[{k}].rotation is not a rotation (R^T R != I or det R < 0): not a rigid transform"
        )
    return X_OT, np.array(standoffs, float), np.array(numbers, int)
