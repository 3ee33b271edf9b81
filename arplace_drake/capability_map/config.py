"""What a capability map is built from: its config, the arm model's file, and their hash.

No ``from __future__ import annotations`` here: pydrake's YAML loader needs the field
types as real types, not strings.
"""

import dataclasses
import hashlib
import json
import pathlib
import typing

from pydrake.multibody.plant import MultibodyPlant

from arplace_drake import kinematics
from arplace_drake.capability_map.model_key import kinematic_key
from arplace_drake.config import check_finite
from arplace_drake.errors import ArplaceError, ConfigError, shown
from arplace_drake.files import FileError, check_regular_file
from arplace_drake.model_files import trusted_dirs
from arplace_drake.packages import MakeParser, ModelError

FORMAT_VERSION = 1
BACKENDS = ("analytic", "numeric", "drake")
# Sane bounds of a map: voxels of 5 mm to 5 m, at most 10,000 sphere points and 16 rolls.
MIN_VOXEL, MAX_EXTENT, MAX_POINTS, MAX_ROLLS = 0.005, 5.0, 10_000, 16
# The largest arm model file read for the hash, bytes.
MAX_MODEL_BYTES = 50_000_000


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
    # IK backend: "analytic" (this project's arm only), "numeric" (any arm: batched numeric IK
    # on the chain read from Drake) or "drake" (any arm: Drake's InverseKinematics per frame).
    backend: str = "analytic"
    # The arm model: a package:// URL or a file path, and its frames and joints.
    arm_model: str = "package://arplace/powercube_arm.urdf"
    mount_frame: str = "arm_arm_mount"
    tcp_frame: str = "arm_tcp"
    # The arm's joints in chain order; empty means every revolute joint of the model.
    arm_joints: list[str] = dataclasses.field(default_factory=list)
    # Joints on the chain that follow one of arm_joints: follower -> [driver, multiplier, offset]
    # (a robot description's arms[i].mimic).
    arm_mimic: dict[str, list[typing.Any]] = dataclasses.field(default_factory=dict)
    # An arm that turns its base (a description's arms[i].turn_base): the model's root turns about
    # this frame's z axis by a revolute joint named arm_joints[0], and the map is in the world frame
    # (the base frame at no turn); "": the model is welded at its mount.
    turn_frame: str = ""
    # With turn_frame: the map is the same at every turn of the base, so only one row of voxel
    # columns (y = half a voxel, x >= 0) is solved and the others are filled from it by turning their
    # frames (arplace_drake.capability_map.symmetry; about 2 n_side times fewer voxels solved, 148 at
    # 5 cm for the Stretch); false solves every voxel.
    turn_symmetry: bool = True
    # A TCP frame the map adds to the model (a robot description's tcp_offset): tcp_frame fixed to
    # the model's frame tcp_parent at tcp_offset (x, y, z m, roll, pitch, yaw rad); "": the model has it.
    tcp_parent: str = ""
    tcp_offset: list[float] = dataclasses.field(default_factory=list)
    # Drake model directives of the arm's model and the models welded below it, when its TCP lies in
    # another file (a hand of its own: RobotDescription.arm_directives); empty: arm_model alone.
    arm_directives: list[dict[str, typing.Any]] = dataclasses.field(default_factory=list)
    # Reject IK solutions in which the arm's model (the arm, and for an imported robot its base)
    # collides with itself (numeric backend and the oracle; arplace_drake.capability_map.self_collision).
    self_collision: bool = False
    # drake backend: random restarts after the warm starts of a frame fail.
    drake_restarts: int = 1
    # drake backend: share of frames tried from a random start (the seeds of the search).
    drake_seed_fraction: float = 0.25
    # drake backend: position tolerance of the IK constraints, metres (on the TCP origin and
    # on points 0.1 m along its x and z axes, so about 2 mrad in orientation).
    drake_tolerance: float = 2e-4
    # numeric backend: forward-kinematics samples (starts, and the bound of the workspace).
    numeric_samples: int = 300_000
    # numeric backend: sample starts per target after the previous voxel's solution.
    numeric_starts: int = 6
    # numeric backend: a voxel is in reach when a sample lies within its sphere's radius plus this, metres.
    numeric_margin: float = 0.05
    # numeric backend: a sphere point is out of reach, unsolved, when no sample lies within this
    # distance of its target in (position m, 0.1 x approach) space (0: solve every point). Measured
    # on the Kinova Gen3 (52,000 points of 10 voxel rows): the reachable lay within 0.091; 0.1 leaves
    # out 53 % of the unreachable.
    numeric_prune: float = 0.1
    # numeric backend: frames left within this many metres of their target (and ten times as
    # many radians) go to Drake's InverseKinematics (0.8 mm: measured, farther ones do not settle).
    numeric_unsettled: float = 0.0008
    # Random seed (drake backend restarts, numeric backend samples).
    random_seed: int = 0

    def validate(self) -> "CapabilityMapConfig":
        """Checks values that YAML types alone cannot; returns self."""
        check_finite(self, "capability map config")
        if self.self_collision and self.backend == "analytic":
            raise ConfigError("self_collision needs the numeric backend (the closed form does not check it)")
        if not MIN_VOXEL <= self.voxel_size <= MAX_EXTENT:
            raise ConfigError(f"voxel_size must be from {MIN_VOXEL} to {MAX_EXTENT} m, not {shown(self.voxel_size)}")
        if not 1 <= self.n_points <= MAX_POINTS:
            raise ConfigError(f"n_points must be from 1 to {MAX_POINTS}, not {shown(self.n_points)}")
        if not 1 <= self.n_rolls <= MAX_ROLLS:
            raise ConfigError(
                f"n_rolls must be from 1 to {MAX_ROLLS} (the queries keep a point's rolls in one "
                f"16-bit word), not {shown(self.n_rolls)}"
            )
        if not 0 <= self.extent <= MAX_EXTENT:
            raise ConfigError(f"extent must be 0 (automatic) or up to {MAX_EXTENT} m, not {shown(self.extent)}")
        if self.tcp_parent and len(self.tcp_offset) != 6:
            raise ConfigError(
                f"tcp_offset must be six numbers (x, y, z, roll, pitch, yaw), not {shown(self.tcp_offset)}"
            )
        if self.turn_frame and (not self.arm_joints or self.backend == "analytic"):
            raise ConfigError("turn_frame needs arm_joints (the turn's joint first) and the numeric or drake backend")
        if self.backend not in BACKENDS:
            raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, not {shown(self.backend)}")
        if self.drake_restarts < 0 or not self.drake_tolerance > 0 or not 0 < self.drake_seed_fraction <= 1:
            raise ConfigError("drake_restarts must be >= 0, drake_tolerance positive and drake_seed_fraction in (0, 1]")
        if (
            not 1000 <= self.numeric_samples <= 10_000_000
            or not 1 <= self.numeric_starts <= 64
            or not 0 <= self.numeric_margin <= 1
            or not 0 <= self.numeric_prune <= 1
            or not 0 <= self.numeric_unsettled <= 0.1
        ):
            raise ConfigError(
                "numeric_samples must be from 1000 to 10 million, numeric_starts from 1 to 64, "
                "numeric_margin and numeric_prune in [0, 1] and numeric_unsettled in [0, 0.1] m"
            )
        return self

    @property
    def turns_symmetric(self) -> bool:
        """Whether the build solves one slab and fills the rest by turning (``turn_symmetry`` with a turn)."""
        return bool(self.turn_frame) and self.turn_symmetry

    def map_key(self) -> dict:
        """The fields that determine the map's content (not how it is computed)."""
        d = dataclasses.asdict(self)
        numeric = [k for k in d if k.startswith("numeric_")]
        drake = ["drake_restarts", "drake_tolerance", "drake_seed_fraction"]
        # The numeric backend settles its last frames with Drake IK, at drake_tolerance.
        unused = {
            "analytic": drake + numeric + ["random_seed"],
            "drake": numeric,
            "numeric": ["drake_restarts", "drake_seed_fraction"],
        }
        for k in unused[self.backend]:
            d.pop(k)
        if not d["self_collision"]:  # maps built before the option keep their hash
            d.pop("self_collision")
        else:  # since every roll of a point is checked, not only the solver's own (those maps are wrong)
            d["self_collision"] = "every roll"
        # The TCP's offset and the models beyond the arm's file are part of the chain, which
        # map_hash hashes from the plant.
        d.pop("tcp_parent"), d.pop("tcp_offset"), d.pop("arm_directives"), d.pop("arm_mimic")
        if not d["turn_frame"]:  # maps built before the option keep their hash
            d.pop("turn_frame")
        if not self.turns_symmetric:
            d.pop("turn_symmetry")
        return d


def model_path(url: str, *, trusted: bool = True) -> pathlib.Path:
    """The file of a model named by a ``package://`` URL or a path.

    A package URL must stay inside its package (no ``..`` out of it). A path that comes
    from a file someone else may have written (``trusted=False``: a map's metadata) must lie
    in the project's model package, the working folder or a folder of ``ARPLACE_MODEL_PATH``
    (``os.pathsep``-separated).

    Raises:
        ConfigError: an unknown package, a path out of its package or out of the allowed
            folders.
    """
    if "://" in url:
        scheme, rest = url.split("://", 1)
        pkg, _, rel = rest.partition("/")
        if scheme != "package" or not pkg or not rel:
            raise ConfigError(f"arm_model {shown(url)}: only package://<package>/<file> URLs and file paths are read")
        packages = MakeParser(MultibodyPlant(0.0)).package_map()
        if not packages.Contains(pkg):  # GetPath of an unknown package aborts inside Drake
            raise ConfigError(
                f"arm_model {shown(url)}: no package {shown(pkg)} is known (the known: "
                f"{', '.join(sorted(packages.GetPackageNames()))}); give the model file's path"
            )
        root = pathlib.Path(packages.GetPath(pkg)).resolve()
        path = (root / rel).resolve()
        if not path.is_relative_to(root):
            raise ConfigError(f"arm_model {shown(url)} leaves its package {pkg}")
        return path
    path = pathlib.Path(url).resolve()
    if not trusted and not any(path.is_relative_to(d) for d in allowed_model_dirs()):
        raise ConfigError(
            f"arm_model {shown(url)} is outside the folders a map may name (the model package, the "
            f"working folder, ARPLACE_MODEL_PATH); add its folder to ARPLACE_MODEL_PATH to use it"
        )
    return path


def allowed_model_dirs() -> list[pathlib.Path]:
    """The folders a map's metadata may name a model file in (:func:`arplace_drake.model_files.trusted_dirs`)."""
    return trusted_dirs()


def map_hash(config: CapabilityMapConfig, *, trusted: bool = True) -> str:
    """SHA-256 of what the map depends on: the arm's kinematics and the config fields that determine it.

    The arm model is read for its chain from mount to TCP (and, with ``self_collision``, its
    collision geometry and filters): :func:`arplace_drake.capability_map.model_key.kinematic_key`.
    Not its bytes, nor where it lies: a model file given colours, inertias or transmissions, or a
    robot folder moved, keeps its map.

    Args:
        config: the map's config.
        trusted: the config is the user's own (a map file's is not; see :func:`model_path`).
    """
    h = hashlib.sha256()
    try:
        path = check_regular_file(model_path(config.arm_model, trusted=trusted), "model file", MAX_MODEL_BYTES)
        for d in config.arm_directives:
            if "add_model" in d:
                check_regular_file(
                    model_path(str(d["add_model"]["file"]), trusted=trusted), "model file", MAX_MODEL_BYTES
                )
        h.update(kinematic_key(path, config))
    except (FileError, OSError, ModelError) as e:
        raise ConfigError(f"arm model {shown(config.arm_model)}: {e}") from None
    if config.backend == "analytic":
        # The closed form is code, not a model file: its geometry is part of the key.
        h.update(repr(kinematics.POWERCUBE_ARM).encode())
    key = config.map_key()
    key.pop("arm_model")  # where the model lies does not matter; what it is, is hashed above
    h.update(json.dumps(key, sort_keys=True).encode())
    h.update(f"{FORMAT_VERSION}:kinematic".encode())
    return h.hexdigest()


def config_for_arm(robot, arm: str = "", **fields) -> CapabilityMapConfig:
    """The map config of a robot's arm (a :class:`arplace_drake.robot.Robot`; the first arm by default).

    The PowerCube arm's closed form gets the defaults; any other arm the numeric backend on its
    own model file, frames and joints, from the robot's description, whose ``capability_map``
    settings apply to both; ``fields`` override them (voxel size, points, rolls, ...).
    """
    a = robot.arm(robot.default_arm(arm))
    d = robot.description
    if d.capability_map:  # the description's settings, checked here (they are this file's fields)
        try:
            CapabilityMapConfig(**d.capability_map).validate()
        except (ConfigError, TypeError, ValueError) as e:
            raise ConfigError(f"{d.source}: capability_map: {e}") from None
    fields = {**d.capability_map, **fields}
    if a.closed_form:
        return CapabilityMapConfig(**fields)
    model = next(m for m in d.model_files() if m.name == a.description.model)
    return CapabilityMapConfig(
        **{
            "backend": "numeric",
            "arm_model": d.model_url(model),
            "mount_frame": "world" if a.turns_base else a.description.mount_frame,
            "tcp_frame": a.description.tcp_frame,
            "arm_joints": [d.base.joints[2]] * a.turns_base + list(a.description.joints),
            "turn_frame": d.base.frame if a.turns_base else "",
            "arm_mimic": dict(a.description.mimic),
            "tcp_parent": a.description.tcp_offset.frame,
            "tcp_offset": a.description.tcp_offset.numbers() if a.description.tcp_offset.frame else [],
            "arm_directives": d.arm_directives(a.description),
            "self_collision": d.self_collision,
            **fields,
        }
    )
