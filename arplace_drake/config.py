"""Configuration schemas shared by every stage: planar poses, the table's pose, the cup on it, the map.

No ``from __future__ import annotations`` here: Drake's ``yaml_load_typed`` needs the field
types of a schema as real types, not strings. Schemas are loaded with
:func:`arplace_drake.yaml_io.load_yaml`.
"""

import dataclasses
import math
import re
from typing import Any

from arplace_drake.errors import ConfigError, shown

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


# How the map's Monte-Carlo draws are made (ArplaceConfig.sampling).
SAMPLINGS = ("sobol", "random")


@dataclasses.dataclass
class ArplaceConfig:
    """How the probability map is computed."""

    # Monte-Carlo draws of the cup position (the paper: 100); a power of two for Sobol draws.
    n_samples: int = 128
    # "sobol" (scrambled Sobol points through the belief's Gaussian) or "random" (the paper's).
    sampling: str = "sobol"
    # Gaussian blur of the share, metres (standard deviation); a calibrated PDM's own blur
    # replaces it, since its calibration was fitted for that blur.
    blur: float = 0.025
    # Apply the PDM's calibration, when it has one: the values are then success rates.
    calibrated: bool = True
    # Cell size, metres (the paper: 2.5 cm).
    cell_size: float = 0.025
    # The map's box relative to the believed cup (x, y), metres.
    lower: tuple = (-1.0, -1.5)
    upper: tuple = (1.0, 0.5)
    # Seed of the Monte-Carlo draws.
    random_seed: int = 0
    # Draw only cups on the table top (random draws off it are drawn again; Sobol draws off
    # it are left out).
    on_table: bool = True

    @classmethod
    def uncalibrated(cls, **changes) -> "ArplaceConfig":
        """The paper's map, as this project first computed it: 100 pseudo-random draws, the raw share."""
        return dataclasses.replace(cls(n_samples=100, sampling="random", blur=0.0, calibrated=False), **changes)

    def validate(self) -> "ArplaceConfig":
        """Refuses a config that cannot give a map; returns self."""
        check_finite(self, "ARPLACE config")
        if self.sampling not in SAMPLINGS:
            raise ConfigError(f"ARPLACE config sampling must be one of {SAMPLINGS}, not {shown(self.sampling)}")
        if not 1 <= self.n_samples <= 100_000 or (self.sampling == "sobol" and self.n_samples & (self.n_samples - 1)):
            raise ConfigError(
                f"ARPLACE config n_samples must be from 1 to 100000 (a power of two for Sobol "
                f"draws), not {shown(self.n_samples)}"
            )
        if not 0 <= self.blur <= 0.5 or not 0.001 <= self.cell_size <= 0.5:
            raise ConfigError("ARPLACE config blur must be in [0, 0.5] m and cell_size in [0.001, 0.5] m")
        return self
