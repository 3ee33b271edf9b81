"""What a URDF and its SRDF say a robot is, before Drake measures it (for :mod:`arplace_drake.robot.importer`).

The base link (and the planar or floating joint removed from the copy), each arm's chain, TCP
link, finger joints (with the joints that mimic them) and group states, the joints no stage
drives (welded in the copy) and a camera link on the base.
"""

from __future__ import annotations

import dataclasses
import pathlib
import xml.etree.ElementTree as ET

from arplace_drake.config import is_name
from arplace_drake.errors import ConfigError, shown
from arplace_drake.robot.srdf import MOVABLE, Srdf, UrdfTree


@dataclasses.dataclass
class ArmPlan:
    """One arm as the URDF and SRDF describe it (before Drake measures it)."""

    name: str
    source: str
    mount: str
    tip: str
    joints: list
    fingers: list
    # Group states whose joints cover the arm's: name -> values (in joint order).
    states: dict
    # Joints on the chain that follow one of ``joints`` (URDF <mimic>: a telescoping arm's
    # segments): follower -> [driver, multiplier, offset].
    mimic: dict = dataclasses.field(default_factory=dict)


def take_base(root: ET.Element, tree: UrdfTree, srdf: Srdf | None, urdf: pathlib.Path) -> tuple[str, str]:
    """Removes the base's planar or floating joint (the loader adds x, y, theta); returns (base link, how)."""
    virtual = [(n, t, c) for n, (t, c) in (srdf.virtual_joints.items() if srdf else []) if t in ("planar", "floating")]
    moving = [j for j in tree.joints.values() if j.type in ("planar", "floating")]
    if len(moving) > 1:
        raise ConfigError(
            f"{urdf}: joints {', '.join(j.name for j in moving)} are all planar or floating; a base has one"
        )
    if moving:
        j = moving[0]
        if j.parent != tree.root:
            raise ConfigError(f"{urdf}: <joint {j.name}> is {j.type} but not at the root ({j.parent})")
        parent = tree.links[j.parent]
        alone = len(tree.children(j.parent)) == 1 and not parent.findall("visual") + parent.findall("collision")
        root.remove(j.element)
        if alone:
            root.remove(parent)
            return j.child, f"the URDF's {j.type} joint {j.name} from {j.parent} (removed, with {j.parent})"
        j.element.set("type", "fixed")
        root.append(j.element)
        return j.parent, f"the URDF's {j.type} joint {j.name} (made fixed; {j.parent} has more on it)"
    world = tree.links.get(tree.root)
    if tree.root == "world" and len(tree.children("world")) == 1:  # Drake's world itself: the arm is fixed to it
        j = tree.joints[tree.children("world")[0]]
        root.remove(j.element)
        root.remove(world)
        return j.child, f"the URDF's {j.type} joint {j.name} to its world link (removed, with the world link)"
    if virtual:
        n, t, child = virtual[0]
        if child != tree.root:
            raise ConfigError(
                f"{srdf.path}: <virtual_joint {n}> moves {child}, which is not the URDF's root ({tree.root})"
            )
        return child, f"the SRDF's {t} virtual joint {n}"
    return tree.root, "the URDF's root link (no planar joint: taken as the base)"


def arms_of(
    tree: UrdfTree, srdf: Srdf | None, asked: tuple[str, ...], urdf: pathlib.Path, hand=None, *, fingers: bool = True
) -> list[ArmPlan]:
    """The arms: asked for (groups or BASE:TIP), else the SRDF's chain groups with an end effector.

    ``hand`` (a :class:`~arplace_drake.robot.hand.HandPart`): a hand from its own file, welded to
    the arm's tip or below it; its root link is the TCP's source and its moving joints the fingers.
    ``fingers=False`` leaves the fingers out (the arms' chains alone, before a hand is attached).
    """
    if not asked:
        if srdf is None:
            raise ConfigError(f"{urdf}: no SRDF beside it and no --arm: give --srdf FILE or --arm BASE_LINK:TIP_LINK")
        parents = {e[2] for e in srdf.end_effectors.values()}
        hands = {e[1] for e in srdf.end_effectors.values()}
        asked = tuple(g for g in srdf.groups if g in parents) or tuple(
            g.name
            for g in srdf.groups.values()
            if not g.subgroups and g.name not in hands and _is_chain(tree, srdf, g.name)
        )
        if not asked:
            raise ConfigError(
                f"{srdf.path}: no group is an arm (a chain, or the parent group of an end effector); give --arm"
            )
    out = []
    for text in asked:
        if ":" in text:
            base, tip = text.split(":", 1)
            for link in (base, tip):
                if link not in tree.links:
                    raise ConfigError(f"--arm {text}: {urdf.name} has no link {shown(link)}")
            if tree.path(base, tip) is None:
                raise ConfigError(f"--arm {text}: {tip} is not below {base} (not a chain)")
            arm_name, source, group = "arm" if len(asked) == 1 else tip, tip, None
        else:
            if srdf is None or text not in srdf.groups:
                raise ConfigError(
                    f"--arm {text}: {'the SRDF has no such group' if srdf else 'no SRDF to name groups in'}"
                )
            base, tip = _group_chain(tree, srdf, text)
            arm_name, group = text, text
            source = next((e[0] for e in srdf.end_effectors.values() if e[2] == text), tip)
        if not is_name(arm_name) or arm_name == "either":
            arm_name = f"arm{len(out)}"
        moving = [j for j in tree.path(base, tip) if tree.joints[j].type in MOVABLE]
        followers = {j: list(tree.mimic[j]) for j in moving if j in tree.mimic}
        joints = [j for j in moving if j not in followers]
        off_chain = [(f, d) for f, (d, _, _) in followers.items() if d not in joints]
        if off_chain:
            f, d = off_chain[0]
            raise ConfigError(
                f"{urdf}: arm {arm_name}: <joint {f}> on the arm's chain {base} -> {tip} mimics {d}, "
                "which is not an independent joint of the chain"
            )
        if not joints:
            raise ConfigError(f"{urdf}: arm {arm_name}: no moving joint between {base} and {tip}")
        if hand is not None:
            if tree.path(tip, hand.parent_link) is None:
                raise ConfigError(f"--hand-parent {hand.parent_link}: not at or below arm {arm_name}'s tip {tip}")
            source = hand.root_link
        found = _fingers(tree, srdf, group, source, joints, hand) if fingers else []
        states = {}
        for (g, state), values in srdf.states.items() if srdf else []:
            if all(j in values and len(values[j]) == 1 for j in joints) and state not in states:
                states[state] = [values[j][0] for j in joints]
        out.append(ArmPlan(arm_name, source, base, tip, joints, found, states, followers))
    return out


def _is_chain(tree: UrdfTree, srdf: Srdf, name: str) -> bool:
    try:
        _group_chain(tree, srdf, name)
    except ConfigError:
        return False
    return True


def _group_chain(tree: UrdfTree, srdf: Srdf, name: str) -> tuple[str, str]:
    """(base, tip) links of an arm group: its one chain, or its joints along one path."""
    g = srdf.groups[name]
    if len(g.chains) == 1:
        return g.chains[0]
    joints = [j for j in srdf.group_joints(name, tree) if j in tree.joints and tree.joints[j].type in MOVABLE]
    if g.chains or not joints:
        raise ConfigError(f"{srdf.path}: <group {name}> is not a chain (one <chain>, or joints along one path)")
    base, tip = tree.joints[joints[0]].parent, tree.joints[joints[-1]].child
    path = tree.path(base, tip)
    # Joints that follow one of the group's (a telescoping arm's segments) are not the group's own.
    moving = [j for j in (path or []) if tree.joints[j].type in MOVABLE and tree.mimic.get(j, ("",))[0] not in joints]
    if path is None or moving != joints:
        raise ConfigError(f"{srdf.path}: <group {name}>: its joints {', '.join(joints)} do not lie along one chain")
    return base, tip


def _fingers(tree: UrdfTree, srdf: Srdf | None, group: str | None, source: str, joints: list, hand=None) -> list[str]:
    """The finger joints: a hand file's, else the end effector group's, else those below the TCP link; with mimics."""
    ee = [e for e in (srdf.end_effectors.values() if srdf else []) if e[2] == group or e[0] == source]
    if hand is not None:
        found = list(hand.joints)
        where = f"{hand.path}"
    elif ee:
        found = [
            j
            for j in srdf.group_joints(ee[0][1], tree)
            if j in tree.joints and tree.joints[j].type in MOVABLE and j not in joints
        ]
        where = f"{srdf.path}: <group {ee[0][1]}> (the end effector's)"
    else:
        below = tree.below(tree.joints[joints[-1]].child)
        found = [j for j in below if tree.joints[j].type in MOVABLE and j not in joints]
        where = f"the moving joints below {tree.joints[joints[-1]].child}"
    followers = tree.mimic
    found += [f for f, (d, _, _) in followers.items() if d in found and f not in found]
    if not found:
        raise ConfigError(f"{where}: no finger joints: the robot has no gripper the trials can close")
    for f in found:
        if f in followers and (abs(followers[f][1]) != 1 or followers[f][2] != 0):
            raise ConfigError(
                f"<joint {f}> mimics {followers[f][0]} with multiplier {followers[f][1]:g} and offset "
                f"{followers[f][2]:g}; the gripper model couples fingers by +1 or -1 only"
            )
    return found


def telescoping_pairs(tree: UrdfTree, arm: ArmPlan) -> list[tuple[str, str]]:
    """Pairs of links that slide into each other along an arm's telescoping joints (its ``mimic``).

    A telescoping arm's segments are nested tubes: Drake collides each by its convex hull, and the
    hulls overlap as the segments slide in, so every pair among the segments (the children of a
    driver and of the joints that follow it) and the links they slide out of (the driver's parent
    and the links fixed to it) is one the trials must not count.
    """
    pairs = []
    for driver in dict.fromkeys(d for d, _, _ in arm.mimic.values()):
        moving = [driver, *(f for f, (d, _, _) in arm.mimic.items() if d == driver)]
        if any(tree.joints[j].type != "prismatic" for j in moving):
            continue  # revolute couplings (a linkage) are not nested tubes
        segments = [tree.joints[j].child for j in moving]
        housing = {tree.joints[driver].parent}
        grown = True
        while grown:  # the links fixed to the driver's parent, up and down
            near = {
                j.child if j.parent in housing else j.parent
                for j in tree.joints.values()
                if j.type == "fixed" and (j.parent in housing) != (j.child in housing)
            }
            grown = bool(near - housing - set(segments))
            housing |= near - set(segments)
        links = sorted(housing) + segments
        pairs += [(a, b) for i, a in enumerate(links) for b in links[i + 1 :] if not (a in housing and b in housing)]
    return pairs


def weld_undriven(tree: UrdfTree, plan) -> list[str]:
    """Makes every moving joint no arm or gripper uses fixed (wheels, casters, passive joints)."""
    used = {j for a in plan.arms for j in (*a.joints, *a.mimic, *a.fingers)}
    welded = []
    for j in tree.joints.values():
        if j.type in MOVABLE and j.name not in used:
            j.element.set("type", "fixed")
            welded.append(j.name)
    return welded


def camera_link(tree: UrdfTree, base: str) -> str:
    """A link fixed to the base whose name says camera (the shortest such name), or ''."""
    on_base = []
    for j in tree.joints.values():
        path = tree.path(base, j.child) if "camera" in j.child.lower() else None
        if path is not None and all(tree.joints[k].type == "fixed" for k in path):
            on_base.append(j.child)
    return min(on_base, key=len) if on_base else ""
