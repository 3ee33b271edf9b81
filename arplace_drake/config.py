"""Configuration schemas, loaded from YAML with ``pydrake.common.yaml``.

No ``from __future__ import annotations`` here: pydrake's YAML loader needs the field
types as real types, not strings.

Every schema is a dataclass with a comment over each field. Unknown keys, values of the
wrong type, NaN or infinite numbers and poses that make no physical sense are refused
with a :class:`ConfigError` that names the key or the pose.
"""


import dataclasses
import math
import pathlib
import re
import typing
from typing import Any, TypeVar

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed

from arplace_drake.errors import ArplaceError, shown
from arplace_drake.files import FileError, read_text

# Table top size and height, metres; must match models/table.sdf (a test checks it).
TABLE_SIZE = (1.2, 0.8)
TABLE_HEIGHT = 0.75
# Cup radius and height, metres; must match models/cup.sdf (a test checks it).
CUP_RADIUS = 0.035
CUP_HEIGHT = 0.10
# Poses in the world lie within this distance of its origin, metres (a kitchen, not 1e308).
WORLD_HALF_SIZE = 100.0
# The B21's base radius, metres (models/b21.urdf): its start must be this far from the table.
ROBOT_RADIUS = 0.26
# A YAML document may hold at most this many values once its aliases are expanded.
MAX_YAML_NODES = 100_000
# ... nested at most this deep (a configuration needs a few levels; deeper ones overflow parsers).
MAX_YAML_DEPTH = 40
# At most this many trial worker processes per core (each holds a Drake scene, about 175 MB).
WORKERS_PER_CORE = 4


def training_tasks() -> list[list[float]]:
    """The 12 training cup positions (Fig. 11).

    The 12 training cup positions (Fig. 11) in the table-top frame S, metres: four rows
    along the robot-side edge (x = -0.3 ... 0.3) by three columns at 0.1, 0.2 and 0.3 m from
    that edge (y = -0.3, -0.2, -0.1).
    """
    return [[x, y] for y in (-0.3, -0.2, -0.1) for x in (-0.3, -0.1, 0.1, 0.3)]


class ConfigError(ArplaceError, ValueError):
    """A configuration file or value that cannot be used; the message names the problem."""


@dataclasses.dataclass
class BasePose:
    """A planar pose of the robot base B in the world W."""

    # Position of the base origin (on the floor, at the centre of the base), metres.
    x: float = 0.0
    y: float = 0.0
    # Heading of the base's x axis from the world x axis, radians.
    theta: float = 0.0


@dataclasses.dataclass
class TablePose:
    """Where the table stands: its centre on the floor, and its yaw, in W."""

    x: float = 0.0
    y: float = 0.0
    # Yaw of the table's long edge (its x axis) from the world x axis, radians.
    yaw: float = 0.0


@dataclasses.dataclass
class CupOnTable:
    """The cup's position on the table top, in the table-top frame S (metres)."""

    # Along the long edge of the table, from its centre.
    x: float = 0.0
    # Across the table, from its centre; -0.4 is the robot-side (front) edge.
    y: float = -0.2


@dataclasses.dataclass
class Scenario:
    """A kitchen scene: a table, a cup on it and the robot's start pose."""

    # Pose of the table in the world.
    table: TablePose = dataclasses.field(default_factory=TablePose)
    # The cup on the table top.
    cup: CupOnTable = dataclasses.field(default_factory=CupOnTable)
    # Where the robot starts, clear of the table.
    robot_start: BasePose = dataclasses.field(default_factory=lambda: BasePose(0.0, -1.5, math.pi / 2))
    # Arm used for grasping: one of the robot's arms ("right" or "left" on the B21); "": the
    # robot's first (the B21's right).
    arm: str = ""

    def validate(self) -> "Scenario":
        """Checks values that YAML types alone cannot; returns self."""
        check_finite(self, "scenario")
        if not (self.arm == "" or is_name(self.arm)) or self.arm == "either":
            raise ConfigError(f"scenario.arm must name one of the robot's arms (or be empty), not {shown(self.arm)}")
        for name, pose in (("table", self.table), ("robot_start", self.robot_start)):
            if max(abs(pose.x), abs(pose.y)) > WORLD_HALF_SIZE:
                raise ConfigError(f"scenario.{name} (x={pose.x:g}, y={pose.y:g}) is more than {WORLD_HALF_SIZE:g} m "
                                  f"from the world's origin")
        check_cup_on_table(self.cup.x, self.cup.y, "scenario.cup")
        gap = distance_to_table(self.table, self.robot_start.x, self.robot_start.y)
        if gap < ROBOT_RADIUS:
            raise ConfigError(f"scenario.robot_start (x={self.robot_start.x:g}, y={self.robot_start.y:g}) puts the "
                              f"{2 * ROBOT_RADIUS:g} m base {'inside' if gap == 0 else 'against'} the table: "
                              f"its centre must be at least {ROBOT_RADIUS:g} m from the table's edge")
        return self


def distance_to_table(table: TablePose, x: float, y: float) -> float:
    """Distance of a floor point (world) from the table's footprint rectangle, metres; 0 inside."""
    c, s = math.cos(table.yaw), math.sin(table.yaw)
    dx, dy = x - table.x, y - table.y
    u, v = abs(c * dx + s * dy) - TABLE_SIZE[0] / 2, abs(-s * dx + c * dy) - TABLE_SIZE[1] / 2
    return math.hypot(max(u, 0.0), max(v, 0.0))


def on_table(xy) -> np.ndarray:
    """Which cup positions (N, 2) in the table-top frame keep the cup's footprint on the top."""
    xy = np.atleast_2d(np.asarray(xy, float))
    h = np.array([TABLE_SIZE[0] / 2 - CUP_RADIUS, TABLE_SIZE[1] / 2 - CUP_RADIUS])
    return np.all(np.abs(xy) <= h, axis=1)


def check_cup_on_table(x: float, y: float, what: str = "cup") -> None:
    """Refuses a cup position (table-top frame) whose footprint leaves the table top."""
    hx, hy = TABLE_SIZE[0] / 2 - CUP_RADIUS, TABLE_SIZE[1] / 2 - CUP_RADIUS
    if not (math.isfinite(x) and math.isfinite(y)) or not on_table([[x, y]])[0]:
        raise ConfigError(
            f"{what} pose (x={x}, y={y}) is off the table top: the cup's centre must lie "
            f"within |x| <= {hx:.3f} and |y| <= {hy:.3f} m of the table centre")


def check_finite(obj: Any, where: str) -> None:
    """Refuses NaN or infinite numbers anywhere in a (nested) dataclass."""
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            check_finite(getattr(obj, f.name), f"{where}.{f.name}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            check_finite(v, f"{where}[{i}]")
    elif isinstance(obj, float) and not math.isfinite(obj):
        raise ConfigError(f"{where} is {obj}; it must be a finite number")


def check_yaml_nodes(text: str, what: str) -> None:
    """Refuses YAML that would expand beyond MAX_YAML_NODES values, or repeats a key.

    Refuses YAML whose aliases expand to more than MAX_YAML_NODES values (an alias bomb),
    and mappings with a key given twice (YAML would silently keep the last one).

    The count is taken on the composed node graph, where an alias is a shared node, with
    each node's expanded size computed once: linear in the document, whatever it expands to.
    """
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except RecursionError:
        raise ConfigError(f"{what}: its values are nested more than {MAX_YAML_DEPTH} levels deep") from None
    except yaml.YAMLError as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: not YAML: {msg}") from None
    sizes: dict = {}

    def size(node, depth: int = 0) -> int:
        if id(node) in sizes:
            return sizes[id(node)]
        if depth > MAX_YAML_DEPTH:
            raise ConfigError(f"{what}: line {node.start_mark.line + 1}: values are nested more than "
                              f"{MAX_YAML_DEPTH} levels deep")
        sizes[id(node)] = 1                       # a node reached again while counting: a cycle
        n = 1
        if isinstance(node, yaml.SequenceNode):
            n += sum(size(c, depth + 1) for c in node.value)
        elif isinstance(node, yaml.MappingNode):
            seen = set()
            for k, v in node.value:
                if isinstance(k, yaml.ScalarNode):
                    if k.value in seen:
                        raise ConfigError(f"{what}: line {k.start_mark.line + 1}: key {shown(k.value)} is given "
                                          f"twice in one mapping")
                    seen.add(k.value)
                n += size(k, depth + 1) + size(v, depth + 1)
        sizes[id(node)] = min(n, MAX_YAML_NODES + 1)
        return sizes[id(node)]

    if root is not None and size(root) > MAX_YAML_NODES:
        raise ConfigError(f"{what}: its aliases expand to more than {MAX_YAML_NODES:,} values; "
                          f"a configuration is far smaller (an alias bomb?)")


T = TypeVar("T")


def load_yaml(schema: type[T], path: str | pathlib.Path | None = None, *, data: str | None = None,
              what: str | None = None) -> T:
    """Loads a dataclass from a YAML file or string; unknown keys and bad types are errors.

    Args:
        schema: the dataclass type.
        path: a YAML file; or give ``data``.
        data: YAML text.
        what: a name for the input in error messages (defaults to the path).

    Raises:
        ConfigError: the file is missing, does not parse, or does not fit the schema.
    """
    what = what or (str(path) if path is not None else schema.__name__)
    if path is not None:
        try:
            text = read_text(path, "YAML file")
        except FileError as e:
            raise ConfigError(str(e)) from None
        if not text.strip():
            raise ConfigError(f"{what} is empty; write the {schema.__name__} keys into it, or leave the file out "
                              f"for the defaults")
    else:
        text = data if data is not None else ""
        if not text.strip():
            text = "{}"
    check_yaml_nodes(text, what)
    try:
        plain = yaml_load(data=text)
    except Exception as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: not YAML: {msg}") from None
    check_types(schema, plain, what)
    try:
        value = yaml_load_typed(schema=schema, data=text, defaults=schema())
    except Exception as e:  # pydrake raises RuntimeError/ValueError/TypeError with a message
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: {msg}") from None
    if hasattr(value, "validate"):
        try:
            value.validate()
        except ConfigError as e:
            raise ConfigError(f"{what}: {e}") from None
    return value


def check_types(schema, data, what: str, where: str = "") -> None:
    """Refuses data whose structure or types do not fit a dataclass, naming the key.

    Refuses data (from YAML or JSON) whose structure or types do not fit the dataclass,
    naming the key; pydrake's own messages for a list where a mapping belongs name only the
    value, and a string where a number belongs passes JSON.

    Args:
        schema: the dataclass type.
        data: the plain data (dicts, lists, numbers, strings).
        what: the input's name (a file) for messages.
        where: the key path so far.
    """
    if not isinstance(data, dict):
        keys = ", ".join(f.name for f in dataclasses.fields(schema))
        raise ConfigError(f"{what}: {where or 'the document'} must be a mapping with keys {keys}, not {shown(data)}")
    hints = typing.get_type_hints(schema)
    names = {f.name for f in dataclasses.fields(schema)}
    for key, value in data.items():
        here = f"{where}.{key}" if where else str(key)
        if key not in names:
            raise ConfigError(f"{what}: unknown key {shown(here)} (known: {', '.join(sorted(names))})")
        _check_value(hints[key], value, what, here)


def _check_value(t, value, what: str, here: str) -> None:
    origin = typing.get_origin(t)
    if dataclasses.is_dataclass(t):
        check_types(t, value, what, here)
    elif t is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{what}: {here} must be true or false, not {shown(value)}")
    elif t is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{what}: {here} must be an integer, not {shown(value)}")
    elif t is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{what}: {here} must be a number, not {shown(value)}")
    elif t is str:
        if not isinstance(value, str):
            raise ConfigError(f"{what}: {here} must be a string, not {shown(value)}")
    elif origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{what}: {here} must be a mapping, not {shown(value)}")
        key_type, item = typing.get_args(t) or (typing.Any, typing.Any)
        for k, v in value.items():
            _check_value(key_type, k, what, f"{here} key")
            _check_value(item, v, what, f"{here}.{k}")
    elif origin in (list, tuple):
        if not isinstance(value, list):
            raise ConfigError(f"{what}: {here} must be a list, not {shown(value)}")
        (item,) = typing.get_args(t)[:1] or (typing.Any,)
        for i, v in enumerate(value):
            _check_value(item, v, what, f"{here}[{i}]")


def is_name(text) -> bool:
    """Is text a name (of an arm, a joint, a robot): 1 to 64 letters, digits, '_' or '-', not starting with a digit?"""
    return isinstance(text, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}", text) is not None


def load_scenario(path: str | pathlib.Path | None = None, *, data: str | None = None, robot=None) -> Scenario:
    """Loads and validates a :class:`Scenario` (the defaults when neither is given).

    With a robot (an :class:`arplace_drake.robot.Robot`), its ``arm`` must be one of the robot's
    and its start must leave the robot's footprint clear of the table.
    """
    scenario = Scenario().validate() if path is None and data is None else load_yaml(Scenario, path, data=data)
    if robot is not None:
        what = str(path) if path is not None else "scenario"
        if scenario.arm and scenario.arm not in robot.arm_names():
            raise ConfigError(f"{what}: arm {shown(scenario.arm)} is not an arm of robot {robot.name} (its arms: "
                              f"{', '.join(robot.arm_names())})")
        s = scenario.robot_start
        robot.check_start(scenario.table, (s.x, s.y, s.theta), f"{what}: robot_start")
    return scenario
