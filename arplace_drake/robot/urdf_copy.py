"""A URDF as it ships, made into a copy Drake reads: packages resolved, meshes converted, extras dropped.

:func:`arplace_drake.robot.importer.import_robot` uses this for the XML side of an import:

* ``package://NAME/...`` URLs are resolved (:class:`Packages`: ``--package NAME=DIR``, a
  ``package.xml`` naming NAME in a folder above the model, a folder above the model called NAME
  as ROS installs lay packages out (``share/NAME/...``), or a package in ``ROS_PACKAGE_PATH``);
* meshes are copied beside the copy, and those Drake cannot collide with (STL, DAE) are
  converted to OBJ with trimesh;
* elements Drake does not use (``transmission``, ``gazebo``, ``ros2_control``, ``mimic``, ...)
  are dropped and counted, for one summary line instead of a parser warning per element.
"""

from __future__ import annotations

import collections
import os
import pathlib
import shutil
import xml.etree.ElementTree as ET

from arplace_drake.errors import ConfigError, reason, shown
from arplace_drake.model_files import ModelFileError, ModelRoots, check_model_tree, package_name, resolve_reference

# Mesh formats Drake's proximity geometry reads (others are converted to OBJ).
DRAKE_MESHES = (".obj", ".gltf", ".glb", ".vtk")
CONVERTED = (".stl", ".dae", ".ply")
# Children of <robot>, <link> and <joint> that Drake's URDF parser uses; the rest is dropped.
ROBOT_KEEP = ("link", "joint", "material")
JOINT_KEEP = ("parent", "child", "origin", "axis", "limit", "dynamics")
DRAKE_NS = "http://drake.mit.edu"
# How deep below a ROS_PACKAGE_PATH folder a package.xml is looked for.
ROS_SEARCH_DEPTH = 3


class Packages:
    """Where each ``package://`` package a model names lies (see the module docstring).

    Args:
        model: the model file (its ancestors are searched).
        given: ``--package`` NAME -> folder, searched first.
    """

    def __init__(self, model: pathlib.Path, given: dict | None = None):
        self.model = model.resolve()
        self.found = {name: pathlib.Path(d).resolve() for name, d in (given or {}).items()}
        self.how = {name: "--package" for name in self.found}
        for name, d in self.found.items():
            if not d.is_dir():
                raise ConfigError(f"--package {name}={d}: no such folder")

    def folder(self, name: str, where: str) -> pathlib.Path:
        """The folder of a package (searched once, then remembered).

        Raises:
            ConfigError: naming where it was asked for and where it was looked for.
        """
        if name in self.found:
            return self.found[name]
        for d in self.model.parents:
            if package_name(d / "package.xml") == name:
                return self._keep(name, d, f"package.xml in {d}")
            if d.name == name:
                return self._keep(name, d, f"the folder above the model named {name}")
        for root in [pathlib.Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]:
            if (root / name).is_dir():
                return self._keep(name, (root / name).resolve(), "ROS_PACKAGE_PATH")
            for depth in range(1, ROS_SEARCH_DEPTH + 1):
                for xml in sorted(root.glob("/".join(["*"] * depth) + "/package.xml")):
                    if package_name(xml) == name:
                        return self._keep(name, xml.parent.resolve(), "ROS_PACKAGE_PATH")
        raise ConfigError(
            f"{where}: package {shown(name)} is not found (no package.xml naming it above {self.model}, "
            f"no folder of that name above it, none in ROS_PACKAGE_PATH); give --package {name}=DIR"
        )

    def _keep(self, name: str, folder: pathlib.Path, how: str) -> pathlib.Path:
        self.found[name], self.how[name] = folder.resolve(), how
        return self.found[name]


def strip_unused(root: ET.Element) -> collections.Counter:
    """Drops what Drake's URDF parser does not use (keeping ``drake:`` elements); returns the counts by tag."""
    dropped = collections.Counter()
    for child in list(root):
        tag = child.tag if isinstance(child.tag, str) else "comment"
        if tag in ROBOT_KEEP or tag.startswith("{" + DRAKE_NS):
            continue
        root.remove(child)
        if tag != "comment":
            dropped[tag] += 1
    for joint in root.findall("joint"):
        for child in list(joint):
            if child.tag not in JOINT_KEEP and not str(child.tag).startswith("{" + DRAKE_NS):
                joint.remove(child)
                dropped[f"joint {child.tag}"] += 1
    return dropped


def unique_materials(root: ET.Element) -> int:
    """Renames materials defined twice with different colours (Drake refuses them); returns how many."""
    defined, renamed = {}, 0
    for material in root.iter("material"):
        name = material.get("name", "")
        body = ET.tostring(material.find("color")) if material.find("color") is not None else None
        if not name or body is None:
            continue
        if name in defined and defined[name] != body:
            k = 2
            while f"{name}_{k}" in defined and defined[f"{name}_{k}"] != body:
                k += 1
            material.set("name", f"{name}_{k}")
            renamed += 1
            name = f"{name}_{k}"
        defined.setdefault(name, body)
    return renamed


def repair_colours(root: ET.Element) -> list[str]:
    """Makes each ``<color rgba>`` four numbers in [0, 1] (Drake refuses the file otherwise); returns what changed.

    A colour only paints a visual, so a malformed one (three numbers, five, out of range) is
    repaired rather than refused: its first three numbers (clipped to [0, 1]; grey when fewer)
    and an alpha of 1.
    """
    fixed = []
    for color in root.iter("color"):
        text = color.get("rgba")
        if text is None:
            continue
        try:
            values = [float(v) for v in text.split()]
        except ValueError:
            values = []
        if len(values) == 4 and all(0.0 <= v <= 1.0 for v in values):
            continue
        rgb = [min(max(v, 0.0), 1.0) for v in values[:3]] if len(values) >= 3 else [0.5, 0.5, 0.5]
        color.set("rgba", " ".join(f"{v:g}" for v in (*rgb, 1.0)))
        fixed.append(text)
    return fixed


def summary_of(dropped: collections.Counter) -> str:
    """One line for the dropped elements ("dropped 6 <transmission>, 1 <gazebo> ...")."""
    if not dropped:
        return "nothing dropped"
    return "dropped " + ", ".join(f"{n} <{tag}>" for tag, n in sorted(dropped.items())) + " (Drake does not use them)"


class MeshCopier:
    """Copies (and converts) the meshes a URDF names into ``out/meshes``, rewriting the references.

    Args:
        urdf: the URDF being copied (relative references are relative to it).
        packages: where packages lie.
        out: the robot folder being written.
        local: the folder under ``meshes/`` that relative references are copied to (a hand
            from another file gets its own, so that its meshes never overwrite the arm's).
    """

    def __init__(self, urdf: pathlib.Path, packages: Packages, out: pathlib.Path, local: str = "model"):
        self.urdf, self.packages, self.out, self.local = urdf.resolve(), packages, out, local
        self.done: dict = {}
        self.converted = 0
        self.copied = 0
        # OBJ meshes whose material library is not there (its mtllib reference is dropped).
        self.missing_materials = 0

    def rewrite(self, root: ET.Element, links=None) -> None:
        """Rewrites every ``<mesh filename>`` of the URDF (of these links; None: all) to its copy's path in ``out``."""
        for link in root.findall("link"):
            if links is not None and link.get("name") not in links:
                continue
            for role in ("visual", "collision"):
                for k, element in enumerate(link.findall(role)):
                    mesh = element.find("geometry/mesh")
                    if mesh is not None and mesh.get("filename"):
                        where = f"{self.urdf}: <link {link.get('name')}> <{role}> {k} <mesh filename>"
                        mesh.set("filename", self._copy(mesh.get("filename"), where))

    def _copy(self, ref: str, where: str) -> str:
        source, rel = self._source(ref, where)
        if source in self.done:
            return self.done[source]
        suffix = source.suffix.lower()
        target = self.out / "meshes" / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if suffix in CONVERTED:
            target = target.with_suffix(".obj")
            _convert(source, target, where)
            self.converted += 1
        elif suffix in DRAKE_MESHES:
            roots = ModelRoots(folders=[source.parent], packages={})
            try:
                files = check_model_tree(source, roots, where)
            except ModelFileError as e:
                raise ConfigError(str(e)) from None
            for f in files:  # the mesh and its material libraries and textures, beside it
                dest = target.parent / f.relative_to(source.parent)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, dest)
            if suffix == ".obj":
                self.missing_materials += _drop_missing_materials(source, target)
            self.copied += 1
        else:
            raise ConfigError(
                f"{where}: {shown(ref)}: mesh format {suffix or '(none)'} is not one Drake or trimesh reads"
            )
        self.done[source] = target.relative_to(self.out).as_posix()
        return self.done[source]

    def _source(self, ref: str, where: str) -> tuple[pathlib.Path, pathlib.Path]:
        """The mesh file a reference names (checked) and its path under ``meshes/``."""
        text = ref.strip()
        if text.startswith(("package://", "model://")):
            pkg = text.split("://", 1)[1].partition("/")[0]
            folder = self.packages.folder(pkg, where)
            roots = ModelRoots(folders=[folder], packages={pkg: folder})
            prefix = pathlib.Path(pkg)
            base = folder
        else:
            roots = ModelRoots(folders=[self.urdf.parent], packages={})
            prefix, base = pathlib.Path(self.local), self.urdf.parent
        try:
            path = resolve_reference(text, self.urdf, roots, where)
        except ModelFileError as e:
            raise ConfigError(str(e)) from None
        if not path.is_file():
            raise ConfigError(f"{where}: {shown(ref)}: no such file ({path})")
        return path, prefix / path.relative_to(base)


def _drop_missing_materials(source: pathlib.Path, target: pathlib.Path) -> int:
    """Drops the copy's ``mtllib`` names that do not exist beside the source (Meshcat warns on each view).

    Returns 1 when the copy changed, else 0.
    """
    lines = target.read_text(errors="replace").splitlines(keepends=True)
    out, changed = [], False
    for line in lines:
        if line.startswith("mtllib"):
            names = [n for n in line.split()[1:] if (source.parent / n).is_file()]
            changed |= len(names) != len(line.split()) - 1
            if not names:
                continue
            line = "mtllib " + " ".join(names) + "\n"
        out.append(line)
    if changed:
        target.write_text("".join(out))
    return int(changed)


def _convert(source: pathlib.Path, target: pathlib.Path, where: str) -> None:
    """Converts a mesh to OBJ with trimesh (its geometry; materials come from the URDF)."""
    import trimesh

    try:
        mesh = trimesh.load(source, force="mesh")
        if not len(mesh.vertices) or not len(mesh.faces):
            raise ValueError("it has no triangles")
        target.write_text(trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_texture=False))
    except Exception as e:
        raise ConfigError(f"{where}: {source.name} cannot be converted to OBJ: {reason(e)}") from None


def add_link(root: ET.Element, name: str, parent: str) -> None:
    """Adds a frame (an empty link on a fixed joint at the origin) to the URDF."""
    ET.SubElement(root, "link", name=name)
    joint = ET.SubElement(root, "joint", name=f"{name}_joint", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)
    ET.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")


def add_filters(root: ET.Element, pairs: list, prefix: str) -> None:
    """Adds a Drake collision filter group per pair of links (each group ignores itself)."""
    ET.register_namespace("drake", DRAKE_NS)
    for k, (a, b) in enumerate(pairs):
        name = f"{prefix}_{k}"
        group = ET.SubElement(root, f"{{{DRAKE_NS}}}collision_filter_group", name=name)
        ET.SubElement(group, f"{{{DRAKE_NS}}}member", link=a)
        ET.SubElement(group, f"{{{DRAKE_NS}}}member", link=b)
        ET.SubElement(group, f"{{{DRAKE_NS}}}ignored_collision_filter_group", name=name)
