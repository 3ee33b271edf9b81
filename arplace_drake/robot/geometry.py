"""Measuring an imported robot in Drake: its TCP, fingers, pads, footprint, tuck and contacts at rest.

:func:`measure` is the Drake half of :func:`arplace_drake.robot.importer.import_robot`: it writes
the URDF copy, loads it into a plant with a scene graph, reads the collision geometry (a mesh
by its convex hull, which is what Drake collides), sets the frames the import added (the TCP and,
when there is none, the camera), and rewrites the copy.
"""

from __future__ import annotations

import dataclasses
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Mesh, Sphere
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial import ConvexHull

from arplace_drake.errors import ConfigError, reason
from arplace_drake.robot.tuck import choose_tuck
from arplace_drake.robot.urdf_copy import add_filters
from arplace_drake.table import CUP_RADIUS

# Points of a pad: within this of the finger's innermost point across the jaws, metres.
PAD_DEPTH = 0.005
# The pads lie within this of the fingertips along the approach, metres.
PAD_WINDOW = 0.04
# The camera frame added to a robot without one: this far above the base's highest point, metres.
CAMERA_ABOVE = 0.05


@dataclasses.dataclass
class ArmMeasure:
    """What the plant says about one arm's hand and tuck."""

    signs: list
    open: float
    closed: float
    half_width: float
    pad_half_length: float
    pad_note: str
    tcp_shift: float
    tuck: list
    tuck_note: str
    # How the TCP was put on the wrist's axis ("" if it was not).
    snapped: str = ""


@dataclasses.dataclass
class Measure:
    """What the plant says about the robot (see :func:`measure`)."""

    # The base's collision geometry on the floor: (x min, x max, y min, y max) in the base frame.
    footprint: tuple
    lowest: float
    arms: list
    camera_note: str


def write(root: ET.Element, path: pathlib.Path) -> None:
    """Writes the URDF copy."""
    ET.indent(root)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="utf-8")


class _Plant:
    """The copy loaded into a plant with a scene graph, and one context."""

    def __init__(self, path: pathlib.Path):
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        try:
            Parser(self.plant).AddModels(str(path))
        except Exception as e:
            raise ConfigError(f"{path.name} (the copy of the URDF) does not load in Drake: {reason(e)}") from None
        self.plant.Finalize()
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.ctx = self.plant.GetMyContextFromRoot(self.context)
        self.inspector = self.scene_graph.model_inspector()

    def set(self, values: dict) -> None:
        """Sets one-DOF joints by name."""
        q = self.plant.GetPositions(self.ctx)
        for name, v in values.items():
            q[self.plant.GetJointByName(name).position_start()] = v
        self.plant.SetPositions(self.ctx, q)

    def points(self, bodies, frame) -> np.ndarray:
        """(n, 3) collision-geometry points (mesh hull vertices, primitive corners) of bodies, in a frame."""
        X_FW = frame.CalcPoseInWorld(self.ctx).inverse()
        out = []
        for body in bodies:
            X_WB = body.EvalPoseInWorld(self.ctx)
            for gid in self.plant.GetCollisionGeometriesForBody(body):
                p_G = _shape_points(self.inspector.GetShape(gid))
                X_BG = self.inspector.GetPoseInFrame(gid)
                X = (X_FW @ X_WB @ X_BG).GetAsMatrix4()
                out.append(p_G @ X[:3, :3].T + X[:3, 3])
        return np.vstack(out) if out else np.zeros((0, 3))

    def contacts(self) -> list[tuple[str, str]]:
        """Pairs of bodies (by name) whose collision geometry touches at the context's positions."""
        query = self.scene_graph.get_query_output_port().Eval(self.scene_graph.GetMyContextFromRoot(self.context))
        pairs = set()
        for p in query.ComputePointPairPenetration():
            a = self.plant.GetBodyFromFrameId(self.inspector.GetFrameId(p.id_A)).name()
            b = self.plant.GetBodyFromFrameId(self.inspector.GetFrameId(p.id_B)).name()
            pairs.add(tuple(sorted((a, b))))
        return sorted(pairs)


def _shape_points(shape) -> np.ndarray:
    if isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()
        return np.array([hull.vertex(i) for i in range(hull.num_vertices())])
    if isinstance(shape, Box):
        h = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    if isinstance(shape, (Cylinder, Capsule)):
        a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        half = 0.5 * shape.length() + (shape.radius() if isinstance(shape, Capsule) else 0.0)
        ring = np.stack([shape.radius() * np.cos(a), shape.radius() * np.sin(a)], axis=1)
        return np.vstack([np.column_stack([ring, np.full(16, z)]) for z in (-half, half)])
    if isinstance(shape, Sphere):
        return np.vstack([np.eye(3), -np.eye(3)]) * shape.radius()
    return np.zeros((0, 3))


def _joint_origin(root: ET.Element, name: str) -> ET.Element:
    return next(j for j in root.findall("joint") if j.get("name") == name).find("origin")


def measure(root: ET.Element, path: pathlib.Path, plan, camera: str, tuck: str, mimic: dict, say) -> Measure:
    """Sets the added frames, measures the robot and writes the copy to ``path`` (see the module docstring)."""
    write(root, path)
    p = _Plant(path)
    base = p.plant.GetBodyByName(plan.base_link)
    on_base = list(p.plant.GetBodiesWeldedTo(base))
    pts = p.points(on_base, base.body_frame())
    if not len(pts):
        raise ConfigError(
            f"{plan.urdf}: the base {plan.base_link} and the links fixed to it have no collision geometry"
        )
    fp = (pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max())
    camera_note = f"The camera: link {camera}."
    if camera == "arplace_camera":
        top = float(pts[:, 2].max()) + CAMERA_ABOVE
        _joint_origin(root, "arplace_camera_joint").set("xyz", f"0 0 {top:.4f}")
        camera_note = (
            f"The camera: no link says camera; arplace_camera is added {CAMERA_ABOVE * 100:.0f} cm above the "
            f"base's top ({top:.2f} m)."
        )
    hands = [_hand(p, root, arm, mimic) for arm in plan.arms]
    write(root, path)
    p = _Plant(path)
    markers = [b for arm, hand in zip(plan.arms, hands) for b in _in_the_jaws(p, arm, hand)]
    if markers:  # collision geometry where the object goes: every grasp would collide with it
        for link in root.findall("link"):
            if link.get("name") in markers:
                for c in link.findall("collision"):
                    link.remove(c)
        plan.notes.append(
            f"dropped the collision geometry of {', '.join(markers)}: it lies between the open pads, where "
            "the object goes (a marker link, not part of the hand)"
        )
        write(root, path)
        p = _Plant(path)
    arms = []
    for arm, hand in zip(plan.arms, hands):
        fingers_open = dict(zip(arm.fingers, (s * hand["open"] for s in hand["signs"])))
        q, note, touching = choose_tuck(p, arm, plan.base_link, fp, fingers_open, tuck)
        if touching:
            add_filters(root, touching, f"{arm.name}_tuck")
            plan.notes.append(
                f"in contact at {arm.name}'s tuck, so filtered (convex hulls overlap): "
                + ", ".join(f"{a}-{b}" for a, b in touching)
            )
        arms.append(ArmMeasure(tuck=q, tuck_note=note, **hand))
    write(root, path)
    say(
        f"base {plan.base_link}: footprint {fp[1] - fp[0]:.2f} x {fp[3] - fp[2]:.2f} m; "
        + "; ".join(
            f"arm {a.name}: {len(a.joints)} joints, hand opens {2 * m.half_width * 100:.1f} cm"
            for a, m in zip(plan.arms, arms)
        )
    )
    return Measure(fp, float(pts[:, 2].min()), arms, camera_note)


def _in_the_jaws(p: _Plant, arm, hand: dict) -> list[str]:
    """Links on the hand (not fingers) whose collision geometry lies wholly where a grasped object goes.

    That is between the open pads (|y| under the jaws' half width in the TCP frame), within the
    pads' span along the approach or the cup's radius (|z|), and no wider across (|x|): a link
    such as a grasp-centre marker that some URDFs give a collision shape.
    """
    plant = p.plant
    p.set(dict(zip(arm.fingers, (s * hand["open"] for s in hand["signs"]))))
    tcp = plant.GetFrameByName(f"{arm.name}_arplace_tcp")
    fingers = {b.index() for j in arm.fingers for b in plant.GetBodiesWeldedTo(plant.GetJointByName(j).child_body())}
    w, reach = hand["half_width"], max(hand["pad_half_length"], CUP_RADIUS)
    out = []
    for b in plant.GetBodiesWeldedTo(tcp.body()):
        pts = p.points([b], tcp) if b.index() not in fingers else np.zeros((0, 3))
        if len(pts) and np.all((np.abs(pts[:, 1]) < w) & (np.abs(pts[:, 2]) < reach) & (np.abs(pts[:, 0]) < w)):
            out.append(b.name())
    return out


def _hand(p: _Plant, root: ET.Element, arm, mimic: dict) -> dict:
    """Turns and moves the TCP frame (in ``root``), and measures the fingers (see the module docstring).

    Fingers that mimic another finger joint move with it (multiplier +1 or -1); each other finger
    joint opens the way that widens the gap between the pads.
    """
    plant = p.plant
    S = plant.GetFrameByName(arm.source)
    names = list(arm.fingers)
    joints = [plant.GetJointByName(j) for j in names]
    lo = np.array([j.position_lower_limits()[0] for j in joints])
    hi = np.array([j.position_upper_limits()[0] for j in joints])
    drivers = [j for j in names if j not in mimic or mimic[j][0] not in names]
    p.set(dict(zip(names, 0.5 * (lo + hi))))
    bodies = [b for j in joints for b in plant.GetBodiesWeldedTo(j.child_body())]
    bodies = [b for b in {b.index(): b for b in bodies}.values() if plant.GetCollisionGeometriesForBody(b)]
    # The approach: from the palm (the body the fingers hang from) towards the fingers.
    palm_body = plant.GetJointByName(drivers[0]).parent_body()
    palm = plant.CalcRelativeTransform(p.ctx, S, palm_body.body_frame()).translation()
    centroids = np.array([p.points([b], S).mean(axis=0) for b in bodies])
    approach = centroids.mean(axis=0) - palm
    z = approach / np.linalg.norm(approach)
    flat = centroids - np.outer(centroids @ z, z)
    flat -= flat.mean(axis=0)
    y = np.linalg.svd(flat)[2][0] if len(flat) > 1 else np.zeros(3)
    y -= (y @ z) * z
    if np.linalg.norm(y) < 1e-6:
        raise ConfigError(f"arm {arm.name}: the fingers do not spread across the approach ({arm.source} -> fingers)")
    y /= np.linalg.norm(y)
    R_ST = np.column_stack([np.cross(y, z), y, z])
    sides = [float(np.sign((p.points([b], S) @ R_ST)[:, 1].mean())) for b in bodies]
    if set(sides) != {1.0, -1.0}:
        raise ConfigError(f"arm {arm.name}: the finger links do not lie on both sides of the TCP")

    def gap():
        return _pads([p.points([b], S) @ R_ST for b in bodies], sides, arm.name)

    def move(values: dict) -> dict:  # driver values -> every finger's, mimics following
        out = dict(values)
        for f in names:
            if f in mimic and mimic[f][0] in values:
                out[f] = mimic[f][1] * values[mimic[f][0]]
        return out

    signs = dict.fromkeys(names, 1.0)
    for d in drivers:
        i = names.index(d)
        p.set(move({d: lo[i]}))
        at_lo = gap()[0]
        p.set(move({d: hi[i]}))
        at_hi = gap()[0]
        p.set(move({d: 0.5 * (lo[i] + hi[i])}))
        if abs(at_hi - at_lo) < 1e-4:
            raise ConfigError(
                f"arm {arm.name}: moving finger joint {d}"
                + (" (and the joints that mimic it)" if len(drivers) < len(names) else "")
                + " does not change the gap between the pads"
            )
        signs[d] = 1.0 if at_hi > at_lo else -1.0
    for f in names:
        if f not in drivers:
            signs[f] = mimic[f][1] * signs[mimic[f][0]]
    sign = [signs[f] for f in names]
    opens = [h if s > 0 else -lw for s, lw, h in zip(sign, lo, hi)]
    closes = [lw if s > 0 else -h for s, lw, h in zip(sign, lo, hi)]
    open_, closed = float(min(opens)), float(max(closes))
    p.set({f: s * closed for f, s in zip(names, sign)})
    gap_closed = gap()[0]
    p.set({f: s * open_ for f, s in zip(names, sign)})
    width, z0, z1, y_c, x_c = gap()
    if not gap_closed < 2 * CUP_RADIUS < width:
        raise ConfigError(
            f"arm {arm.name}: where its pads face each other, the hand opens {width * 100:.1f} cm and closes to "
            f"{gap_closed * 100:.1f} cm (by the fingers' collision geometry); the cup is {2 * CUP_RADIUS * 100:.0f} cm "
            f"wide, so this hand cannot take it"
        )
    centre = np.array([x_c, y_c, 0.5 * (z0 + z1)])
    p_S, R_ST, snapped = _onto_wrist_axis(p, S, arm, R_ST @ centre, R_ST)
    origin = _joint_origin(root, f"{arm.name}_arplace_tcp_joint")
    origin.set("xyz", " ".join(f"{v:.6f}" for v in p_S))
    origin.set("rpy", " ".join(f"{v:.6f}" for v in RollPitchYaw(RotationMatrix(R_ST)).vector()))
    return dict(
        signs=sign,
        open=open_,
        closed=closed,
        half_width=float(0.5 * width),
        pad_half_length=float(0.5 * (z1 - z0)),
        pad_note=f"where the hulls come within {PAD_DEPTH * 1000:.0f} mm of their nearest: {(z1 - z0) * 100:.1f} cm",
        tcp_shift=float(np.linalg.norm(centre)),
        snapped=snapped,
    )


# A TCP within these of the last arm joint's axis (distance, metres; angle, radians) is put on it.
SNAP_DISTANCE, SNAP_ANGLE = 0.003, np.radians(2.0)


def _onto_wrist_axis(p: _Plant, S, arm, p_S: np.ndarray, R_ST: np.ndarray):
    """(p_S, R_ST, note): the TCP put on the last joint's axis, z along it, when it nearly lies there.

    Then turning the TCP about its approach turns only that joint, which the capability map's
    numeric backend solves for every roll at once (12 times fewer IK solves).
    """
    joint = p.plant.GetJointByName(arm.joints[-1])
    if joint.type_name() != "revolute":
        return p_S, R_ST, ""
    X_SJ = p.plant.CalcRelativeTransform(p.ctx, S, joint.frame_on_child())
    axis = X_SJ.rotation().matrix() @ np.asarray(joint.revolute_axis())
    axis *= np.sign(axis @ R_ST[:, 2])
    o = X_SJ.translation()
    off = (p_S - o) - ((p_S - o) @ axis) * axis
    angle = float(np.arccos(np.clip(axis @ R_ST[:, 2], -1.0, 1.0)))
    if np.linalg.norm(off) > SNAP_DISTANCE or angle > SNAP_ANGLE:
        return p_S, R_ST, ""
    y = R_ST[:, 1] - (R_ST[:, 1] @ axis) * axis
    y /= np.linalg.norm(y)
    note = (
        f"put on {joint.name()}'s axis ({np.linalg.norm(off) * 1000:.1f} mm and {np.degrees(angle):.1f} deg off it), "
        f"so that the map solves every roll at once"
    )
    return p_S - off, np.column_stack([np.cross(y, axis), y, axis]), note


def _pads(points: list, sides: list, arm: str, step: float = 0.001):
    """(gap, z0, z1, y centre, x centre) of the pads: where the fingers' convex hulls face each other closest.

    Along lines parallel to the closing axis (y) through x = the fingers' common x centre, at
    depths z along the approach, each finger's hull (what Drake collides) begins at its inner face;
    the gap is the least distance between the faces within PAD_WINDOW of the fingertips (a hand
    grasps with its fingertips; behind them a linkage may come closer), the pads the depths whose
    gap is within 2 PAD_DEPTH of it.
    """
    pts = [q for q in points if len(q)]
    x_c = 0.5 * (max(q[:, 0].min() for q in pts) + min(q[:, 0].max() for q in pts))
    every = np.vstack(pts)
    zs = np.arange(every[:, 2].min(), every[:, 2].max(), step)
    plus, minus = np.full(len(zs), np.inf), np.full(len(zs), -np.inf)
    for q, side in zip(points, sides):
        if len(q) < 4:
            continue
        eq = ConvexHull(q).equations  # a . p + b <= 0 inside
        rest = eq[:, 0] * x_c + eq[:, 2] * zs[:, None] + eq[:, 3]  # (Z, F)
        ay = eq[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -rest / ay
        lo = np.where(ay < 0, t, -np.inf).max(axis=1)
        hi = np.where(ay > 0, t, np.inf).min(axis=1)
        inside = (lo <= hi) & np.all((ay != 0) | (rest <= 1e-12), axis=1)
        if side > 0:
            plus = np.where(inside, np.minimum(plus, lo), plus)
        else:
            minus = np.where(inside, np.maximum(minus, hi), minus)
    gaps = np.where(np.isfinite(plus) & np.isfinite(minus), plus - minus, np.nan)
    if not len(zs) or np.all(np.isnan(gaps)):
        raise ConfigError(f"arm {arm}: the fingers' pads do not face each other across the TCP's axis")
    # The pads are at the fingertips: within PAD_WINDOW of where both fingers end along the approach.
    both = np.flatnonzero(np.isfinite(gaps))
    distal = zs[both].max()
    gaps = np.where(zs >= distal - PAD_WINDOW, gaps, np.nan)
    best = np.nanmin(gaps)
    near = np.flatnonzero(gaps <= best + 2 * PAD_DEPTH)
    k = int(np.nanargmin(gaps))
    y_c = 0.5 * (plus[k] + minus[k])
    return float(best), float(zs[near].min()), float(zs[near].max()), float(y_c), float(x_c)
