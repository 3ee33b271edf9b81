"""``arplace robot import``: a robot folder from a URDF (and SRDF) as it ships, with no line written by hand.

:func:`import_robot` writes ``OUT/NAME.urdf`` (a copy Drake reads: :mod:`arplace_drake.robot.urdf_copy`),
``OUT/meshes/`` and a commented ``OUT/robot.yaml`` that ``--robot OUT/robot.yaml`` takes. What the
description needs is derived, and each value's comment says from what:

* the base: the SRDF's planar or floating virtual joint, or a URDF planar or floating joint at the
  root, is removed, and the loader adds the x, y, theta joints itself (``base.add_joints``); a root
  with no joint at all is taken as the base too. Joints no stage drives (wheels, casters) are welded.
  The footprint is the base's collision geometry projected on the floor (a rectangle about the base
  frame).
* arms: SRDF groups that are chains (or a list of joints along one path), or ``--arm BASE:TIP``;
  the TCP is the end effector group's parent link (else the chain's tip), turned so that its z axis
  is the approach (from the fingers' joints towards the TCP) and y the fingers' closing axis, and moved
  to the centre of the pads; the fingers are the end effector group's joints (else the prismatic
  joints below the tip), each with its opening direction (``finger_signs``), the opening and closing
  positions from the joint limits, and the pads (length, width) from the fingers' collision geometry.
* the tuck: the SRDF ``group_state`` of the arm that keeps the TCP nearest the base's footprint, among
  those free of self-collision (or ``--tuck NAME``).
* self-collision: SRDF ``disable_collisions`` pairs become Drake collision filter groups in the copy
  (Drake already ignores pairs of links joined by a joint); pairs still in contact at the tuck (convex
  hulls of meshes overlap) are filtered too, and listed.
* a hand in its own URDF (``--hand``): its links and joints join the robot's tree, welded to the
  arm's tip (or ``--hand-parent``, at ``--hand-xyz``/``--hand-rpy``); its root link is the TCP's
  source and its moving joints the fingers (:mod:`arplace_drake.robot.hand`).
* the camera: ``--camera-frame``, else a link on the base whose name says camera, else a frame added
  5 cm above the base's highest point.

The result is checked by loading it exactly as ``--robot`` would (every check a later stage needs).
Nothing is written to ``OUT`` unless everything succeeds.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import re
import shutil
import xml.etree.ElementTree as ET

import numpy as np

from arplace_drake.config import is_name
from arplace_drake.errors import ConfigError, shown
from arplace_drake.robot import geometry
from arplace_drake.robot.description import RobotDescription
from arplace_drake.robot.hand import attach_hand
from arplace_drake.robot.import_plan import arms_of, camera_link, take_base, telescoping_pairs, weld_undriven
from arplace_drake.robot.loaded import make_robot
from arplace_drake.robot.srdf import UrdfTree, parse_xml, read_srdf
from arplace_drake.robot.urdf_copy import (
    MeshCopier,
    Packages,
    add_filters,
    add_link,
    repair_colours,
    strip_unused,
    summary_of,
    unique_materials,
)
from arplace_drake.yaml_io import load_yaml

HEADER = "# Imported by `arplace robot import`"


@dataclasses.dataclass
class Import:
    """What an import derived, for robot.yaml's comments and the summary."""

    name: str
    urdf: pathlib.Path
    srdf: pathlib.Path | None
    base_link: str
    base_note: str
    arms: list
    notes: list = dataclasses.field(default_factory=list)


def import_robot(
    urdf: str | os.PathLike,
    out: str | os.PathLike,
    *,
    srdf: str | os.PathLike | None = None,
    packages: dict | None = None,
    arms: tuple[str, ...] = (),
    camera_frame: str = "",
    tuck: str = "",
    name: str = "",
    hand: str | os.PathLike | None = None,
    hand_parent: str = "",
    hand_origin=(0.0,) * 6,
    progress=None,
) -> pathlib.Path:
    """Writes a robot folder (see the module docstring); returns its robot.yaml.

    Args:
        urdf: the robot's URDF.
        out: the folder written (it must not exist, be empty, or hold an earlier import).
        srdf: its SRDF (None: ``NAME.srdf`` beside the URDF, if there is one).
        packages: ``package://`` packages, name -> folder (searched first).
        arms: SRDF group names or ``BASE:TIP`` link pairs (empty: the SRDF's arm groups).
        camera_frame: the link the camera observes from (empty: see the module docstring).
        tuck: the group state used as the tuck (empty: chosen, see the module docstring).
        name: the robot's name (empty: the URDF's).
        hand: a hand's URDF, welded to the arm (its moving joints become the fingers; None: the
            robot's own hand).
        hand_parent: the link the hand is welded to (empty: the arm's tip).
        hand_origin: the hand's root link in that link: x, y, z (m), roll, pitch, yaw (rad).
        progress: called with one line per step (None: quiet).

    Raises:
        ConfigError: naming the file and the element; nothing is written to ``out``.
    """
    say = progress or (lambda line: None)
    urdf = pathlib.Path(urdf).expanduser().resolve()
    out = pathlib.Path(out).expanduser().resolve()
    _check_out(out)
    root = parse_xml(urdf, "robot")
    tree = UrdfTree.of(root, urdf)
    srdf_path = pathlib.Path(srdf).expanduser().resolve() if srdf else urdf.with_suffix(".srdf")
    if srdf and not srdf_path.is_file():
        raise ConfigError(f"--srdf {srdf}: no such file")
    semantic = read_srdf(srdf_path, tree) if srdf_path.is_file() else None
    if semantic and semantic.missing_joints:
        say(
            f"{srdf_path.name} names joints {urdf.name} lacks (left out): {', '.join(semantic.missing_joints[:6])}"
            + (" ..." if len(semantic.missing_joints) > 6 else "")
        )
    name = name or tree.name
    if not is_name(name):
        raise ConfigError(f"{urdf}: <robot name={shown(name)}> is not a usable name; give --name")
    plan = Import(name, urdf, srdf_path if semantic else None, "", "", [])
    say(
        f"read {urdf.name} ({len(tree.links)} links, {len(tree.joints)} joints)"
        + (f" and {srdf_path.name}" if semantic else "")
    )
    plan.base_link, plan.base_note = take_base(root, tree, semantic, urdf)
    tree = UrdfTree.of(root, urdf)
    part = None
    if hand is not None:
        chains = arms_of(tree, semantic, arms, urdf, fingers=False)
        if len(chains) != 1:
            raise ConfigError(
                f"--hand: {urdf.name} has {len(chains)} arms ({', '.join(a.name for a in chains)}); "
                "give --arm for the one the hand is on"
            )
        part = attach_hand(root, tree, pathlib.Path(hand), hand_parent or chains[0].tip, hand_origin)
        tree = UrdfTree.of(root, urdf)
        plan.notes.append(
            f"the hand {part.path} ({len(part.links)} links) is welded to {part.parent_link} "
            f"at xyz {' '.join(f'{v:g}' for v in hand_origin[:3])}, rpy {' '.join(f'{v:g}' for v in hand_origin[3:])}"
        )
        say(f"hand: {part.path.name} ({len(part.links)} links, {len(part.joints)} moving joints) on {part.parent_link}")
    plan.arms = arms_of(tree, semantic, arms, urdf, part)
    bounded = [j for a in plan.arms for j in a.joints if tree.joints[j].type == "continuous"]
    for j in bounded:  # the IK samples and bounds each joint: a full turn either way of zero
        element = tree.joints[j].element
        element.set("type", "revolute")
        limit = element.find("limit")
        if limit is None:
            limit = ET.SubElement(element, "limit", effort="0", velocity="0")
        limit.set("lower", f"{-np.pi:.6f}"), limit.set("upper", f"{np.pi:.6f}")
    if bounded:
        plan.notes.append(
            f"continuous arm joints {', '.join(bounded)} became revolute within [-pi, pi] (the IK bounds them)"
        )
    welded = weld_undriven(tree, plan)
    if welded:
        plan.notes.append(f"welded {len(welded)} joints no stage drives: {', '.join(welded)}")
    dropped = strip_unused(root)
    colours = repair_colours(root)
    if colours:
        many = len(colours) > 1
        plan.notes.append(
            f"repaired {len(colours)} colour{'s' * many} that {'are' if many else 'is'} not four numbers in "
            "[0, 1] (Drake refuses them): " + ", ".join(f"rgba {c!r}" for c in dict.fromkeys(colours))
        )
    renamed = unique_materials(root)
    if renamed:
        plan.notes.append(f"renamed {renamed} materials defined twice with different colours (Drake refuses that)")
    for arm in plan.arms:
        nested = telescoping_pairs(tree, arm)
        if nested:
            add_filters(root, nested, f"{arm.name}_telescoping")
            plan.notes.append(
                f"{len(nested)} pairs of {arm.name}'s telescoping segments and the links they slide out of "
                "became collision filters (their convex hulls overlap as the segments slide in)"
            )
    if semantic and semantic.disabled:
        add_filters(root, semantic.disabled, "srdf")
        plan.notes.append(f"{len(semantic.disabled)} SRDF disable_collisions pairs became Drake collision filters")
    camera = camera_frame or camera_link(tree, plan.base_link)
    if camera_frame and camera_frame not in tree.links:
        raise ConfigError(f"--camera-frame {shown(camera_frame)}: {urdf.name} has no such link")
    for arm in plan.arms:
        add_link(root, f"{arm.name}_arplace_tcp", arm.source)
    if not camera:
        camera = "arplace_camera"
        add_link(root, camera, plan.base_link)
    staging = out.parent / f".{out.name}.importing-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        # The hand's meshes are named relative to its own file and packages.
        hand_links = part.links if part else frozenset()
        copiers = [(MeshCopier(urdf, Packages(urdf, packages), staging), {e.get("name") for e in root} - hand_links)]
        if part:
            copiers.append((MeshCopier(part.path, Packages(part.path, packages), staging, local="hand"), hand_links))
        for copier, links in copiers:
            copier.rewrite(root, links)
            for pkg, how in copier.packages.how.items():
                if (note := f"package {pkg}: {copier.packages.found[pkg]} (from {how})") not in plan.notes:
                    plan.notes.append(note)
        converted, copied = sum(c.converted for c, _ in copiers), sum(c.copied for c, _ in copiers)
        missing = sum(c.missing_materials for c, _ in copiers)
        if missing:
            plan.notes.append(
                f"{missing} OBJ meshes name a material library that is not there: the copies do not "
                "(Meshcat warns on every view otherwise; their colour comes from the URDF)"
            )
        say(f"meshes: {converted} converted to OBJ, {copied} copied; {summary_of(dropped)}")
        model = staging / f"{name}.urdf"
        try:
            measured = geometry.measure(root, model, plan, camera, tuck, tree.mimic, say)
        except ConfigError as e:
            raise ConfigError(f"{urdf}: {e}") from None
        text = _robot_yaml(plan, measured, camera, dropped, converted, copied)
        (staging / "robot.yaml").write_text(text)
        _check_loads(staging / "robot.yaml")
        if out.exists():
            shutil.rmtree(out)
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    say(f"wrote {out / 'robot.yaml'}")
    return out / "robot.yaml"


def _check_out(out: pathlib.Path) -> None:
    if not out.exists():
        return
    if not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    yaml = out / "robot.yaml"
    if any(out.iterdir()) and not (yaml.is_file() and yaml.read_text(errors="replace").startswith(HEADER)):
        raise ConfigError(f"--out {out}: is not empty and holds no earlier import; give a new folder")


def _robot_yaml(plan: Import, m, camera: str, dropped, converted: int, copied: int) -> str:
    """The robot.yaml text, each derived value with a comment saying where it came from."""
    src = f"{plan.urdf}" + (f" and {plan.srdf}" if plan.srdf else "")
    fp = m.footprint
    lines = [
        f"{HEADER} from {src}.",
        "# Every value below was derived; each comment says from what, so that you can correct it here.",
        f"# {summary_of(dropped)}; meshes: {converted} converted to OBJ, {copied} copied.",
        *[f"# {note}." for note in plan.notes],
        f"name: {plan.name}",
        "directives:",
        f"  - add_model: {{name: {plan.name}, file: {plan.name}.urdf}}",
        "base:",
        f"  # The base link: {plan.base_note}. The loader adds the x, y, theta joints.",
        "  add_joints: true",
        "  joints: [base_x, base_y, base_theta]",
        f"  frame: {_q(plan.base_link)}",
        f"  # The base's collision geometry on the floor spans x {fp[0]:.3f}..{fp[1]:.3f} m and",
        f"  # y {fp[2]:.3f}..{fp[3]:.3f} m about the base frame (lowest point {m.lowest:+.3f} m); the",
        "  # rectangle is centred on the frame.",
        f"  footprint: {{kind: rectangle, size: [{2 * max(-fp[0], fp[1]):.3f}, {2 * max(-fp[2], fp[3]):.3f}]}}",
        "# The capability map rejects IK solutions in which the robot touches itself (its collision",
        "# filters come from the SRDF); off builds it faster.",
        "self_collision: true",
        "arms:",
    ]
    for arm, a in zip(plan.arms, m.arms):
        lines += [
            f"  - name: {arm.name}",
            f"    model: {plan.name}",
            f"    # The chain {arm.mount} -> {arm.tip}"
            + (f" (SRDF group {arm.name})" if plan.srdf else " (--arm)")
            + ".",
            f"    joints: {_q(arm.joints)}",
            *(
                [
                    "    # The URDF's <mimic> joints on the chain (a telescoping arm): follower: [driver, multiplier,",
                    "    # offset]. The IK and the planner move the joints above; these follow.",
                    "    mimic:",
                    *(f"      {_q(f)}: [{_q(d)}, {m:g}, {o:g}]" for f, (d, m, o) in arm.mimic.items()),
                ]
                if arm.mimic
                else []
            ),
            *(
                [
                    f"    # {len(arm.joints)} joints cannot put the TCP at any frame alone: the base turns in place as",
                    "    # part of each reach (its turn is the IK's first variable).",
                    "    turn_base: true",
                ]
                if len(arm.joints) < 6
                else []
            ),
            f"    mount_frame: {_q(arm.mount)}",
            f"    # {arm.source} turned so that z is the approach and y the fingers' closing axis, moved",
            f"    # {a.tcp_shift * 100:.1f} cm to the pads' centre ({arm.name}_arplace_tcp is added to the copy)"
            + (";" if a.snapped else "."),
            *([f"    # {a.snapped}."] if a.snapped else []),
            f"    tcp_frame: {arm.name}_arplace_tcp",
            f"    # {a.tuck_note}",
            f"    tuck: [{', '.join(f'{v:.4g}' for v in a.tuck)}]",
            "    ik: numeric",
            "    gripper:",
            "      # The fingers' joints (their limits give open and closed; signs: the direction that opens).",
            f"      finger_joints: {_q(arm.fingers)}",
            f"      finger_signs: [{', '.join(f'{s:.0f}' for s in a.signs)}]",
            f"      open: {a.open + 0.0:.4f}",
            f"      closed: {a.closed + 0.0:.4f}",
            "      # From the fingers' collision geometry when open: each pad's inner face from the TCP's axis,",
            f"      # and the pads' half length along the approach ({a.pad_note}).",
            f"      jaw_half_width: {a.half_width:.4f}",
            f"      pad_half_length: {a.pad_half_length:.4f}",
            "      pad_center: 0.0",
        ]
    lines += [f"# {m.camera_note}", f"camera_frame: {_q(camera)}", ""]
    return "\n".join(part for line in lines for part in _one_line(line))


def _q(value) -> str:
    """A name or a list of names from the URDF as YAML (JSON is YAML: quoted, escaped)."""
    return json.dumps(value)


def _one_line(line: str) -> list[str]:
    """A line of robot.yaml; a comment that a name or path broke over lines stays comments.

    (Names and paths from someone else's files must not start YAML of their own.)
    """
    parts = re.split(r"[\r\n]", line)
    indent = line[: len(line) - len(line.lstrip())]
    return [parts[0], *(f"{indent}# {rest}" for rest in parts[1:])]


def _check_loads(path: pathlib.Path) -> None:
    """Loads the written description as ``--robot`` would (every check a later stage needs)."""
    description = load_yaml(RobotDescription, path)
    description.folder, description.source = str(path.parent), str(path)
    make_robot(description)
