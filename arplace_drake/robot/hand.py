"""A hand in its own URDF, welded to an arm's link at import (``arplace robot import --hand``).

Arms often ship without a gripper and grippers in their own description (a Robotiq or an OnRobot
package beside a UR or a Kinova one). :func:`attach_hand` copies the hand's links, joints and
materials into the robot's URDF tree and adds one fixed joint from the arm's link to the hand's
root link, so that everything after it (the tree, the fingers, the TCP, the self-collision
filters, the copy Drake reads) sees one robot. The hand's meshes keep their own references: they
are resolved against the hand's file and packages (:class:`HandPart` tells the mesh copier
which links are the hand's).
"""

from __future__ import annotations

import dataclasses
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

from arplace_drake.errors import ConfigError, shown
from arplace_drake.robot.srdf import MOVABLE, UrdfTree, parse_xml

# The fixed joint added between the arm's link and the hand's root link.
WELD_JOINT = "arplace_hand_weld"


@dataclasses.dataclass
class HandPart:
    """What :func:`attach_hand` added: the hand's file, its links, its moving joints and where it hangs."""

    path: pathlib.Path
    root_link: str
    parent_link: str
    links: frozenset
    joints: list


def attach_hand(root: ET.Element, tree: UrdfTree, hand: pathlib.Path, parent: str, origin=(0.0,) * 6) -> HandPart:
    """Adds the hand URDF's links, joints and materials to ``root``, welded to link ``parent``.

    Args:
        root: the robot's URDF element (changed in place).
        tree: the robot's tree before the hand (names are checked against it).
        hand: the hand's URDF file.
        parent: the robot's link the hand's root link is welded to.
        origin: x, y, z (m) and roll, pitch, yaw (rad) of the hand's root link in ``parent``
            (URDF's ``<origin xyz rpy>``).

    Raises:
        ConfigError: naming the hand's file and the element (a name the robot already uses, a
            parent link the robot lacks, a hand with no moving joint, a bad origin).
    """
    hand = hand.expanduser().resolve()
    hand_root = parse_xml(hand, "robot")
    hand_tree = UrdfTree.of(hand_root, hand)
    if parent not in tree.links:
        raise ConfigError(f"--hand-parent {shown(parent)}: the robot has no such link")
    origin = np.asarray(origin, float)
    if origin.shape != (6,) or not np.all(np.isfinite(origin)):
        raise ConfigError(f"--hand-xyz / --hand-rpy: need three finite numbers each, not {shown(list(origin))}")
    for kind, mine, theirs in (("link", tree.links, hand_tree.links), ("joint", tree.joints, hand_tree.joints)):
        clash = sorted(set(mine) & set(theirs)) + ([WELD_JOINT] if kind == "joint" and WELD_JOINT in theirs else [])
        if clash:
            raise ConfigError(
                f"{hand}: <{kind} {clash[0]}> has a name the robot already uses"
                + (f" (and {len(clash) - 1} more)" if len(clash) > 1 else "")
                + "; rename the hand's or import the two as directives"
            )
    joints = [j for j in hand_tree.joints.values() if j.type in MOVABLE]
    if not joints:
        raise ConfigError(f"{hand}: the hand has no moving joint (revolute or prismatic fingers)")
    for element in hand_root:  # materials too: one defined twice with another colour is renamed later
        if element.tag in ("link", "joint", "material"):
            root.append(element)
    weld = ET.SubElement(root, "joint", name=WELD_JOINT, type="fixed")
    ET.SubElement(weld, "parent", link=parent)
    ET.SubElement(weld, "child", link=hand_tree.root)
    ET.SubElement(
        weld, "origin", xyz=" ".join(f"{v:.9g}" for v in origin[:3]), rpy=" ".join(f"{v:.9g}" for v in origin[3:])
    )
    return HandPart(hand, hand_tree.root, parent, frozenset(hand_tree.links), [j.name for j in joints])
