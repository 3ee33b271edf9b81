"""The robot description: one YAML per robot (``models/robots/NAME.yaml``) says which robot it is.

No ``from __future__ import annotations`` here: pydrake's YAML loader needs the field types
as real types, not strings.

A description puts the robot's model files together with Drake's model directives
(``directives:``, the ``add_model`` / ``add_weld`` / ``add_frame`` list of
``pydrake.multibody.parsing.ProcessModelDirectives``; files by ``package://`` URL or a path
relative to the description), so that a user's arm and base, which usually come as separate
files, are mounted by the description alone. (The older ``models:`` list, each file but the
first welded to a frame of one before it, is still read, with a deprecation message.) It
says which joints move the base in the plane, the base's footprint and speeds, each arm's
joints, mount and TCP frames, tuck configuration and IK, each gripper's fingers, pads and
friction, and the camera's frame. :func:`arplace_drake.robot.load_robot` checks it all against
the models and refuses, naming the file and the field, a missing frame or joint, a model that
does not parse, a gripper without finger joints, or an arm that cannot reach the table top.

Built-in robots: ``b21`` (the paper's: a round base with two 6-DOF PowerCube-style arms) and
``ridgeback_panda`` (a rectangular omnidirectional base with one 7-DOF Panda-style arm).
"""

import dataclasses
import hashlib
import json
import logging
import math
import pathlib
import typing

from arplace_drake.config import is_name
from arplace_drake.errors import ConfigError, shown
from arplace_drake.model_files import ModelRoots, check_model_tree, package_name, resolve_reference
from arplace_drake.packages import models_dir
from arplace_drake.robot.arm_description import ArmDescription, check_range
from arplace_drake.robot.directives import check_directives, directives_below

BUILTIN = ("b21", "ridgeback_panda")

log = logging.getLogger(__name__)


@dataclasses.dataclass
class ModelFile:
    """One model file of the robot."""

    # A package://arplace/... URL, or a path (relative to the description's folder).
    url: str = ""
    # Its model instance's name (unique in the robot).
    name: str = ""
    # Where it is welded: "<model name>::<frame>" of a model listed before it; empty for the first.
    parent: str = ""
    # Its own frame that is welded there (empty: its root body's frame).
    child: str = ""


@dataclasses.dataclass
class Footprint:
    """The base's outline on the floor, in the base frame."""

    # "circle" (radius) or "rectangle" (size, centred on the base frame).
    kind: str = "circle"
    radius: float = 0.26
    size: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])

    def half_extent(self) -> float:
        """The farthest point of the footprint from the base frame's origin, metres."""
        return self.radius if self.kind == "circle" else 0.5 * math.hypot(*self.size)

    def front(self) -> float:
        """How far the footprint reaches ahead of the base frame's origin along x, metres."""
        return self.reach(0.0)

    def reach(self, yaw: float) -> float:
        """How far the footprint reaches from the base frame's origin along the direction at ``yaw``, metres."""
        if self.kind == "circle":
            return self.radius
        return 0.5 * (abs(math.cos(yaw)) * self.size[0] + abs(math.sin(yaw)) * self.size[1])


@dataclasses.dataclass
class BaseDescription:
    """The mobile base: three single-DOF joints move it in the plane (Drake can drive those)."""

    # Prismatic x, prismatic y and revolute theta joints, in that order.
    joints: list[str] = dataclasses.field(default_factory=lambda: ["base_x", "base_y", "base_theta"])
    # The base's body frame (its origin on the floor at the base's centre, x forward).
    frame: str = "base"
    footprint: Footprint = dataclasses.field(default_factory=Footprint)
    # Speed along a path (m/s) and turning speed (rad/s).
    speed: float = 0.4
    turn_speed: float = 0.8
    # The models have no such joints (a URDF as it ships: a planar, floating or fixed root): the
    # loader adds them, named as ``joints``, from the world to ``frame``'s body.
    add_joints: bool = False


# The capability-map settings a description may give besides numeric_* and drake_* (capability_map:).
MAP_FIELDS = ("voxel_size", "n_points", "n_rolls", "extent", "random_seed")


@dataclasses.dataclass
class Rectangle:
    """Base positions relative to the cup (the table's robot-side edge along x), metres."""

    lower: list[float] = dataclasses.field(default_factory=list)
    upper: list[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class RobotDescription:
    """A mobile manipulator (see the module docstring)."""

    name: str = ""
    # Drake model directives putting the robot together: add_model {name, file}, add_weld
    # {parent, child[, X_PC]}, add_frame {name, X_PF}; files by package:// URL or a path relative
    # to the description's folder.
    directives: list[dict[str, typing.Any]] = dataclasses.field(default_factory=list)
    # Deprecated (write directives): the model files, each but the first welded to a frame of
    # one listed before it.
    models: list[ModelFile] = dataclasses.field(default_factory=list)
    # Packages the model files name as package://NAME/... (name -> folder, relative to the
    # description's folder). Every file a model names must lie in the description's folder, one of
    # these packages, the project's model package or a folder of ARPLACE_MODEL_PATH.
    packages: dict[str, str] = dataclasses.field(default_factory=dict)
    # package.xml files (paths relative to the description's folder), as Drake's MakeHardwareStation
    # takes them: each names a package (its <name>) whose folder is the file's.
    package_xmls: list[str] = dataclasses.field(default_factory=list)
    base: BaseDescription = dataclasses.field(default_factory=BaseDescription)
    arms: list[ArmDescription] = dataclasses.field(default_factory=list)
    # The camera's frame (its position is where the cup is observed from).
    camera_frame: str = "camera"
    # The capability map rejects IK solutions in which the arm's model collides with itself
    # (arplace robot import turns it on; its map then takes longer to build).
    self_collision: bool = False
    # Settings of this robot's capability maps, for every command that builds one (fields of
    # CapabilityMapConfig: voxel_size, n_points, n_rolls, extent, numeric_*, drake_*); empty: the
    # defaults (5 cm, 200 points, 12 rolls). A command's own flags override them.
    capability_map: dict[str, typing.Any] = dataclasses.field(default_factory=dict)
    # The exploration rectangle of Table I; empty: from the arm's reach (exploration_box).
    exploration: Rectangle = dataclasses.field(default_factory=Rectangle)
    # Where the description was read from (set by load_robot; a package:// URL for built-ins).
    source: str = ""
    # Its folder, for relative model paths (set by load_robot).
    folder: str = ""

    def key(self) -> str:
        """A hash of the description's content (not of where it was read from)."""
        d = dataclasses.asdict(self)
        d.pop("source"), d.pop("folder")
        # Fields added since user robots' trials were first stored count only when set, so
        # that those robots keep their hash (and their stored trials).
        for field in ("self_collision", "package_xmls", "capability_map"):
            if not d[field]:
                d.pop(field)
        if not d["base"]["add_joints"]:
            d["base"].pop("add_joints")
        for a in d["arms"]:
            if not a["tcp_offset"]["frame"]:
                a.pop("tcp_offset")
            for field in ("mimic", "turn_base"):
                if not a[field]:
                    a.pop(field)
            for field in ("finger_signs", "jaw_half_width"):
                if not a["gripper"][field]:
                    a["gripper"].pop(field)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def arm(self, name: str) -> ArmDescription:
        """The arm of that name."""
        for a in self.arms:
            if a.name == name:
                return a
        raise ConfigError(
            f"robot {self.name} has no arm {shown(name)} (its arms: {', '.join(a.name for a in self.arms)})"
        )

    def arm_names(self) -> list[str]:
        """The arms' names, in order (the order 'either' tries them in)."""
        return [a.name for a in self.arms]

    def model_files(self) -> list[ModelFile]:
        """The robot's model files in order, by model name (the ``add_model`` directives, or ``models``)."""
        if self.models:
            return list(self.models)
        return [
            ModelFile(url=d["add_model"]["file"], name=d["add_model"]["name"])
            for d in self.directives
            if "add_model" in d
        ]

    def arm_directives(self, arm: ArmDescription) -> list:
        """The model directives of the arm's plant on its own: its model and those welded below it ([]: its file)."""
        if self.models:  # the deprecated list welds its models one by one: the arm's file alone
            return []
        files = {m.name: self.model_url(m) for m in self.model_files()}
        return directives_below(self.directives, arm.model, files)

    def model_url(self, model: ModelFile) -> str:
        """A model file's URL or absolute path."""
        if "://" in model.url:
            return model.url
        return str((pathlib.Path(self.folder) / model.url).resolve())

    def model_roots(self) -> ModelRoots:
        """Where the files its models name may lie (see :mod:`arplace_drake.model_files`)."""
        return ModelRoots.for_description(self.folder or pathlib.Path.cwd(), {**self.xml_packages(), **self.packages})

    def xml_packages(self) -> dict[str, str]:
        """The packages ``package_xmls`` name: name -> folder (relative to the description's folder)."""
        out = {}
        for k, text in enumerate(self.package_xmls):
            path = pathlib.Path(self.folder or pathlib.Path.cwd()) / text
            name = package_name(path)
            if not name:
                raise ConfigError(
                    f"{self.source or 'robot description'}: package_xmls[{k}]: {path} is not a package.xml "
                    f"naming its package (<package><name>NAME</name>)"
                )
            out[name] = str(path.resolve().parent)
        return out

    def model_file(self, k: int) -> pathlib.Path:
        """The checked file of the k-th model: it and every file it names lie where they may.

        Raises:
            ModelFileError: naming the description, the field and the file.
        """
        field = f"models[{k}].url" if self.models else f"directives: add_model {self.model_files()[k].name}: file"
        where = f"{self.source or 'robot description'}: {field}"
        roots = self.model_roots()
        base = pathlib.Path(self.folder or pathlib.Path.cwd()) / "robot.yaml"
        path = resolve_reference(self.model_files()[k].url, base, roots, where)
        check_model_tree(path, roots, where)
        return path

    def validate(self) -> "RobotDescription":
        """Checks what the YAML types cannot (the models are checked by load_robot); returns self.

        The messages name the field, not the file: :func:`arplace_drake.config.load_yaml` and
        :func:`arplace_drake.robot.load_robot` put the file in front.
        """
        if not is_name(self.name):
            raise ConfigError(
                f"name must be 1 to 64 letters, digits, '_' or '-' (it names output files), not {shown(self.name)}"
            )
        for pkg, folder in self.packages.items():
            if not is_name(pkg) or not isinstance(folder, str) or not folder:
                raise ConfigError(
                    f"packages: {shown(pkg)}: a package needs a name (letters, digits, '_', '-') and a folder"
                )
        if self.models and self.directives:
            raise ConfigError("give directives (Drake's model directives) or the older models, not both")
        if not self.models and not self.directives:
            raise ConfigError("directives is empty; add_model at least the robot's model file")
        check_directives(self.directives)
        names = [m.name for m in self.model_files()]
        for k, m in enumerate(self.models):
            if not is_name(m.name) or names.count(m.name) > 1:
                raise ConfigError(
                    f"models[{k}].name must be a unique name (letters, digits, '_', '-'), not {shown(m.name)}"
                )
            if not m.url:
                raise ConfigError(f"models[{k}].url is empty")
            if k and "::" not in m.parent:
                raise ConfigError(
                    f"models[{k}].parent must be '<model name>::<frame>' of a model listed "
                    f"before it, not {shown(m.parent)}"
                )
            if k and m.parent.split("::")[0] not in names[:k]:
                raise ConfigError(f"models[{k}].parent {shown(m.parent)} names no model listed before it")
        b = self.base
        if len(b.joints) != 3:
            raise ConfigError(f"base.joints must be three (x, y, theta), not {shown(b.joints)}")
        check_range("base.speed", b.speed, 0.01, 10.0, "m/s")
        check_range("base.turn_speed", b.turn_speed, 0.01, 20.0, "rad/s")
        fp = b.footprint
        if fp.kind == "circle":
            check_range("base.footprint.radius", fp.radius, 0.01, 5.0, "m")
        elif fp.kind == "rectangle":
            if len(fp.size) != 2:
                raise ConfigError(f"base.footprint.size must be two sizes (x, y), not {shown(fp.size)}")
            for i, v in enumerate(fp.size):
                check_range(f"base.footprint.size[{i}]", v, 0.01, 10.0, "m")
        else:
            raise ConfigError(f"base.footprint.kind must be 'circle' or 'rectangle', not {shown(fp.kind)}")
        if not self.arms:
            raise ConfigError("arms is empty")
        for k, a in enumerate(self.arms):
            here = f"arms[{k}]"
            if not is_name(a.name) or a.name == "either" or self.arm_names().count(a.name) > 1:
                raise ConfigError(
                    f"{here}.name must be a unique name (letters, digits, '_', '-'; not 'either'; it "
                    f"names output files), not {shown(a.name)}"
                )
            if a.model not in names:
                raise ConfigError(f"{here}.model {shown(a.model)} is not one of the models {shown(names)}")
            if a.ik not in ("closed_form", "numeric"):
                raise ConfigError(f"{here}.ik must be 'closed_form' or 'numeric', not {shown(a.ik)}")
            if not a.joints or len(a.tuck) != len(a.joints):
                raise ConfigError(
                    f"{here}: joints must be listed, and tuck give one angle per joint "
                    f"({len(a.joints)} joints, {len(a.tuck)} tuck angles)"
                )
            a.check(here)
        bad = [k for k in self.capability_map if k not in MAP_FIELDS and not k.startswith(("numeric_", "drake_"))]
        if bad:
            raise ConfigError(
                f"capability_map.{bad[0]}: not a setting a robot's map takes (those: "
                f"{', '.join(MAP_FIELDS)}, numeric_*, drake_*; the arm's model, frames and joints come from arms)"
            )
        ex = self.exploration
        if (ex.lower or ex.upper) and not (
            len(ex.lower) == len(ex.upper) == 2
            and all(math.isfinite(v) for v in [*ex.lower, *ex.upper])
            and all(a < b for a, b in zip(ex.lower, ex.upper))
        ):
            raise ConfigError("exploration needs lower and upper (dx, dy) with lower < upper, or neither")
        return self


def builtin_path(name: str) -> pathlib.Path:
    """The description file of a built-in robot."""
    return models_dir() / "robots" / f"{name}.yaml"
