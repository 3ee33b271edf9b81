"""Reading a robot's URDF kinematic tree and its SRDF (MoveIt's semantic description), safely.

Only what :mod:`arplace_drake.robot.importer` needs: the URDF's links and joints (names, types,
parents, children) and the SRDF's groups (chains, links, joints, subgroups), end effectors,
group states, virtual joints and ``disable_collisions`` pairs. Every reference the SRDF makes
is checked against the URDF: a link or joint it names that the URDF lacks is an error naming
the SRDF and the element.

XML with a document type declaration is refused before it is parsed: a URDF or SRDF has no use
for one, and entity definitions are how an "XML bomb" expands a small file into gigabytes.
"""

from __future__ import annotations

import dataclasses
import pathlib
import xml.etree.ElementTree as ET

from arplace_drake.errors import ConfigError, shown
from arplace_drake.files import FileError, check_regular_file

# The largest URDF or SRDF read, bytes.
MAX_XML_BYTES = 20_000_000
MOVABLE = ("revolute", "continuous", "prismatic")


def parse_xml(path: pathlib.Path, root_tag: str) -> ET.Element:
    """The root element of a URDF or SRDF file, refusing a DOCTYPE (entities), non-XML, or another root.

    Raises:
        ConfigError: naming the file and what is wrong.
    """
    try:
        data = check_regular_file(path, "model file", MAX_XML_BYTES).read_bytes()
    except (FileError, OSError) as e:
        raise ConfigError(f"{path}: {e}") from None
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise ConfigError(f"{path}: has a <!DOCTYPE> or <!ENTITY> declaration; a {root_tag} file needs none (refused)")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        raise ConfigError(f"{path}: does not parse (not XML: {e})") from None
    if root.tag != root_tag:
        raise ConfigError(f"{path}: its root element is <{root.tag}>, not <{root_tag}>")
    return root


@dataclasses.dataclass
class UrdfJoint:
    """One URDF joint: its name, type, parent and child links."""

    name: str
    type: str
    parent: str
    child: str
    element: ET.Element


@dataclasses.dataclass
class UrdfTree:
    """A URDF's links and joints, and its tree (every link's parent joint)."""

    name: str
    links: dict
    joints: dict
    parent_joint: dict
    # URDF mimic joints: follower -> (driver, multiplier, offset), read when the tree is.
    mimic: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def of(cls, root: ET.Element, path: pathlib.Path) -> "UrdfTree":
        """The tree of a parsed URDF; a joint naming a missing link, or a link with two parents, is refused."""
        links = {e.get("name"): e for e in root.findall("link")}
        joints, parent_joint = {}, {}
        for e in root.findall("joint"):
            name, kind = e.get("name", ""), e.get("type", "")
            parent, child = e.find("parent"), e.find("child")
            if not name or parent is None or child is None:
                raise ConfigError(f"{path}: <joint name={shown(name)}> needs a name, a <parent> and a <child>")
            j = UrdfJoint(name, kind, parent.get("link", ""), child.get("link", ""), e)
            for end in (j.parent, j.child):
                if end not in links:
                    raise ConfigError(f"{path}: <joint {name}> names link {shown(end)}, which the URDF lacks")
            if j.child in parent_joint:
                raise ConfigError(
                    f"{path}: link {j.child} is the child of two joints ({parent_joint[j.child]}, {name})"
                )
            joints[name], parent_joint[j.child] = j, name
        roots = [name for name in links if name not in parent_joint]
        if len(roots) != 1:
            raise ConfigError(f"{path}: the URDF's links must form one tree; its roots are {shown(roots)}")
        reached = set(roots)
        for link in links:  # every link must reach the root (a cycle of joints would not)
            seen = []
            while link not in reached:
                if link in seen:
                    raise ConfigError(f"{path}: the joints of links {', '.join(seen)} form a cycle")
                seen.append(link)
                link = joints[parent_joint[link]].parent
            reached.update(seen)
        return cls(root.get("name", ""), links, joints, parent_joint, _mimics(joints, path))

    @property
    def root(self) -> str:
        """The root link."""
        return next(name for name in self.links if name not in self.parent_joint)

    def path(self, base: str, tip: str) -> list[str] | None:
        """The joints from link ``base`` down to link ``tip``, in order (None if tip is not below base)."""
        out, link = [], tip
        while link != base:
            if link not in self.parent_joint:
                return None
            j = self.parent_joint[link]
            out.append(j)
            link = self.joints[j].parent
        return out[::-1]

    def below(self, link: str) -> list[str]:
        """The joints in the subtree under a link."""
        out, todo = [], [link]
        while todo:
            here = todo.pop()
            for j in self.joints.values():
                if j.parent == here:
                    out.append(j.name)
                    todo.append(j.child)
        return out

    def children(self, link: str) -> list[str]:
        """The joints whose parent is the link."""
        return [j.name for j in self.joints.values() if j.parent == link]


def _mimics(joints: dict, path: pathlib.Path) -> dict:
    """The URDF's mimic joints: follower -> (driver, multiplier, offset)."""
    out = {}
    for j in joints.values():
        m = j.element.find("mimic")
        if m is not None:
            try:
                out[j.name] = (m.get("joint", ""), float(m.get("multiplier", 1)), float(m.get("offset", 0)))
            except ValueError:
                raise ConfigError(f"{path}: <joint {j.name}> <mimic>: multiplier and offset must be numbers") from None
    return out


@dataclasses.dataclass
class Group:
    """An SRDF group: its chains (base, tip), links, joints (passive ones too) and subgroups."""

    name: str
    chains: list
    links: list
    joints: list
    passive: list
    subgroups: list


@dataclasses.dataclass
class Srdf:
    """What an SRDF says (see the module docstring)."""

    path: str
    groups: dict
    # end effector name -> (parent_link, group, parent_group)
    end_effectors: dict
    # (group, state name) -> {joint: [values]}
    states: dict
    # virtual joint name -> (type, child link)
    virtual_joints: dict
    disabled: list
    # Joints groups and states name that the URDF lacks (left out, and said: MoveIt configs
    # often outlive a renamed joint); a link the URDF lacks is an error.
    missing_joints: list = dataclasses.field(default_factory=list)

    def group_joints(self, name: str, tree: UrdfTree) -> list[str]:
        """Every joint of a group and its subgroups, chains expanded (path order), without repeats."""
        g, out = self.groups[name], []
        for base, tip in g.chains:
            out += tree.path(base, tip) or []
        out += [j for j in g.joints + g.passive if j in tree.joints]
        out += [tree.parent_joint[link] for link in g.links if link in tree.parent_joint]
        for sub in g.subgroups:
            out += self.group_joints(sub, tree)
        return list(dict.fromkeys(out))


def read_srdf(path: pathlib.Path, tree: UrdfTree) -> Srdf:
    """Reads an SRDF, checking every link, joint and group it names against the URDF's tree.

    Raises:
        ConfigError: naming the SRDF and the element.
    """
    root = parse_xml(path, "robot")
    virtual = {}
    for e in root.findall("virtual_joint"):
        virtual[e.get("name", "")] = (e.get("type", ""), e.get("child_link", ""))

    def link(name, where):
        if name not in tree.links:
            raise ConfigError(f"{path}: {where} names link {shown(name)}, which the URDF lacks")
        return name

    missing = []

    def joint(name, where):
        if name not in tree.joints and name not in virtual:
            missing.append(f"{where} {name}")
        return name

    for name, (_, child) in virtual.items():
        link(child, f"<virtual_joint {name}>")
    groups = {}
    for e in root.findall("group"):
        name = e.get("name", "")
        where = f"<group {name}>"
        chains = []
        for c in e.findall("chain"):
            base, tip = link(c.get("base_link", ""), where), link(c.get("tip_link", ""), where)
            if tree.path(base, tip) is None:
                raise ConfigError(
                    f"{path}: {where}: its chain {base} -> {tip} is not a chain ({tip} is not below {base})"
                )
            chains.append((base, tip))
        groups[name] = Group(
            name,
            chains,
            [link(x.get("name", ""), where) for x in e.findall("link")],
            [joint(x.get("name", ""), where) for x in e.findall("joint")],
            [joint(x.get("name", ""), where) for x in e.findall("passive_joint")],
            [x.get("name", "") for x in e.findall("group")],
        )
    for g in groups.values():
        for sub in g.subgroups:
            if sub not in groups:
                raise ConfigError(f"{path}: <group {g.name}> names group {shown(sub)}, which the SRDF lacks")
    effectors = {}
    for e in root.findall("end_effector"):
        name = e.get("name", "")
        parent, group = link(e.get("parent_link", ""), f"<end_effector {name}>"), e.get("group", "")
        if group not in groups:
            raise ConfigError(f"{path}: <end_effector {name}> names group {shown(group)}, which the SRDF lacks")
        effectors[name] = (parent, group, e.get("parent_group", ""))
    states = {}
    for e in root.findall("group_state"):
        where = f"<group_state {e.get('name', '')}>"
        values = {}
        for x in e.findall("joint"):
            try:
                values[joint(x.get("name", ""), where)] = [float(v) for v in x.get("value", "").split()]
            except ValueError:
                raise ConfigError(f"{path}: {where}: joint {x.get('name')} has value {shown(x.get('value'))}") from None
        states[(e.get("group", ""), e.get("name", ""))] = values
    disabled = []
    for e in root.findall("disable_collisions"):
        a, b = e.get("link1", ""), e.get("link2", "")
        disabled.append((link(a, "<disable_collisions>"), link(b, "<disable_collisions>")))
    return Srdf(str(path), groups, effectors, states, virtual, disabled, missing)
