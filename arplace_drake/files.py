"""Reading and writing files safely.

* :func:`atomic_write`: a reader sees the old file or the new one, never half of one; every
  artefact the project writes goes through it.
* :func:`read_text`: a user's text file (YAML, JSON lines), refused with one line naming the
  file when it is not a regular file, too large, or not UTF-8.
* :func:`read_npz`: the arrays of an ``.npz`` file whose members are size-checked before
  anything is decompressed (a small file cannot inflate to gigabytes).
* :func:`sqlite_uri`: the ``file:`` URI of a path, quoted, so that ``?``, ``#`` and ``%``
  in a file name stay part of the name.
"""

from __future__ import annotations

import io
import os
import pathlib
import stat
import urllib.parse
import zipfile

import numpy as np

from arplace_drake.errors import ArplaceError


class FileError(ArplaceError, OSError):
    """A file that cannot be read or written; the message names it."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_temporaries(path: pathlib.Path) -> None:
    """Deletes ``.<name>.tmp<pid>`` files left by writers that were killed."""
    for tmp in path.parent.glob(f".{path.name}.tmp*"):
        pid = tmp.name.rpartition(".tmp")[2]
        if pid.isdigit() and not _pid_alive(int(pid)):
            tmp.unlink(missing_ok=True)


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Writes data to path through a temporary file in the same folder, synced, then renamed.

    Temporary files of earlier writers of the same path that were killed are removed.

    Raises:
        FileError: the path is a folder, or the file cannot be written (disk full, no
            permission); the old file, if any, is left as it was.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise FileError(f"{path} is a folder; give a file name")
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _remove_stale_temporaries(path)
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        raise FileError(f"cannot write {path}: {e.strerror or e}") from None
    finally:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass  # no temporary was made (its folder is missing or not one): the error above stands


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """:func:`atomic_write` of UTF-8 text."""
    atomic_write(path, text.encode("utf-8"))


def check_regular_file(path: str | os.PathLike, what: str, max_bytes: int) -> pathlib.Path:
    """The path, if it is an existing regular file of at most max_bytes (not a FIFO or device).

    Raises:
        FileError: naming the file and the problem.
    """
    path = pathlib.Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise FileError(f"no {what} at {path}") from None
    except OSError as e:
        raise FileError(f"cannot read {what} {path}: {e.strerror or e}") from None
    if stat.S_ISDIR(st.st_mode):
        raise FileError(f"{path} is a folder, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise FileError(f"{path} is not a regular file (a pipe or device?); a {what} must be a file")
    if st.st_size > max_bytes:
        raise FileError(f"{path} is {st.st_size / 1e6:.1f} MB; a {what} is at most {max_bytes / 1e6:.0f} MB")
    return path


def read_text(path: str | os.PathLike, what: str, *, max_bytes: int = 10_000_000) -> str:
    """The UTF-8 text of a user's file (a byte-order mark is dropped).

    Raises:
        FileError: not a regular file, larger than max_bytes, unreadable or not UTF-8.
    """
    path = check_regular_file(path, what, max_bytes)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise FileError(f"cannot read {what} {path}: {e.strerror or e}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise FileError(
            f"{path} is not UTF-8 text (byte {e.start}: {data[e.start : e.start + 1]!r}); save the {what} as UTF-8"
        ) from None


def read_npz(path: str | os.PathLike, what: str, limits: dict, *, max_file_bytes: int = 1_000_000_000) -> dict:
    """The named arrays of an ``.npz`` file, each member's size checked before it is inflated.

    Args:
        path: the file.
        what: what it is, for messages ("capability map").
        limits: member name (without ``.npy``) -> largest uncompressed size in bytes; every
            named member must be present.
        max_file_bytes: the largest file accepted.

    Raises:
        FileError: the file is missing or not a regular file.
        ValueError: a member is missing, too large, or not readable (the caller names the file).
    """
    path = check_regular_file(path, what, max_file_bytes)
    with zipfile.ZipFile(path) as z:
        infos = {i.filename.removesuffix(".npy"): i for i in z.infolist()}
        out = {}
        for name, limit in limits.items():
            info = infos.get(name)
            if info is None:
                raise ValueError(f"no member {name!r}")
            if info.file_size > limit:
                raise ValueError(
                    f"member {name!r} inflates to {info.file_size} bytes, more than the {limit} a {what} can hold"
                )
            with z.open(info) as f:
                raw = f.read(limit + 1)
            if len(raw) > limit:
                raise ValueError(f"member {name!r} inflates to more than {limit} bytes")
            out[name] = np.load(io.BytesIO(raw), allow_pickle=False)
    return out


def check_output_file(path: str | os.PathLike, what: str) -> pathlib.Path:
    """Refuses, before any work, an output file that could not be written at the end of it.

    The path must not be a folder, and its nearest existing folder must be a writable folder
    (a missing folder below it is created when the file is written).

    Raises:
        FileError: naming what the file is and why it cannot be written.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise FileError(f"{what} {path} is a folder; give a file name")
    check_writable_folder(path.parent, f"{what} {path}")
    return path


def check_writable_folder(folder: str | os.PathLike, what: str) -> pathlib.Path:
    """Refuses a folder that is not, and cannot be made, a writable folder (its nearest existing part decides).

    Raises:
        FileError: ``cannot write <what>: ...`` naming the part that is not a folder or not writable.
    """
    folder = pathlib.Path(folder)
    existing = next((d for d in (folder, *folder.parents) if d.exists()), pathlib.Path("."))
    if not existing.is_dir():
        raise FileError(f"cannot write {what}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise FileError(f"cannot write {what}: the folder {existing} is not writable")
    return folder


def child_path(folder: str | os.PathLike, name: str) -> pathlib.Path:
    """``folder / name`` for a file name built from names (a robot's, an arm's), checked to stay in folder.

    Raises:
        FileError: the name holds a separator, is ``.``/``..``, or otherwise leaves the folder.
    """
    folder = pathlib.Path(folder)
    path = folder / name
    if (
        not name
        or name in (".", "..")
        or "/" in name
        or "\\" in name
        or "\0" in name
        or path.resolve().parent != folder.resolve()
    ):
        raise FileError(f"{name[:60]!r} is not a file name in {folder}: output names may not leave their folder")
    return path


def sqlite_uri(path: str | os.PathLike, mode: str) -> str:
    """The quoted ``file:`` URI of a path for ``sqlite3.connect(..., uri=True)``."""
    absolute = pathlib.Path(path).absolute()
    return "file:" + urllib.parse.quote(str(absolute)) + f"?mode={mode}"
