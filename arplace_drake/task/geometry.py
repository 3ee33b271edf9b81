"""What a task's models say: the support frame, the furniture's footprint and surface, the object's extent.

:func:`measure` parses the task's models in a plant of their own (the furniture's model frame at
the origin) and sets the measured attributes of a :class:`arplace_drake.task.loaded.Task`.
Collision shapes become support functions (:class:`~arplace_drake.task.loaded.Shape`): boxes,
cylinders, capsules, spheres and ellipsoids exactly, meshes by their convex hull's vertices.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, SceneGraph, Sphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from arplace_drake import frames
from arplace_drake.errors import ConfigError, shown
from arplace_drake.packages import MakeParser

# The support surface must hold the object within this distance below S, metres.
_SURFACE_DEPTH = 0.005
# Horizontal directions over which the object's radius is taken (the support function's max).
_DIRECTIONS = np.stack([np.cos(np.radians(np.arange(360))), np.sin(np.radians(np.arange(360))), np.zeros(360)], 1)


@dataclasses.dataclass(frozen=True)
class Shape:
    """A collision shape as its support function: kind, pose (4x4) in a frame, its sizes."""

    kind: str  # box (half extents), cylinder, capsule (radius, half length), sphere (radius), ellipsoid
    # (semi-axes), points (hull vertices)
    X: np.ndarray
    sizes: np.ndarray

    def support(self, d) -> float:
        """Max over the shape's points p of d . p, for a direction d (unit) in the frame."""
        d = np.asarray(d, float)
        c, R = self.X[:3, 3], self.X[:3, :3]
        if self.kind == "box":
            return float(d @ c + np.abs(d @ R) @ self.sizes)
        if self.kind in ("cylinder", "capsule"):
            a = abs(float(d @ R[:, 2]))
            r, h = self.sizes
            radial = math.sqrt(max(0.0, 1.0 - a * a)) if self.kind == "cylinder" else 1.0
            return float(d @ c + r * radial + h * a)
        if self.kind == "sphere":
            return float(d @ c + self.sizes[0])
        if self.kind == "ellipsoid":  # semi-axes along the frame's x, y, z
            return float(d @ c + math.sqrt(float(np.sum((d @ R) ** 2 * self.sizes**2))))
        return float(np.max(self.sizes @ R.T @ d + d @ c))  # hull vertices


def support(shapes, d) -> float:
    """The support function of a union of shapes."""
    return max(s.support(d) for s in shapes)


def add_model(parser, path, where: str):
    """The one model instance of a file, or a ConfigError naming the field."""
    try:
        instances = parser.AddModels(file_name=str(path))
    except Exception as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{where}: {path} does not parse as a model: {msg}") from None
    if len(instances) != 1:
        raise ConfigError(f"{where}: {path} holds {len(instances)} models; a task's model file holds one")
    return instances[0]


def model_frame(plant, instance):
    """The frame a model is placed by: its model frame (SDF ``__model__``), else its first body's."""
    if plant.HasFrameNamed("__model__", instance):
        return plant.GetFrameByName("__model__", instance)
    return plant.get_body(plant.GetBodyIndices(instance)[0]).body_frame()


def object_body(plant, instance, name: str, where: str):
    """The object's body: the named one, or the model's only body."""
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    if name:
        for b in bodies:
            if b.name() == name:
                return b
        raise ConfigError(
            f"{where}: object.body: the model has no body {shown(name)} "
            f"(its bodies: {', '.join(b.name() for b in bodies)})"
        )
    if len(bodies) != 1:
        raise ConfigError(f"{where}: object.body: the model has {len(bodies)} bodies; name the object's")
    return bodies[0]


def _shape(shape, X: np.ndarray) -> Shape:
    if isinstance(shape, Box):
        return Shape("box", X, np.array([shape.width(), shape.depth(), shape.height()]) / 2)
    if isinstance(shape, Cylinder):
        return Shape("cylinder", X, np.array([shape.radius(), shape.length() / 2]))
    if isinstance(shape, Capsule):
        return Shape("capsule", X, np.array([shape.radius(), shape.length() / 2]))
    if isinstance(shape, Sphere):
        return Shape("sphere", X, np.array([shape.radius()]))
    if isinstance(shape, Ellipsoid):
        return Shape("ellipsoid", X, np.array([shape.a(), shape.b(), shape.c()]))
    if isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()
        return Shape("points", X, np.array([hull.vertex(i) for i in range(hull.num_vertices())], float).reshape(-1, 3))
    raise ConfigError(f"a collision shape of kind {type(shape).__name__} cannot be measured")


def shapes_of(plant, scene_graph, context, bodies, X_AW: np.ndarray) -> list[Shape]:
    """The proximity shapes of the bodies, posed in a frame A (X_AW: the world in A)."""
    inspector = scene_graph.model_inspector()
    out = []
    for body in bodies:
        X_WB = plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
        for gid in plant.GetCollisionGeometriesForBody(body):
            X_BG = inspector.GetPoseInFrame(gid).GetAsMatrix4()
            out.append(_shape(inspector.GetShape(gid), X_AW @ X_WB @ X_BG))
    return out


def aabb_xy(shapes) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of shapes in their frame."""
    return (
        -support(shapes, [-1, 0, 0]),
        support(shapes, [1, 0, 0]),
        -support(shapes, [0, -1, 0]),
        support(shapes, [0, 1, 0]),
    )


def measure(task, where: str) -> None:
    """Sets ``X_FS``, ``footprint``, ``obstacle_footprints``, the object's extents and names (see Task)."""
    d = task.description
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    assert isinstance(scene_graph, SceneGraph)
    parser = MakeParser(plant)
    parser.SetAutoRenaming(True)
    furniture = add_model(parser, task.model_paths["furniture"], f"{where}: furniture.model")
    obj = add_model(parser, task.model_paths["object"], f"{where}: object.model")
    obstacles = [
        add_model(parser, task.model_paths[f"obstacles[{k}]"], f"{where}: obstacles[{k}].model")
        for k in range(len(d.obstacles))
    ]
    if not plant.HasFrameNamed(d.furniture.support_frame, furniture):
        names = sorted({plant.get_frame(i).name() for i in plant.GetFrameIndices(furniture)} - {"__model__"})
        raise ConfigError(
            f"{where}: furniture.support_frame: the model has no frame {shown(d.furniture.support_frame)} "
            f"(its frames: {', '.join(names)})"
        )
    F = model_frame(plant, furniture)
    plant.WeldFrames(plant.world_frame(), F)
    body = object_body(plant, obj, d.object.body, where)
    for k, instance in enumerate(obstacles):
        plant.WeldFrames(
            plant.world_frame(), model_frame(plant, instance), frames.rigid(frames.X_WB(_xyyaw(d.obstacles[k].pose)))
        )
    plant.Finalize()
    diagram = builder.Build()
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    X_FS = plant.GetFrameByName(d.furniture.support_frame, furniture).CalcPoseInWorld(context).GetAsMatrix4()
    R = X_FS[:3, :3]
    if abs(R[2, 2] - 1.0) > 1e-6:
        raise ConfigError(
            f"{where}: furniture.support_frame: its z axis must point up (it is {R[:, 2].round(3).tolist()})"
        )
    task.X_FS = X_FS
    task.support_frame, task.object_body = d.furniture.support_frame, body.name()
    task.furniture_name = plant.GetModelInstanceName(furniture)
    task.object_mass = d.object.mass or float(body.default_mass())
    X_SW = np.linalg.inv(X_FS)
    bodies = lambda inst: [plant.get_body(i) for i in plant.GetBodyIndices(inst)]  # noqa: E731
    furniture_shapes = shapes_of(plant, scene_graph, context, bodies(furniture), X_SW)
    if not furniture_shapes:
        raise ConfigError(f"{where}: furniture.model has no collision geometry to stand on")
    task.footprint = aabb_xy(furniture_shapes)
    task.furniture_top = float(X_FS[2, 3] + support(furniture_shapes, [0, 0, 1]))
    task.obstacle_footprints = [aabb_xy(shapes_of(plant, scene_graph, context, bodies(i), X_SW)) for i in obstacles]
    X_OW = np.linalg.inv(plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4())
    object_shapes = shapes_of(plant, scene_graph, context, [body], X_OW)
    if not object_shapes:
        raise ConfigError(f"{where}: object.model: body {body.name()} has no collision geometry to grasp")
    if support(object_shapes, [0, 0, -1]) > 0.002:
        raise ConfigError(
            f"{where}: object.model: frame O must be on the object's base (its geometry reaches below it)"
        )
    task.object_radius = max(support(object_shapes, u) for u in _DIRECTIONS)
    task.object_height = support(object_shapes, [0, 0, 1])
    task.grip_half_width, task.grip_half_depth = grip_extents(object_shapes, task.X_OT)
    _check_surface(task, furniture_shapes, where)


def grip_extents(shapes, X_OT: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per grasp: how far the object reaches from the grasp point across the jaws and along the approach.

    Across the jaws the farther side counts (the jaws must clear it); along the approach the nearer
    (the pads must reach it).
    """
    width, depth = [], []
    for X in X_OT:
        p, y, z = X[:3, 3], X[:3, 1], X[:3, 2]
        width.append(max(support(shapes, y) - y @ p, support(shapes, -y) + y @ p))
        depth.append(min(support(shapes, z) - z @ p, support(shapes, -z) + z @ p))
    return np.array(width), np.array(depth)


def _check_surface(task, shapes, where: str) -> None:
    """Refuses a region whose corners and centre are not over a surface at S (or are under one)."""
    r = task.description.region
    lo, hi = task.centre_bounds()
    points = [(x, y) for x in (lo[0], hi[0], (lo[0] + hi[0]) / 2) for y in (lo[1], hi[1], (lo[1] + hi[1]) / 2)]
    tops, blocks = [], []
    for s in shapes:
        zmin, zmax = -s.support([0, 0, -1]), s.support([0, 0, 1])
        box = aabb_xy([s])
        if zmin <= -_SURFACE_DEPTH and abs(zmax) <= 0.002:
            tops.append(box)
        elif zmax > 0.002 and zmin < task.object_height:
            blocks.append(box)
    inside = lambda b, p: b[0] - 1e-9 <= p[0] <= b[1] + 1e-9 and b[2] - 1e-9 <= p[1] <= b[3] + 1e-9  # noqa: E731
    for p in points:
        if not any(inside(b, p) for b in tops):
            raise ConfigError(
                f"{where}: region x {r.x}, y {r.y}: the object cannot stand at ({p[0]:.3f}, {p[1]:.3f}) of "
                f"S: no surface of the furniture lies at its support frame there"
            )
        if any(inside(b, p) for b in blocks):
            raise ConfigError(
                f"{where}: region x {r.x}, y {r.y}: at ({p[0]:.3f}, {p[1]:.3f}) of S the furniture's "
                f"geometry fills the object's place (below {task.object_height:.3f} m above S)"
            )


def _xyyaw(pose) -> tuple[float, float, float]:
    return (pose.x, pose.y, pose.yaw)
