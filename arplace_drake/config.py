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
from typing import Any, TypeVar

import numpy as np
from pydrake.common.yaml import yaml_load, yaml_load_typed

from arplace_drake.errors import ArplaceError

# Table top size and height, metres; must match models/table.sdf (a test checks it).
TABLE_SIZE = (1.2, 0.8)
TABLE_HEIGHT = 0.75
# Cup radius and height, metres; must match models/cup.sdf (a test checks it).
CUP_RADIUS = 0.035
CUP_HEIGHT = 0.10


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
    # Arm used for grasping: "right" or "left".
    arm: str = "right"

    def validate(self) -> "Scenario":
        """Checks values that YAML types alone cannot; returns self."""
        check_finite(self, "scenario")
        if self.arm not in ("left", "right"):
            raise ConfigError(f"scenario.arm must be 'left' or 'right', not {self.arm!r}")
        check_cup_on_table(self.cup.x, self.cup.y, "scenario.cup")
        return self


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
    try:
        if path is not None:
            text = pathlib.Path(path).read_text()
        else:
            text = data if data is not None else ""
    except OSError as e:
        raise ConfigError(f"cannot read {what}: {e.strerror}") from None
    if not text.strip():
        text = "{}"
    try:
        plain = yaml_load(data=text)
    except Exception as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: not YAML: {msg}") from None
    _check_shape(schema, plain, what, "")
    try:
        value = yaml_load_typed(schema=schema, data=text, defaults=schema())
    except Exception as e:  # pydrake raises RuntimeError/ValueError/TypeError with a message
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: {msg}") from None
    if hasattr(value, "validate"):
        value.validate()
    return value


def _check_shape(schema, data, what: str, where: str) -> None:
    """Refuses YAML whose structure does not fit the dataclass, naming the key.

    Refuses YAML whose structure does not fit the dataclass, naming the key: pydrake's own
    messages for a list where a mapping belongs name only the value.
    """
    import typing
    if not isinstance(data, dict):
        keys = ", ".join(f.name for f in dataclasses.fields(schema))
        raise ConfigError(f"{what}: {where or 'the document'} must be a mapping with keys {keys}, not {data!r}")
    hints = typing.get_type_hints(schema)
    names = {f.name for f in dataclasses.fields(schema)}
    for key, value in data.items():
        here = f"{where}.{key}" if where else str(key)
        if key not in names:
            raise ConfigError(f"{what}: unknown key {here!r} (known: {', '.join(sorted(names))})")
        t = hints[key]
        if dataclasses.is_dataclass(t):
            _check_shape(t, value, what, here)
        elif t in (float, int) and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise ConfigError(f"{what}: {here} must be a number, not {value!r}")
        elif t is str and not isinstance(value, str):
            raise ConfigError(f"{what}: {here} must be a string, not {value!r}")


def load_scenario(path: str | pathlib.Path | None = None, *, data: str | None = None) -> Scenario:
    """Loads and validates a :class:`Scenario` (the defaults when neither is given)."""
    if path is None and data is None:
        return Scenario().validate()
    return load_yaml(Scenario, path, data=data)
