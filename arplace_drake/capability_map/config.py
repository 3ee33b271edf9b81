"""What a capability map is built from: its config, the arm model's file, and their hash.

No ``from __future__ import annotations`` here: pydrake's YAML loader needs the field
types as real types, not strings.
"""

import dataclasses
import hashlib
import json
import pathlib

from pydrake.multibody.plant import MultibodyPlant

from arplace_drake import kinematics
from arplace_drake.config import ConfigError, check_finite
from arplace_drake.errors import ArplaceError
from arplace_drake.scene import MakeParser

FORMAT_VERSION = 1


class CapabilityMapError(ArplaceError, RuntimeError):
    """A map file that cannot be used (corrupted, truncated, or for another model)."""


@dataclasses.dataclass
class CapabilityMapConfig:
    """How a capability map is built."""

    # Edge of a voxel (and diameter of its sphere), metres; 0.05 by default, 0.025 fine.
    voxel_size: float = 0.05
    # Points on each voxel's sphere (Fibonacci spiral).
    n_points: int = 200
    # Rolls of the TCP about its approach axis at each point, equally spaced.
    n_rolls: int = 12
    # Half the edge of the cube around the mount, metres; 0 means the arm's reach plus a voxel.
    extent: float = 0.0
    # IK backend: "analytic" (this project's arm only) or "drake" (any arm model).
    backend: str = "analytic"
    # The arm model: a package:// URL or a file path, and its frames and joints.
    arm_model: str = "package://arplace/powercube_arm.urdf"
    mount_frame: str = "arm_arm_mount"
    tcp_frame: str = "arm_tcp"
    # The arm's joints in chain order; empty means every revolute joint of the model.
    arm_joints: list[str] = dataclasses.field(default_factory=list)
    # drake backend: random restarts after the warm starts of a frame fail.
    drake_restarts: int = 1
    # drake backend: share of frames tried from a random start (the seeds of the search).
    drake_seed_fraction: float = 0.25
    # drake backend: position tolerance of the IK constraints, metres (on the TCP origin and
    # on points 0.1 m along its x and z axes, so about 2 mrad in orientation).
    drake_tolerance: float = 2e-4
    # Random seed (drake backend restarts).
    random_seed: int = 0

    def validate(self) -> "CapabilityMapConfig":
        """Checks values that YAML types alone cannot; returns self."""
        check_finite(self, "capability map config")
        if not self.voxel_size > 0:
            raise ConfigError(f"voxel_size must be positive, not {self.voxel_size}")
        if self.n_points < 1 or self.n_rolls < 1:
            raise ConfigError(f"n_points and n_rolls must be at least 1, not {self.n_points}, {self.n_rolls}")
        if self.extent < 0:
            raise ConfigError(f"extent must be 0 (automatic) or positive, not {self.extent}")
        if self.backend not in ("analytic", "drake"):
            raise ConfigError(f"backend must be 'analytic' or 'drake', not {self.backend!r}")
        if self.drake_restarts < 0 or not self.drake_tolerance > 0 or not 0 < self.drake_seed_fraction <= 1:
            raise ConfigError("drake_restarts must be >= 0, drake_tolerance positive and "
                              "drake_seed_fraction in (0, 1]")
        return self

    def map_key(self) -> dict:
        """The fields that determine the map's content (not how it is computed)."""
        d = dataclasses.asdict(self)
        if self.backend == "analytic":
            for k in ("drake_restarts", "drake_tolerance", "drake_seed_fraction", "random_seed"):
                d.pop(k)
        return d


def model_path(url: str) -> pathlib.Path:
    """The file of a model named by a ``package://`` URL or a path."""
    if "://" not in url:
        return pathlib.Path(url)
    pkg, rel = url.split("://", 1)[1].split("/", 1)
    return pathlib.Path(MakeParser(MultibodyPlant(0.0)).package_map().GetPath(pkg)) / rel


def map_hash(config: CapabilityMapConfig) -> str:
    """SHA-256 of the arm model file and the config fields that determine the map."""
    h = hashlib.sha256()
    path = model_path(config.arm_model)
    try:
        h.update(path.read_bytes())
    except OSError as e:
        raise ConfigError(f"cannot read arm model {config.arm_model}: {e.strerror}") from None
    if config.backend == "analytic":
        # The closed form is code, not a model file: its geometry is part of the key.
        h.update(repr(kinematics.POWERCUBE_ARM).encode())
    h.update(json.dumps(config.map_key(), sort_keys=True).encode())
    h.update(str(FORMAT_VERSION).encode())
    return h.hexdigest()
