"""Drawing the project's artefacts in Drake's Meshcat."""

from __future__ import annotations

import matplotlib
import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatParams, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud

from arplace_drake.config import CupOnTable, Scenario
from arplace_drake.files import atomic_write_text
from arplace_drake.robot import load_robot
from arplace_drake.scene import MakeSceneDiagram

# Where Meshcat servers listen unless the user asks otherwise: this machine only.
DEFAULT_HOST = "localhost"


def MakeMeshcat(host: str = DEFAULT_HOST, port: int | None = None) -> Meshcat:
    """A Meshcat server, on this machine only by default.

    A Meshcat server listening on ``host`` (this machine only by default; ``"*"`` for every
    interface) at ``port`` (None: the first free one from 7000).
    """
    params = MeshcatParams(host=host)
    if port is not None:
        params.port = port
    return Meshcat(params)


def AddCapabilityMapToMeshcat(meshcat: Meshcat, cmap, *, X_WA: RigidTransform | None = None,
                              path: str = "capability_map", min_index: float = 1e-9,
                              point_size: float = 0.03) -> None:
    """Draws the reachability spheres of a capability map.

    Draws the reachability spheres as points coloured by D (Fig. 5/6), as the PNG
    slices: red high, blue low.

    Args:
        meshcat: where to draw.
        cmap: a CapabilityMap.
        X_WA: the arm mount's pose in the world (identity when None).
        path: the Meshcat path.
        min_index: leave out voxels with D below this (percent).
        point_size: drawn size of a sphere, metres.
    """
    D = cmap.reachability_index
    keep = D >= min_index
    p = cmap.voxel_centres()[keep]
    if X_WA is not None:
        p = p @ X_WA.rotation().matrix().T + X_WA.translation()
    colours = matplotlib.colormaps["jet"](D[keep] / 100.0)[:, :3]
    cloud = PointCloud(len(p), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = p.T
    cloud.mutable_rgbs()[:] = (255 * colours.T).astype(np.uint8)
    meshcat.SetObject(path, cloud, point_size=point_size)


def AddProbabilityMapToMeshcat(meshcat: Meshcat, grid, *, goal=None, path: str = "arplace",
                               min_value: float = 0.005, z: float = 0.003) -> None:
    """Draws an ARPLACE probability map on the floor as a heat map (Fig. 12 b), and the goal.

    Every cell whose probability is at least ``min_value`` becomes a coloured square
    (matplotlib's "viridis": dark low, yellow high); the goal, when given, a red disc.

    Args:
        meshcat: where to draw.
        grid: a :class:`arplace_drake.grid.Grid2D` with values in [0, 1] (world frame).
        goal: the chosen base position (x, y), or None.
        path: the Meshcat path; the map is ``path/map``, the goal ``path/goal``.
        min_value: cells below this are left out, so the floor shows through.
        z: height above the floor, metres.
    """
    values = np.asarray(grid.values, float)
    i, j = np.nonzero(values >= min_value)
    meshcat.Delete(f"{path}/map")
    if len(i):
        c = grid.cell_size
        x0 = grid.origin[0] + i * c
        y0 = grid.origin[1] + j * c
        corners = np.stack([np.column_stack([x0 + dx, y0 + dy]) for dx, dy in ((0, 0), (c, 0), (c, c), (0, c))], 1)
        vertices = np.column_stack([corners.reshape(-1, 2), np.full(4 * len(i), z)])
        k = 4 * np.arange(len(i))[:, None]
        faces = np.vstack([k + [0, 1, 2], k + [0, 2, 3]])
        rgb = matplotlib.colormaps["viridis"](np.clip(values[i, j], 0.0, 1.0))[:, :3]
        meshcat.SetTriangleColorMesh(f"{path}/map", vertices.T.astype(float), faces.T.astype(np.int32),
                                     np.repeat(rgb, 4, axis=0).T.astype(float))
    if goal is not None:
        meshcat.SetObject(f"{path}/goal", Cylinder(0.05, 0.01), Rgba(0.9, 0.1, 0.1, 1.0))
        meshcat.SetTransform(f"{path}/goal", RigidTransform([float(goal[0]), float(goal[1]), z + 0.005]))


def RecordTrialHtml(spec, result, path, *, fps: int = 20, probability_map=None, host: str = DEFAULT_HOST) -> None:
    """Saves a self-contained HTML animation of a trial.

    Saves a self-contained HTML animation of a trial: the base path, the arm motion, and
    a sphere over the robot coloured by the outcome (green success, red failure); with a
    ``probability_map``, the ARPLACE heat map on the floor and the trial's goal.

    The motion is replayed kinematically from the result's planned paths, with the cup at
    its true position.
    """
    meshcat = MakeMeshcat(host)
    robot = load_robot(spec.robot or None)
    arm = result.arm or (robot.arm_names()[0] if spec.arm == "either" else spec.arm)       # the arm that moved
    scenario = Scenario(table=spec.table, cup=CupOnTable(*result.cup_true))
    diagram, models = MakeSceneDiagram(scenario, robot=robot, meshcat=meshcat)
    viz = diagram.GetSubsystemByName("meshcat_visualizer(visualizer)")
    ctx = diagram.CreateDefaultContext()
    plant, pc = models.plant, models.plant.GetMyMutableContextFromRoot(ctx)
    base_path = np.asarray(result.base_path or [result.base_pose], float)
    arm_path = np.asarray(result.arm_path, float).reshape(-1, robot.arms[arm].dof)
    base_speed, arm_speed = robot.description.base.speed, robot.arms[arm].speed
    frames = []
    for a, b in zip(base_path, base_path[1:]):
        n = max(2, int(np.linalg.norm(b[:2] - a[:2]) / base_speed * fps))
        frames += [(a + (b - a) * s, None) for s in np.linspace(0, 1, n, endpoint=False)]
    frames.append((base_path[-1], None))
    for a, b in zip(arm_path, arm_path[1:]):
        n = max(2, int(np.abs(b - a).max() / arm_speed * fps))
        frames += [(base_path[-1], a + (b - a) * s) for s in np.linspace(0, 1, n, endpoint=False)]
    if len(arm_path):
        frames.append((base_path[-1], arm_path[-1]))
    line = np.column_stack([base_path[:, 0], base_path[:, 1], np.full(len(base_path), 0.01)]).T
    meshcat.SetLine("trial/base_path", line, 3.0, Rgba(0.1, 0.3, 0.9, 1))
    colour = Rgba(0.1, 0.8, 0.2, 1) if result.success else Rgba(0.9, 0.1, 0.1, 1)
    meshcat.SetObject("trial/outcome", Sphere(0.05), colour)
    if probability_map is not None:
        AddProbabilityMapToMeshcat(meshcat, probability_map, goal=spec.base_goal)
    viz.StartRecording(set_transforms_while_recording=False)
    for i, (base, qa) in enumerate(frames):
        ctx.SetTime(i / fps)
        plant.SetPositions(pc, models.robot_positions(base=base, arms={arm: qa} if qa is not None else None))
        meshcat.SetTransform("trial/outcome", RigidTransform([base[0], base[1], 1.9]), i / fps)
        diagram.ForcedPublish(ctx)
    viz.StopRecording()
    viz.PublishRecording()
    atomic_write_text(path, meshcat.StaticHtml())
