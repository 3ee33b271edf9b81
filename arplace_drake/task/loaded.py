"""A loaded task: its description checked against its models, and what every stage needs from them.

:func:`load_task` parses the furniture, the object and the obstacles once in a Drake plant and
derives: the support frame's pose in the furniture (its height comes from the model), the
furniture's footprint on the floor and its support surface, the object's extent (its radius
about its vertical axis, its height, and per grasp how far it reaches across the jaws and along
the approach: the support functions of its collision shapes), and the grasp set. It refuses, with
one line naming the file and the field, a support frame or body the model lacks, an object that
cannot lie in the region of the support surface, a grasp pose that is not a rigid transform.

A task is named in trial specs as a built-in's name or ``NAME@HASH`` of its content (the
description and the bytes of every model file), as robots are.
"""

from __future__ import annotations

import functools
import hashlib
import math
import pathlib
import re

import numpy as np

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.errors import ConfigError, shown
from arplace_drake.model_files import (
    ModelFileError,
    ModelRoots,
    check_model_tree,
    load_listed,
    remember_file,
    resolve_reference,
    trust_folder,
)
from arplace_drake.packages import models_dir
from arplace_drake.task.description import TaskDescription, grasp_set
from arplace_drake.task.geometry import measure
from arplace_drake.yaml_io import load_yaml

# The built-in tasks, files under models/tasks/.
BUILTIN_TASKS = ("cup", "bottle_counter", "bowl_coffee_table", "box_shelf")
# A user task's spec name: its name, "@", 16 hex digits of its content hash.
TASK_SPEC_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}@[0-9a-f]{16}")
# Task files this process loaded, for its worker processes to find tasks by spec name.
TASKS_VARIABLE = "ARPLACE_TASKS"


class Task:
    """A checked task (see the module docstring).

    Attributes:
        description: the task's description.
        X_FS: (4, 4) the support frame in the furniture's model frame F (its height: ``X_FS[2, 3]``).
        X_OT, standoffs, grasp_numbers: the grasp set, (G, 4, 4), (G,) and (G,): poses of one number
            are one grasp (a side grasp's two, the gripper's x axis up and down).
        footprint: (xmin, xmax, ymin, ymax) of the furniture's collision geometry, in S's x and y.
        furniture_top: the height of the furniture's highest collision geometry above the floor, metres.
        object_radius, object_height: the object's extent about its vertical axis and above O.
        grip_half_width, grip_half_depth: (G,) per grasp, the farthest the object reaches from the
            grasp point across the jaws (TCP y) and along the approach (TCP z).
        object_body, support_frame, furniture_name: names in the models (the furniture's model's).
        model_paths: the checked files of the furniture, the object and each obstacle.
    """

    def __init__(self, description: TaskDescription, folder: pathlib.Path | None):
        self.description = d = description
        self.folder = folder
        where = d.source or "task"
        roots = ModelRoots.for_description(folder or pathlib.Path.cwd())
        base = (folder or pathlib.Path.cwd()) / "task.yaml"
        self.files: list[pathlib.Path] = []

        def checked(url: str, field: str) -> pathlib.Path:
            try:
                path = resolve_reference(url, base, roots, f"{where}: {field}")
                self.files += check_model_tree(path, roots, f"{where}: {field}")
            except ModelFileError as e:
                raise ConfigError(str(e)) from None
            return path

        self.model_paths = {
            "furniture": checked(d.furniture.model, "furniture.model"),
            "object": checked(d.object.model, "object.model"),
            **{f"obstacles[{k}]": checked(o.model, f"obstacles[{k}].model") for k, o in enumerate(d.obstacles)},
        }
        try:
            self.X_OT, self.standoffs, self.grasp_numbers = grasp_set(d)
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}") from None
        measure(self, where)
        self._check_region(where)

    # -- names ----------------------------------------------------------------------------

    @property
    def name(self) -> str:
        """The task's name."""
        return self.description.name

    @functools.cached_property
    def spec_name(self) -> str:
        """How trial specs name the task: "" for the cup (its ids predate tasks), a built-in's name, or NAME@HASH."""
        if self.builtin:
            return "" if self.name == "cup" else self.name
        h = hashlib.sha256(self.description.key().encode())
        for path in self.files:
            h.update(hashlib.sha256(path.read_bytes()).digest())
        return f"{self.name}@{h.hexdigest()[:16]}"

    @property
    def builtin(self) -> bool:
        """Is this one of the built-in tasks (models/tasks/)?"""
        return self.folder is not None and self.folder.resolve() == (models_dir() / "tasks").resolve()

    def first_pose(self, grasp_number: int) -> int:
        """The index in X_OT of a grasp's first pose (a trial result stores the grasp's number)."""
        return int(np.flatnonzero(self.grasp_numbers == grasp_number)[0])

    @property
    def obstacle_words(self) -> str:
        """What a base or an arm may hit, for messages: "the table", "the counter or an obstacle"."""
        return f"the {self.furniture_name}" + (" or an obstacle" if self.description.obstacles else "")

    # -- poses ----------------------------------------------------------------------------

    def X_WS(self, table: TablePose) -> np.ndarray:
        """The support frame S in the world, for the furniture at ``table``."""
        return frames.X_WS(table, self.X_FS)

    def X_WO(self, table: TablePose, xy) -> np.ndarray:
        """The object standing upright at (x, y) of S."""
        return frames.X_WO(table, xy, self.X_FS)

    @property
    def surface_height(self) -> float:
        """Height of the support surface above the floor, metres."""
        return float(self.X_FS[2, 3])

    @property
    def front_edge(self) -> float:
        """The furniture's front (-y) edge in S, metres: the robot stands beyond it."""
        return float(self.footprint[2])

    # -- where the object may be ----------------------------------------------------------

    def centre_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of the object's centre in S: the region shrunk by the object's radius."""
        r = self.description.region
        lo = np.array([r.x[0], r.y[0]]) + self.object_radius
        hi = np.array([r.x[1], r.y[1]]) - self.object_radius
        return lo, hi

    def on_surface(self, xy) -> np.ndarray:
        """Which object positions (N, 2) in S keep the object's footprint in the region."""
        xy = np.atleast_2d(np.asarray(xy, float))
        lo, hi = self.centre_bounds()
        return np.all((xy >= lo) & (xy <= hi), axis=1)

    def check_on_surface(self, x: float, y: float, what: str = "object") -> None:
        """Refuses an object position (S) whose footprint leaves the region of the support surface."""
        if not (math.isfinite(x) and math.isfinite(y)) or not self.on_surface([[x, y]])[0]:
            lo, hi = self.centre_bounds()
            raise ConfigError(
                f"{what} pose (x={x}, y={y}) is off the {self.furniture_name} top (task {self.name}): "
                f"the object's centre "
                f"must lie within x in [{lo[0]:.3f}, {hi[0]:.3f}] and y in [{lo[1]:.3f}, {hi[1]:.3f}] m of S"
            )

    def distance_to_furniture(self, table: TablePose, x: float, y: float) -> float:
        """Distance of a floor point (W) from the furniture's and the obstacles' footprints, metres; 0 inside."""
        return float(self.footprint_distances(frames.world_to_table(table, [[x, y]], self.X_FS))[0])

    def footprint_distances(self, p_S) -> np.ndarray:
        """Distances of points (N, 2) in S's x and y from the furniture's and the obstacles' footprints; 0 inside."""
        p = np.atleast_2d(np.asarray(p_S, float))
        out = np.full(len(p), np.inf)
        for x0, x1, y0, y1 in [self.footprint, *self.obstacle_footprints]:
            gap = np.maximum(np.maximum([x0, y0] - p, p - [x1, y1]), 0.0)
            out = np.minimum(out, np.hypot(gap[:, 0], gap[:, 1]))
        return out

    def _check_region(self, where: str) -> None:
        lo, hi = self.centre_bounds()
        if np.any(lo > hi):
            raise ConfigError(
                f"{where}: region: the object ({self.object_radius * 100:.1f} cm radius) cannot lie in the region "
                f"x {self.description.region.x}, y {self.description.region.y} m of the support surface"
            )
        for k, p in enumerate(self.description.positions):
            self.check_on_surface(float(p[0]), float(p[1]), f"{where}: positions[{k}]")
        for k, p in enumerate(self.description.test_positions):
            self.check_on_surface(float(p[0]), float(p[1]), f"{where}: test_positions[{k}]")
        self.check_on_surface(*map(float, self.description.object_at), f"{where}: object_at")


def builtin_task_path(name: str) -> pathlib.Path:
    """The file of a built-in task."""
    return models_dir() / "tasks" / f"{name}.yaml"


@functools.cache
def _load_file(path: str) -> Task:
    p = pathlib.Path(path)
    description = load_yaml(TaskDescription, p)
    description.source = str(p)
    task = Task(description, p.parent.resolve())
    if not task.builtin:
        trust_folder(p.parent)
        remember_file(TASKS_VARIABLE, p)
    _BY_SPEC_NAME[task.spec_name] = task
    return task


_BY_SPEC_NAME: dict = {}
_BUILTIN: dict = {}


def load_task(task: str | pathlib.Path | Task | None = None) -> Task:
    """A task, checked against its models.

    Args:
        task: a built-in's name (cup, bottle_counter, bowl_coffee_table, box_shelf), a task file's
            path, a spec name (``""`` or None: the cup; NAME@HASH: a task file loaded in this process
            or listed in ARPLACE_TASKS), or a Task.

    Raises:
        ConfigError: naming the file and the field.
    """
    if isinstance(task, Task):
        return task
    text = str(task) if task else "cup"
    if text in _BUILTIN:  # every trial spec's check asks for its task: no file system call then
        return _BUILTIN[text]
    if text in BUILTIN_TASKS:
        _BUILTIN[text] = _load_file(str(builtin_task_path(text).resolve()))
        return _BUILTIN[text]
    if TASK_SPEC_NAME.fullmatch(text):
        found = load_listed(text, _BY_SPEC_NAME, TASKS_VARIABLE, _load_file)
        if found is None:
            raise ConfigError(
                f"task {shown(text)} is not known here: load its file first (--task PATH) or list it in "
                f"{TASKS_VARIABLE}; a task whose file or models changed has another hash"
            )
        return found
    path = pathlib.Path(text).expanduser()
    if not path.is_file():
        raise ConfigError(f"task {shown(text)}: no such task file (the built-ins: {', '.join(BUILTIN_TASKS)})")
    return _load_file(str(path.resolve()))
