"""Configuration schemas shared by every stage: planar poses, the table's pose, the cup on it.

No ``from __future__ import annotations`` here: Drake's ``yaml_load_typed`` needs the field
types of a schema as real types, not strings. Schemas are loaded with
:func:`arplace_drake.yaml_io.load_yaml`.
"""

import dataclasses
import math
import re
from typing import Any

from arplace_drake.errors import ConfigError

# Poses in the world lie within this distance of its origin, metres (a kitchen, not 1e308).
WORLD_HALF_SIZE = 100.0
# At most this many trial worker processes per core (each holds a Drake scene, about 175 MB).
WORKERS_PER_CORE = 4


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


def is_name(text) -> bool:
    """Is text a name (of an arm, a joint, a robot): 1 to 64 letters, digits, '_' or '-', not starting with a digit?"""
    return isinstance(text, str) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}", text) is not None
