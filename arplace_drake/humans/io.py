"""The human-data files: a motion-capture stream and object events, as CSV.

File format (CSV with a header row, comma separated, times in seconds, positions in metres
in the world frame):

``tracks.csv``: one row per person and frame, at a steady rate (25 Hz), sorted by time:
    ``time, person_id, x, y, heading, hand_x, hand_y, hand_z``
    (standing position of the body centre on the floor, heading in radians, and the
    grasping hand's position).
``events.csv``: one row per object event, sorted by time:
    ``time, object_id, event, x, y``
    (``event`` is ``picked_up`` or ``put_down``; (x, y) is the object's position).

:func:`load_tracks` and :func:`load_events` read real data in this format as well as the
simulator's; the pipeline cannot tell them apart.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import pathlib

import numpy as np

from arplace_drake.config import WORLD_HALF_SIZE
from arplace_drake.errors import ArplaceError, shown
from arplace_drake.files import FileError, atomic_write_text, check_regular_file
from arplace_drake.humans.simulation import DemonstrationConfig, Demonstrations, simulate

TRACK_COLUMNS = ("time", "person_id", "x", "y", "heading", "hand_x", "hand_y", "hand_z")
EVENT_COLUMNS = ("time", "object_id", "event", "x", "y")
# Columns that are positions in the world, metres: they lie within WORLD_HALF_SIZE of its origin.
POSITION_COLUMNS = ("x", "y", "hand_x", "hand_y", "hand_z")
EVENTS = ("picked_up", "put_down")
# The largest human-data file read, bytes (an hour at 25 Hz of 20 people is about 100 MB).
MAX_CSV_BYTES = 500_000_000
# Written beside a simulated pair: the SHA-256 of both files.
MANIFEST = "manifest.json"


class HumanDataError(ArplaceError, ValueError):
    """A human-data file that does not fit the format; the message names row and column."""


def _csv_text(header, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def write_demonstrations(demos: Demonstrations, folder) -> tuple[pathlib.Path, pathlib.Path]:
    """Writes folder/tracks.csv, folder/events.csv and folder/manifest.json; returns the CSV paths.

    Each file is written atomically, the manifest (the SHA-256 of both CSVs) last, so that a
    write killed part way leaves no pair that :func:`load_or_simulate` would trust.
    """
    folder = pathlib.Path(folder)
    tracks = _csv_text(
        TRACK_COLUMNS, ([f"{row[0]:.3f}", int(row[1])] + [f"{v:.4f}" for v in row[2:]] for row in demos.tracks)
    )
    events = _csv_text(
        EVENT_COLUMNS, ([f"{t:.3f}", oid, ev, f"{x:.4f}", f"{y:.4f}"] for t, oid, ev, x, y in demos.events)
    )
    tp, ep = folder / "tracks.csv", folder / "events.csv"
    (folder / MANIFEST).unlink(missing_ok=True)
    atomic_write_text(tp, tracks)
    atomic_write_text(ep, events)
    atomic_write_text(folder / MANIFEST, json.dumps(_digests(tp, ep), sort_keys=True))
    return tp, ep


def _digests(*paths) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in paths}


def _read_csv(path, columns, numeric):
    path = pathlib.Path(path)
    try:
        check_regular_file(path, "CSV file", MAX_CSV_BYTES)
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise HumanDataError(f"{path}: empty file, expected the header {','.join(columns)}")
            header = [h.strip() for h in header]
            missing = [c for c in columns if c not in header]
            if missing:
                raise HumanDataError(f"{path}: missing column(s) {', '.join(missing)} (header row: {shown(header)})")
            idx = [header.index(c) for c in columns]
            out = []
            r = 1
            for r, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) < len(header):
                    raise HumanDataError(f"{path}: row {r} has {len(row)} fields, the header {len(header)}")
                vals = []
                for c, i in zip(columns, idx):
                    v = row[i].strip()
                    if c in numeric:
                        try:
                            x = float(v)
                        except ValueError:
                            raise HumanDataError(f"{path}: row {r}, column {c}: {shown(v)} is not a number") from None
                        if not math.isfinite(x):
                            raise HumanDataError(f"{path}: row {r}, column {c}: {shown(v)} is not finite")
                        if c in POSITION_COLUMNS and abs(x) > WORLD_HALF_SIZE:
                            raise HumanDataError(
                                f"{path}: row {r}, column {c}: {shown(v)} m is more than "
                                f"{WORLD_HALF_SIZE:g} m from the world's origin"
                            )
                        vals.append(x)
                    else:
                        vals.append(v)
                if out and vals[0] < out[-1][0]:
                    raise HumanDataError(
                        f"{path}: row {r}, column time: {vals[0]} is earlier than the row "
                        f"before ({out[-1][0]}); timestamps must be sorted"
                    )
                out.append(vals)
    except FileError as e:
        raise HumanDataError(str(e)) from None
    except UnicodeDecodeError as e:
        raise HumanDataError(f"{path}: not UTF-8 text (byte {e.start}); save the file as UTF-8") from None
    except csv.Error as e:
        raise HumanDataError(f"{path}: row {r + 1}: not CSV ({e})") from None
    except OSError as e:
        raise HumanDataError(f"cannot read {path}: {e.strerror}") from None
    return out


def load_tracks(path) -> np.ndarray:
    """Reads tracks.csv into an (N, 8) array in TRACK_COLUMNS order.

    Each person's timestamps must increase (a person is in one place at a time).
    """
    rows = _read_csv(path, TRACK_COLUMNS, set(TRACK_COLUMNS))
    tracks = np.array(rows, float).reshape(-1, len(TRACK_COLUMNS))
    last: dict = {}
    for r, (t, person) in enumerate(tracks[:, :2], start=2):
        if person in last and t <= last[person]:
            raise HumanDataError(
                f"{path}: row {r}, column time: person {person:g} is at {t:g} s again; each "
                f"person's timestamps must increase"
            )
        last[person] = t
    return tracks


def load_events(path) -> list:
    """Reads events.csv into a list of (time, object_id, event, x, y)."""
    rows = _read_csv(path, EVENT_COLUMNS, {"time", "x", "y"})
    for r, row in enumerate(rows, start=2):
        if row[2] not in EVENTS:
            raise HumanDataError(f"{path}: row {r}, column event: {shown(row[2])} is not one of {EVENTS}")
    return [tuple(r) for r in rows]


def load_or_simulate(folder, config: DemonstrationConfig | None = None):
    """Tracks and events of a folder, simulated when it holds no trusted pair.

    Tracks and events from folder/tracks.csv and folder/events.csv, simulated there unless
    the folder holds a pair its manifest vouches for (a write that was killed is redone).
    """
    folder = pathlib.Path(folder)
    tp, ep = folder / "tracks.csv", folder / "events.csv"
    try:
        trusted = json.loads((folder / MANIFEST).read_text()) == _digests(tp, ep)
    except (OSError, ValueError):
        trusted = False
    if not trusted:
        write_demonstrations(simulate(config), folder)
    return load_tracks(tp), load_events(ep)
