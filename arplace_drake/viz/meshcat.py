"""Drawing the project's artefacts in Drake's Meshcat."""

from __future__ import annotations

from html import escape as html_escape

import matplotlib
import matplotlib.colors
import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatParams, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.perception import BaseField, Fields, PointCloud

from arplace_drake import frames
from arplace_drake.config import CupOnTable
from arplace_drake.files import atomic_write_text
from arplace_drake.frames import X_WB, rigid
from arplace_drake.hosts import check_host
from arplace_drake.robot import load_robot
from arplace_drake.scenario import ArplaceScenario
from arplace_drake.scene import MakeSceneDiagram
from arplace_drake.trials.physics import PhysicsJudge

# Where Meshcat servers listen unless the user asks otherwise: this machine only.
DEFAULT_HOST = "localhost"


def MakeMeshcat(host: str = DEFAULT_HOST, port: int | None = None) -> Meshcat:
    """A Meshcat server, on this machine only by default.

    A Meshcat server listening on ``host`` (this machine only by default; ``"*"`` for every
    interface) at ``port`` (None: the first free one from 7000).
    """
    params = MeshcatParams(host=check_host(host))
    if port is not None:
        params.port = port
    return Meshcat(params)


def AddCapabilityMapToMeshcat(
    meshcat: Meshcat,
    cmap,
    *,
    X_WA: RigidTransform | None = None,
    path: str = "capability_map",
    min_index: float = 1e-9,
    point_size: float = 0.03,
    min_z: float | None = None,
    cut_towards=None,
) -> int:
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
        min_z: leave out spheres whose centre is below this height in the world (None: keep all).
        cut_towards: a world point (a viewer): leave out the spheres on its side of the
            vertical plane through the mount that faces it (None: keep all).

    Returns:
        How many spheres are drawn.
    """
    D = cmap.reachability_index
    keep = D >= min_index
    p = cmap.voxel_centres()[keep]
    D = D[keep]
    if X_WA is not None:
        p = p @ X_WA.rotation().matrix().T + X_WA.translation()
    if min_z is not None:
        above = p[:, 2] >= min_z + point_size / 2
        p, D = p[above], D[above]
    if cut_towards is not None:
        origin = X_WA.translation() if X_WA is not None else np.zeros(3)
        towards = (np.asarray(cut_towards, float) - origin) * [1.0, 1.0, 0.0]
        far = (p - origin) @ towards <= 0.0
        p, D = p[far], D[far]
    colours = srgb_to_linear(matplotlib.colormaps["jet"](D / 100.0)[:, :3])  # as the colour key shows them
    cloud = PointCloud(len(p), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = p.T
    cloud.mutable_rgbs()[:] = (255 * colours.T).astype(np.uint8)
    meshcat.SetObject(path, cloud, point_size=point_size)
    return len(p)


def RecordCapabilityMapHtml(
    cmap, scenario: ArplaceScenario, path, *, robot=None, arm: str = "", host: str = DEFAULT_HOST
) -> int:
    """Saves an HTML page of the robot in its scene with one arm's capability map around its mount.

    The map's spheres are drawn where they are for the robot standing at the scenario's start
    pose, so the arm, the base, the table and the floor give them scale. Spheres below the
    floor are left out (no base position can use them), and so is the half of the map on the
    viewer's side of the vertical plane through the arm's mount, so the arm stays in sight
    in front of a cut through its map.

    Returns:
        How many spheres are drawn.
    """
    meshcat = MakeMeshcat(host)
    robot = load_robot(robot)
    diagram, _ = MakeSceneDiagram(scenario, robot=robot, meshcat=meshcat)
    s = scenario.robot_start
    X_WA = rigid(X_WB((s.x, s.y, s.theta)) @ robot.arm(robot.default_arm(arm)).X_BA)
    p_WA = X_WA.translation()
    # Looking at the arm from its side, a little above its mount.
    side = X_WA.rotation().matrix()[:, 1] * (1.0 if robot.arm(robot.default_arm(arm)).X_BA[1, 3] >= 0 else -1.0)
    camera = p_WA + 2.4 * side + [0.0, 0.0, 0.6] - 0.8 * X_WA.rotation().matrix()[:, 0]
    drawn = AddCapabilityMapToMeshcat(meshcat, cmap, X_WA=X_WA, min_z=0.0, point_size=0.02, cut_towards=camera)
    diagram.ForcedPublish(diagram.CreateDefaultContext())
    meshcat.SetCameraPose(camera, p_WA - [0.0, 0.0, 0.2])
    name = html_escape(robot.default_arm(arm))
    notes = (
        f"each point: a {cmap.config.voxel_size * 100:g} cm voxel around arm {name}'s mount, coloured by "
        f"the share of its {cmap.config.n_points} x {cmap.config.n_rolls} tool frames the arm reaches; the "
        f"half facing you is cut away"
    )
    atomic_write_text(
        path,
        with_map_legend(
            meshcat.StaticHtml(),
            title="reachability index D [%]",
            notes=notes,
            colormap="jet",
            ticks=("0", "50", "100"),
        ),
    )
    return drawn


def AddProbabilityMapToMeshcat(
    meshcat: Meshcat,
    grid,
    *,
    goal=None,
    goal_radius: float = 0.35,
    path: str = "arplace",
    min_value: float = 0.03,
    z: float = 0.003,
) -> None:
    """Draws an ARPLACE probability map on the floor as a heat map (Fig. 12 b), and the goal.

    Every cell whose probability is at least ``min_value`` becomes a coloured square
    (matplotlib's "viridis": dark low, yellow high); the goal, when given, a red ring of
    ``goal_radius`` (:func:`AddGoalToMeshcat`; :func:`goal_radius_of` a robot).

    Args:
        meshcat: where to draw.
        grid: an :class:`arplace_drake.probability_map.ProbabilityMap` (values in [0, 1], world frame).
        goal: the chosen base position (x, y), or None.
        goal_radius: the goal ring's inner radius, metres (wider than the robot's footprint).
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
        rgb = srgb_to_linear(matplotlib.colormaps["viridis"](np.clip(values[i, j], 0.0, 1.0))[:, :3])
        meshcat.SetTriangleColorMesh(
            f"{path}/map", vertices.T.astype(float), faces.T.astype(np.int32), np.repeat(rgb, 4, axis=0).T.astype(float)
        )
    if goal is not None:
        AddGoalToMeshcat(meshcat, goal, goal_radius, path=f"{path}/goal")


GOAL_RED = Rgba(0.9, 0.1, 0.1, 1.0)
# The outcome sphere of trial and episode pages, metres above the floor (over the robot).
OUTCOME_HEIGHT = 1.9


def AddGoalToMeshcat(meshcat: Meshcat, goal, radius: float, *, path: str = "arplace/goal") -> None:
    """Marks a base goal (x, y in W): a red ring of ``radius`` on the floor around it, and a dot at its centre.

    The ring is wider than the robot's footprint (give its half extent plus a margin), so the
    robot standing at its goal never hides it: it shows around the base.
    """
    x, y = float(goal[0]), float(goal[1])
    ang = np.linspace(0.0, 2 * np.pi, 49)[:-1]
    n = len(ang)
    inner, outer = radius, radius + 0.04
    ring = np.column_stack(
        [
            np.concatenate([inner * np.cos(ang), outer * np.cos(ang)]),
            np.concatenate([inner * np.sin(ang), outer * np.sin(ang)]),
            np.zeros(2 * n),
        ]
    )
    k, k1 = np.arange(n), (np.arange(n) + 1) % n
    faces = np.vstack([np.column_stack([k, k1, n + k]), np.column_stack([k1, n + k1, n + k])])
    meshcat.SetTriangleMesh(f"{path}/ring", ring.T.astype(float), faces.T.astype(np.int32), GOAL_RED)
    meshcat.SetTransform(f"{path}/ring", RigidTransform([x, y, 0.012]))
    meshcat.SetObject(f"{path}/dot", Cylinder(0.03, 0.01), GOAL_RED)
    meshcat.SetTransform(f"{path}/dot", RigidTransform([x, y, 0.012]))


def goal_radius_of(robot) -> float:
    """The goal ring's radius for a robot: its footprint's half extent plus 5 cm, metres."""
    return robot.description.base.footprint.half_extent() + 0.05


def srgb_to_linear(rgb) -> np.ndarray:
    """Colours as matplotlib gives them (sRGB) in the linear space Meshcat's vertex colours are in.

    three.js treats vertex colours as linear and converts the rendered image to sRGB, so
    matplotlib's colours sent unchanged come out washed towards white (viridis' dark purple
    as magenta, its green as cyan).
    """
    rgb = np.asarray(rgb, float)
    return np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)


# Where every view's camera sits relative to its focus, in the table's frame (x along the
# table's long edge, y from the robot's side towards the table), metres: on the robot's side,
# well off to one side along the table's edge, and high. The robot standing at its goal then
# hides floor beside it, not the cells between it and the table where the map's best lie,
# nor its goal ring, the table or the cup.
CAMERA_OFFSET = (1.2, -0.6, 3.6)
CAMERA_TARGET_HEIGHT = 0.4


def SetSceneCamera(meshcat: Meshcat, table, focus) -> None:
    """Places Meshcat's camera on the table's robot side, high, looking down at ``focus`` (x, y in W).

    The table, the cup, a base goal near the table and the heat map under it are all in
    view (Meshcat's default camera sits behind a robot at the origin and hides them).
    Every view calls this with a focus between the cup and where the robot is or goes.
    """
    focus = np.asarray(focus, float)
    R = frames.rotz(table.yaw)[:2, :2]
    camera = focus + R @ np.array(CAMERA_OFFSET[:2])
    meshcat.SetCameraPose([camera[0], camera[1], CAMERA_OFFSET[2]], [focus[0], focus[1], CAMERA_TARGET_HEIGHT])


def scene_focus(table, cup, near_xy) -> np.ndarray:
    """The point every view looks at: midway between the cup (S frame) and a robot position (x, y in W)."""
    return (frames.X_WO(table, cup)[:2, 3] + np.asarray(near_xy, float)[:2]) / 2


def SetEpisodeCamera(meshcat: Meshcat, table, cup_mean) -> None:
    """The scene camera for an episode: focused half a metre in front of the believed cup (S frame)."""
    SetSceneCamera(meshcat, table, frames.X_WO(table, cup_mean)[:2, 3] + frames.rotz(table.yaw)[:2, :2] @ [0.0, -0.5])


# A colour key and notes, pasted into saved HTML pages (Meshcat draws no legends).
_LEGEND = """<div style="position:fixed;left:12px;bottom:12px;z-index:10;background:rgba(255,255,255,0.88);
padding:8px 12px;border-radius:6px;font:13px sans-serif;color:#222;max-width:420px">
<div>{title}</div>{key}
<div style="margin-top:4px">{notes}</div></div>"""
_KEY = """
<div style="width:240px;height:14px;margin:4px 0;background:linear-gradient(to right,{stops})"></div>
<div style="display:flex;justify-content:space-between;width:240px">{ticks}</div>"""


def with_map_legend(
    html: str,
    title: str = "ARPLACE map: P(success)",
    notes: str = "red ring: the base goal",
    *,
    colormap: str = "viridis",
    ticks=("0", "0.5", "1"),
    colour_key: bool = True,
) -> str:
    """A saved Meshcat page with a colour key (``colormap`` from its low to its high end) and notes.

    ``notes`` is HTML (escape what comes from data); ``colour_key=False`` leaves the bar out.
    """
    key = ""
    if colour_key:
        stops = ",".join(matplotlib.colors.to_hex(matplotlib.colormaps[colormap](v)) for v in np.linspace(0, 1, 9))
        key = _KEY.format(stops=stops, ticks="".join(f"<span>{t}</span>" for t in ticks))
    legend = _LEGEND.format(title=title, key=key, notes=notes)
    k = html.rfind("</body>")
    return html[:k] + legend + html[k:] if k >= 0 else html + legend


def RecordSceneHtml(
    scenario: ArplaceScenario,
    robot,
    path,
    *,
    probability_map=None,
    goal=None,
    notes: str = "",
    host: str = DEFAULT_HOST,
) -> None:
    """Saves a static page of the scene (the robot at its start), with an ARPLACE map and its goal if given.

    The camera looks from high on the robot's side at the point between the cup and the goal (or
    the robot's start); a map brings its colour key and ``notes`` (HTML) into the page's corner.
    """
    robot = load_robot(robot)
    meshcat = MakeMeshcat(host)
    diagram, _ = MakeSceneDiagram(scenario, robot=robot, meshcat=meshcat)
    diagram.ForcedPublish(diagram.CreateDefaultContext())
    start = scenario.robot_start
    focus = (start.x, start.y) if goal is None else goal
    if probability_map is not None:
        AddProbabilityMapToMeshcat(meshcat, probability_map, goal=goal, goal_radius=goal_radius_of(robot))
    SetSceneCamera(meshcat, scenario.table, scene_focus(scenario.table, (scenario.cup.x, scenario.cup.y), focus))
    html = meshcat.StaticHtml()
    atomic_write_text(path, with_map_legend(html, notes=notes) if probability_map is not None else html)


def RecordTrialHtml(spec, result, path, *, fps: int = 20, probability_map=None, host: str = DEFAULT_HOST) -> None:
    """Saves a self-contained HTML animation of a trial.

    Saves a self-contained HTML animation of a trial: the base path, the arm motion, and
    a sphere over the robot coloured by the outcome (green success, red failure); with a
    ``probability_map``, the ARPLACE heat map on the floor and the trial's goal.

    A trial the physics judge decided is recorded from its contact simulation, run again
    (it is deterministic), so the grasp and the lift are what the judge saw; any other trial
    is replayed kinematically from the result's planned paths, with the cup at its true
    position.
    """
    meshcat = MakeMeshcat(host)
    robot = load_robot(spec.robot or None)
    arm = result.arm or (robot.arm_names()[0] if spec.arm == "either" else spec.arm)  # the arm that moved
    base_path = np.asarray(result.base_path or [result.base_pose], float)
    arm_path = np.asarray(result.arm_path, float).reshape(-1, robot.arms[arm].dof)
    _draw_trial_markers(meshcat, spec, result, base_path, probability_map)
    if spec.judge == "physics" and len(arm_path):
        judge = PhysicsJudge(spec.table, meshcat=meshcat, robot=robot, task=spec.task)
        judge.visualizer.StartRecording(set_transforms_while_recording=False)
        grasp = judge.task.first_pose(result.grasp)
        judge.judge(base_path, arm, arm_path, 0, result.cup_true, spec.table, grasp=grasp)
        judge.visualizer.StopRecording()
        judge.visualizer.PublishRecording()
        meshcat.SetTransform("trial/outcome", RigidTransform([base_path[-1][0], base_path[-1][1], OUTCOME_HEIGHT]))
        _save_trial_html(meshcat, path, probability_map)
        return
    scenario = ArplaceScenario(task=spec.task, table=spec.table, cup=CupOnTable(*result.cup_true))
    diagram, models = MakeSceneDiagram(scenario, robot=robot, meshcat=meshcat)
    viz = diagram.GetSubsystemByName("meshcat_visualizer(visualizer)")
    ctx = diagram.CreateDefaultContext()
    plant, pc = models.plant, models.plant.GetMyMutableContextFromRoot(ctx)
    base_speed, arm_speed = robot.description.base.speed, robot.arms[arm].speed
    knots = []
    for a, b in zip(base_path, base_path[1:]):
        n = max(2, int(np.linalg.norm(b[:2] - a[:2]) / base_speed * fps))
        knots += [(a + (b - a) * s, None) for s in np.linspace(0, 1, n, endpoint=False)]
    knots.append((base_path[-1], None))
    for a, b in zip(arm_path, arm_path[1:]):
        n = max(2, int(np.abs(b - a).max() / arm_speed * fps))
        knots += [(base_path[-1], a + (b - a) * s) for s in np.linspace(0, 1, n, endpoint=False)]
    if len(arm_path):
        knots.append((base_path[-1], arm_path[-1]))
    viz.StartRecording(set_transforms_while_recording=False)
    for i, (base, qa) in enumerate(knots):
        ctx.SetTime(i / fps)
        plant.SetPositions(pc, models.robot_positions(base=base, arms={arm: qa} if qa is not None else None))
        meshcat.SetTransform("trial/outcome", RigidTransform([base[0], base[1], OUTCOME_HEIGHT]), i / fps)
        diagram.ForcedPublish(ctx)
    viz.StopRecording()
    viz.PublishRecording()
    _save_trial_html(meshcat, path, probability_map)


def _draw_trial_markers(meshcat, spec, result, base_path, probability_map) -> None:
    """The base path on the floor, the outcome sphere, the map and goal, and the camera of a trial page."""
    line = np.column_stack([base_path[:, 0], base_path[:, 1], np.full(len(base_path), 0.01)]).T
    meshcat.SetLine("trial/base_path", line, 3.0, Rgba(0.1, 0.3, 0.9, 1))
    colour = Rgba(0.1, 0.8, 0.2, 1) if result.success else Rgba(0.9, 0.1, 0.1, 1)
    meshcat.SetObject("trial/outcome", Sphere(0.05), colour)
    if probability_map is not None:
        AddProbabilityMapToMeshcat(
            meshcat, probability_map, goal=spec.base_goal, goal_radius=goal_radius_of(load_robot(spec.robot or None))
        )
    SetSceneCamera(meshcat, spec.table, scene_focus(spec.table, result.cup_true, spec.base_goal))


def _save_trial_html(meshcat, path, probability_map) -> None:
    html = meshcat.StaticHtml()
    notes = "red ring: the base goal; sphere over the robot: the outcome (green success, red failure)"
    atomic_write_text(path, with_map_legend(html, notes=notes) if probability_map is not None else html)
