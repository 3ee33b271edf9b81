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
import math
import pathlib

import numpy as np

from arplace_drake.errors import ArplaceError
from arplace_drake.humans.simulation import DemonstrationConfig, Demonstrations, simulate

TRACK_COLUMNS = ("time", "person_id", "x", "y", "heading", "hand_x", "hand_y", "hand_z")
EVENT_COLUMNS = ("time", "object_id", "event", "x", "y")
EVENTS = ("picked_up", "put_down")


class HumanDataError(ArplaceError, ValueError):
    """A human-data file that does not fit the format; the message names row and column."""


def write_demonstrations(demos: Demonstrations, folder) -> tuple[pathlib.Path, pathlib.Path]:
    """Writes folder/tracks.csv and folder/events.csv; returns their paths."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tp, ep = folder / "tracks.csv", folder / "events.csv"
    with open(tp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRACK_COLUMNS)
        for row in demos.tracks:
            w.writerow([f"{row[0]:.3f}", int(row[1])] + [f"{v:.4f}" for v in row[2:]])
    with open(ep, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(EVENT_COLUMNS)
        for t, oid, ev, x, y in demos.events:
            w.writerow([f"{t:.3f}", oid, ev, f"{x:.4f}", f"{y:.4f}"])
    return tp, ep



def _read_csv(path, columns, numeric):
    path = pathlib.Path(path)
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise HumanDataError(f"{path}: empty file, expected the header {','.join(columns)}")
            header = [h.strip() for h in header]
            missing = [c for c in columns if c not in header]
            if missing:
                raise HumanDataError(f"{path}: missing column(s) {', '.join(missing)} (header row: {header})")
            idx = [header.index(c) for c in columns]
            out = []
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
                            raise HumanDataError(f"{path}: row {r}, column {c}: {v!r} is not a number") from None
                        if not math.isfinite(x):
                            raise HumanDataError(f"{path}: row {r}, column {c}: {v!r} is not finite")
                        vals.append(x)
                    else:
                        vals.append(v)
                if out and vals[0] < out[-1][0]:
                    raise HumanDataError(f"{path}: row {r}, column time: {vals[0]} is earlier than the row "
                                         f"before ({out[-1][0]}); timestamps must be sorted")
                out.append(vals)
    except OSError as e:
        raise HumanDataError(f"cannot read {path}: {e.strerror}") from None
    return out


def load_tracks(path) -> np.ndarray:
    """Reads tracks.csv into an (N, 8) array in TRACK_COLUMNS order."""
    rows = _read_csv(path, TRACK_COLUMNS, set(TRACK_COLUMNS))
    return np.array(rows, float).reshape(-1, len(TRACK_COLUMNS))


def load_events(path) -> list:
    """Reads events.csv into a list of (time, object_id, event, x, y)."""
    rows = _read_csv(path, EVENT_COLUMNS, {"time", "x", "y"})
    for r, row in enumerate(rows, start=2):
        if row[2] not in EVENTS:
            raise HumanDataError(f"{path}: row {r}, column event: {row[2]!r} is not one of {EVENTS}")
    return [tuple(r) for r in rows]


def load_or_simulate(folder, config: DemonstrationConfig | None = None):
    """Tracks and events from folder/tracks.csv and folder/events.csv (simulated there when missing)."""
    folder = pathlib.Path(folder)
    tp, ep = folder / "tracks.csv", folder / "events.csv"
    if not (tp.exists() and ep.exists()):
        write_demonstrations(simulate(config), folder)
    return load_tracks(tp), load_events(ep)
