"""Which files a robot's model may make the program read: one confinement rule, checked before Drake reads.

A robot description, its model files, the meshes those name, and the files the meshes name in
turn (an OBJ's material libraries, a material's textures, a glTF's buffers and images) may all
come from someone else. Drake reads whatever they name and Meshcat pages embed it, so a URDF
whose visual is a glTF with a buffer ``/etc/passwd`` would copy that file into a
"self-contained" HTML page. :func:`check_model_tree` walks every file a model names and refuses,
in one line naming the file, the element and the path, any that:

* lies outside the allowed folders (:class:`ModelRoots`: the description's folder, its declared
  packages, the project's model package and the folders of ``ARPLACE_MODEL_PATH``), including a
  ``package://`` URL that leaves its package with ``..``;
* is not a regular file (a FIFO would block the parser for ever) or is larger than its bound;
* uses a URL scheme other than ``package://``, ``model://`` or ``file://``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import re
import struct
import urllib.parse
import xml.etree.ElementTree as ET

from arplace_drake.errors import ArplaceError, shown
from arplace_drake.files import FileError, check_regular_file
from arplace_drake.packages import models_dir

# The largest model file (URDF, SDF) and mesh or texture file read, bytes.
MAX_MODEL_FILE_BYTES = 20_000_000
MAX_MESH_FILE_BYTES = 200_000_000
# At most this many files in one model's tree (a model naming itself a million times stops here).
MAX_MODEL_TREE_FILES = 10_000


class ModelFileError(ArplaceError, ValueError):
    """A model names a file the program will not read; the message names the file, element and path."""


class ModelParseError(ModelFileError):
    """A model file that is not XML (it does not parse)."""


def package_name(xml: pathlib.Path) -> str:
    """The <name> a package.xml gives its package ('' when the file is missing or is not one)."""
    try:
        check_regular_file(xml, "package.xml", MAX_MODEL_FILE_BYTES)
        name = ET.parse(xml).getroot().findtext("name")
    except (FileError, ET.ParseError, OSError):
        return ""
    return (name or "").strip()


def model_path_dirs() -> list[pathlib.Path]:
    """The folders of ``ARPLACE_MODEL_PATH`` (``os.pathsep``-separated), resolved."""
    return [pathlib.Path(d).resolve() for d in os.environ.get("ARPLACE_MODEL_PATH", "").split(os.pathsep) if d]


# The folders of the robot descriptions this process (or the one that started it) loaded by the
# user's own choice; set by trust_folder, inherited by worker processes.
ROBOT_DIRS_VARIABLE = "ARPLACE_ROBOT_DIRS"


def trusted_dirs() -> list[pathlib.Path]:
    """Where a path read from someone else's file (a map's metadata, a trial spec) may point.

    The project's model package, the working folder, the folders of ``ARPLACE_MODEL_PATH``, and
    those of the robot descriptions the user loaded (:func:`trust_folder`).
    """
    loaded = [pathlib.Path(d) for d in os.environ.get(ROBOT_DIRS_VARIABLE, "").split(os.pathsep) if d]
    return [models_dir().resolve(), pathlib.Path.cwd().resolve(), *model_path_dirs(), *loaded]


def trust_folder(folder: str | os.PathLike) -> None:
    """Records a robot description's folder the user named themselves (``ARPLACE_ROBOT_DIRS``).

    Worker processes started afterwards inherit it, so that trial specs naming a description in
    that folder are accepted there too. It does not widen what any robot's model files may read
    (:class:`ModelRoots`).
    """
    folder = pathlib.Path(folder).resolve()
    if not any(folder.is_relative_to(d) for d in trusted_dirs()):
        dirs = [d for d in os.environ.get(ROBOT_DIRS_VARIABLE, "").split(os.pathsep) if d]
        os.environ[ROBOT_DIRS_VARIABLE] = os.pathsep.join([*dirs, str(folder)])


def remember_file(variable: str, path: str | os.PathLike) -> None:
    """Lists a file (a robot description, a task) in an os.pathsep-separated environment variable.

    Worker processes started afterwards inherit it, so that they find what a spec names.
    """
    known = listed_files(variable)
    if str(path) not in known:
        os.environ[variable] = os.pathsep.join([*known, str(path)])


def listed_files(variable: str) -> list[str]:
    """The files an environment variable of :func:`remember_file` lists."""
    return [p for p in os.environ.get(variable, "").split(os.pathsep) if p]


def load_listed(name: str, known: dict, variable: str, load):
    """What ``known`` holds for a spec name (None if nothing), after loading each file ``variable`` lists if needed.

    ``load`` (a path) loads a file and adds it to ``known``: how worker processes find the robot
    or task a trial spec names by ``NAME@HASH``.
    """
    if name not in known:
        for path in listed_files(variable):
            if pathlib.Path(path).is_file():
                load(str(pathlib.Path(path).resolve()))
    return known.get(name)


def check_trusted_path(text: str, what: str) -> pathlib.Path:
    """A path read from someone else's file, resolved, if it lies in :func:`trusted_dirs`.

    Raises:
        ModelFileError: naming what it is and the path, before the file is read.
    """
    path = pathlib.Path(text)
    if not path.is_absolute():
        raise ModelFileError(
            f"{what} {shown(text)} is a relative path; it must be absolute (each process would "
            f"resolve it against its own folder)"
        )
    path = path.resolve()
    if not any(path.is_relative_to(d) for d in trusted_dirs()):
        raise ModelFileError(
            f"{what} {shown(text)} is outside the folders it may name (the model package, the "
            f"working folder, ARPLACE_MODEL_PATH); add its folder to ARPLACE_MODEL_PATH to use it"
        )
    return path


@dataclasses.dataclass
class ModelRoots:
    """Where a model's files may lie: folders, and packages by name (each a folder)."""

    folders: list
    packages: dict

    @classmethod
    def for_description(cls, folder: str | os.PathLike | None, packages: dict | None = None) -> "ModelRoots":
        """The roots of a robot description: its folder, its packages, the model package, ARPLACE_MODEL_PATH."""
        pkgs = {"arplace": models_dir().resolve()}
        for name, d in (packages or {}).items():
            pkgs[name] = (pathlib.Path(folder or ".") / d).resolve()
        own = [pathlib.Path(folder).resolve()] if folder else []
        return cls(folders=[*own, *pkgs.values(), *model_path_dirs()], packages=pkgs)

    def allows(self, path: pathlib.Path) -> bool:
        """Does the (resolved) path lie in one of the folders?"""
        return any(path.is_relative_to(d) for d in self.folders)

    def describe(self) -> str:
        """The allowed places, for messages."""
        return (
            "the description's folder, its packages ("
            + ", ".join(sorted(self.packages))
            + "), or a folder of ARPLACE_MODEL_PATH"
        )


def resolve_reference(ref: str, base: pathlib.Path, roots: ModelRoots, where: str) -> pathlib.Path:
    """The file a reference in a model names (a URL or a path relative to ``base``'s folder), checked.

    Raises:
        ModelFileError: an unknown scheme or package, a path out of its package or of the roots,
            not a regular file, or too large.
    """
    text = ref.strip()
    if "://" in text:
        scheme, rest = text.split("://", 1)
        if scheme in ("package", "model"):
            pkg, _, rel = rest.partition("/")
            if pkg not in roots.packages:
                raise ModelFileError(
                    f"{where}: {shown(text)} names package {shown(pkg)}, which is not known (the "
                    f"known: {', '.join(sorted(roots.packages))}; declare it under packages:)"
                )
            root = roots.packages[pkg]
            path = (root / urllib.parse.unquote(rel)).resolve()
            if not path.is_relative_to(root):
                raise ModelFileError(f"{where}: {shown(text)} leaves its package {pkg}")
        elif scheme == "file":
            path = pathlib.Path(urllib.parse.unquote(urllib.parse.urlparse(text).path)).resolve()
        else:
            raise ModelFileError(
                f"{where}: {shown(text)}: only package://, model:// and file:// URLs and paths are read"
            )
    else:
        path = (base.parent / text).resolve()
    if not roots.allows(path):
        raise ModelFileError(
            f"{where}: {shown(text)} resolves to {shown(str(path))}, outside the folders a model "
            f"may read ({roots.describe()})"
        )
    return path


def check_model_tree(path: pathlib.Path, roots: ModelRoots, where: str) -> list[pathlib.Path]:
    """Checks a model file and every file it names, recursively; returns them all.

    Args:
        path: the model file (URDF or SDF), resolved.
        roots: where its files may lie.
        where: the description field that named it, for messages ("robot.yaml: models[1]").

    Raises:
        ModelFileError: a file out of the roots, not regular, too large, or a model that is
            not XML; the message names the file and the element.
    """
    if not roots.allows(path):
        raise ModelFileError(
            f"{where}: {shown(str(path))} is outside the folders a model may read ({roots.describe()})"
        )
    seen: dict = {}
    todo = [(path, where)]
    while todo:
        p, here = todo.pop()
        if p in seen:
            continue
        if len(seen) >= MAX_MODEL_TREE_FILES:
            raise ModelFileError(f"{where}: the model names more than {MAX_MODEL_TREE_FILES} files")
        if p != path and not p.exists():
            # A file a model names that is missing inside the allowed folders (third-party OBJs name
            # absent material libraries): nothing to read, so nothing to refuse; Drake decides.
            continue
        suffix = p.suffix.lower()
        limit = MAX_MODEL_FILE_BYTES if suffix in (".urdf", ".sdf", ".xml", ".mtl", ".gltf") else MAX_MESH_FILE_BYTES
        try:
            check_regular_file(p, "model file", limit)
        except FileError as e:
            raise ModelFileError(f"{here}: {e}") from None
        seen[p] = here
        for ref, element in _references(p, here):
            # Messages name the chain: the description's field, then each file and element on the way.
            there = f"{here}: {p.name} {element}"
            todo.append((resolve_reference(ref, p, roots, there), there))
    return list(seen)


def _references(path: pathlib.Path, where: str):
    """(reference, element) pairs of the files a model, mesh or material file names."""
    suffix = path.suffix.lower()
    if suffix in (".urdf", ".sdf", ".xml"):
        yield from _xml_references(path, where)
    elif suffix == ".obj":
        for line in _lines(path):
            if line.startswith("mtllib"):
                for name in line.split()[1:]:
                    yield name, "mtllib"
    elif suffix == ".mtl":
        for line in _lines(path):
            words = line.split()
            if words and (
                words[0].lower().startswith("map_") or words[0].lower() in ("bump", "disp", "decal", "refl", "norm")
            ):
                if len(words) > 1:
                    yield words[-1], words[0]
    elif suffix in (".gltf", ".glb"):
        doc = _gltf_json(path, where)
        for kind in ("buffers", "images"):
            items = doc.get(kind, []) if isinstance(doc, dict) else []
            for k, item in enumerate(items if isinstance(items, list) else []):
                uri = item.get("uri") if isinstance(item, dict) else None
                if isinstance(uri, str) and not uri.startswith("data:"):
                    yield urllib.parse.unquote(uri), f"{kind}[{k}].uri"


def _xml_root(path: pathlib.Path, where: str):
    """The root element of an XML model.

    Prefixes it uses undeclared (``drake:`` in an SDF, as Drake's parser takes them) are declared
    for the parse.
    """
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        error = e
    if "unbound prefix" in str(error):
        text = path.read_text(encoding="utf-8", errors="replace")
        used = set(re.findall(r"</?([A-Za-z_][\w.-]*):", text)) | set(
            re.findall(r"\s([A-Za-z_][\w.-]*):[\w.-]+\s*=", text)
        )
        declared = set(re.findall(r"xmlns:([A-Za-z_][\w.-]*)\s*=", text))
        missing = sorted(used - declared - {"xml", "xmlns"})
        start = re.search(r"<([A-Za-z_][\w.:-]*)", text)
        if missing and start:
            ns = "".join(f' xmlns:{p}="urn:undeclared:{p}"' for p in missing)
            try:
                return ET.fromstring(text[: start.end()] + ns + text[start.end() :])
            except ET.ParseError as e:
                error = e
    raise ModelParseError(f"{where}: {path.name} does not parse (not XML: {error})") from None


def _xml_references(path: pathlib.Path, where: str):
    root = _xml_root(path, where)
    for element in root.iter():
        tag = element.tag.rsplit("}", 1)[-1] if isinstance(element.tag, str) else ""
        for attribute in ("filename", "file"):
            if attribute in element.attrib:
                yield element.attrib[attribute], f"<{tag} {attribute}>"
        if tag == "uri" and element.text and element.text.strip():
            yield element.text.strip(), "<uri>"


def _lines(path: pathlib.Path):
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            yield line.strip()


def _gltf_json(path: pathlib.Path, where: str):
    data = path.read_bytes()
    if path.suffix.lower() == ".glb":
        if len(data) < 20 or data[:4] != b"glTF":
            raise ModelFileError(f"{where}: {path.name} is not a binary glTF file")
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:  # "JSON"
            raise ModelFileError(f"{where}: {path.name}: its first chunk is not JSON")
        data = data[20 : 20 + length]
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ModelFileError(f"{where}: {path.name} is not a glTF file (not JSON)") from None
