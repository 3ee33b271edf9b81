"""Human demonstrations (§IV): a motion-capture stream, places learnt from it, a place model.

The paper tracked people with a markerless full-body tracker and logged objects with RFID
tags. Here a simulator writes the same kind of data, and :func:`load_tracks` /
:func:`load_events` read real data in that format; the pipeline cannot tell them apart.

File format (CSV with a header row, comma separated, times in seconds, positions in metres
in the world frame):

``tracks.csv``: one row per person and frame, at a steady rate (25 Hz), sorted by time:
    ``time, person_id, x, y, heading, hand_x, hand_y, hand_z``
    (standing position of the body centre on the floor, heading in radians, and the
    grasping hand's position).
``events.csv``: one row per object event, sorted by time:
    ``time, object_id, event, x, y``
    (``event`` is ``picked_up`` or ``put_down``; (x, y) is the object's position).

The pipeline: find stationary segments per person; cluster their positions by Euclidean
distance into places (scikit-learn, agglomerative with a distance threshold); attribute each
object event to the stationary person whose hand is nearest the object; learn, from the
events, which places serve which action at which object position. The place model answers
"where do people stand to pick up a cup at (x, y)" (standing positions relative to the cup
and their convex hull) and "what is the most probable action of a person standing here".
"""

from __future__ import annotations

import csv
import dataclasses
import math
import pathlib

import numpy as np

from arplace_drake.config import TABLE_HEIGHT, TABLE_SIZE, training_tasks
from arplace_drake.errors import ArplaceError

TRACK_COLUMNS = ("time", "person_id", "x", "y", "heading", "hand_x", "hand_y", "hand_z")
EVENT_COLUMNS = ("time", "object_id", "event", "x", "y")
EVENTS = ("picked_up", "put_down")


class HumanDataError(ArplaceError, ValueError):
    """A human-data file that does not fit the format; the message names row and column."""


# --------------------------------------------------------------------------------------
# Anthropometry and the human reach model.

# Stature, metres: mean and standard deviation for adult men and women (Pheasant &
# Haslegrave, "Bodyspace", 3rd ed., 2006, Table 10.1, British adults 19-65).
STATURE = {"m": (1.740, 0.070), "f": (1.610, 0.062)}
# Body proportions as shares of stature (Bodyspace, same table; Drillis & Contini 1966):
SHOULDER_HEIGHT = 0.818        # acromion height, standing
FORWARD_GRIP_REACH = 0.440     # shoulder to the centre of the gripping hand, arm straight forward
SHOULDER_HALF_WIDTH = 0.13     # half the bi-acromial breadth, share of stature (about 0.22 m)
# Comfortable reach: people grasp with the arm at most this share of its full extension.
COMFORT = 0.85
# Distance people keep between their body centre and the table edge, metres.
BODY_CLEARANCE = (0.22, 0.04)


@dataclasses.dataclass
class Person:
    sex: str
    stature: float

    @property
    def shoulder_height(self) -> float:
        return SHOULDER_HEIGHT * self.stature

    @property
    def reach(self) -> float:
        return FORWARD_GRIP_REACH * self.stature

    @property
    def shoulder_offset(self) -> float:
        """The right shoulder's distance from the body centre, metres."""
        return SHOULDER_HALF_WIDTH * self.stature


def comfortable(person: Person, stand_xy, heading: float, cup_xyz) -> bool:
    """Is the cup within comfortable reach of the person's right shoulder?"""
    right = np.array([math.sin(heading), -math.cos(heading)])
    shoulder = np.append(np.asarray(stand_xy) + person.shoulder_offset * right, person.shoulder_height)
    return bool(np.linalg.norm(np.asarray(cup_xyz) - shoulder) <= COMFORT * person.reach)


def standing_place(person: Person, cup_xy, table_edge_y: float, rng: np.random.Generator):
    """Where a person stands to grasp a cup on a table whose robot-side edge is at y.

    People face the table (heading +y) at their usual clearance from the edge, and step
    sideways so that the cup lies near the line of their right shoulder; those for whom
    the cup is then not comfortably reachable step closer, down to touching the edge.
    """
    heading = math.pi / 2 + rng.normal(0.0, 0.08)
    cup = np.array([cup_xy[0], cup_xy[1], TABLE_HEIGHT + 0.05])
    clearance = max(rng.normal(*BODY_CLEARANCE), 0.14)
    x = cup_xy[0] - person.shoulder_offset + rng.normal(0.0, 0.05)
    for c in np.linspace(clearance, 0.12, 6):
        stand = np.array([x, table_edge_y - c])
        if comfortable(person, stand, heading, cup):
            break
    return stand, heading


# --------------------------------------------------------------------------------------
# The simulator.


@dataclasses.dataclass
class DemoConfig:
    """What the demonstration simulator records."""

    # Cup positions in the world (x, y) where people pick up or put down cups (the 12
    # training tasks on the default table, whose top frame is the world's).
    cup_positions: list = dataclasses.field(default_factory=training_tasks)
    # Demonstrations per cup position.
    demos_per_position: int = 8
    # Share of demonstrations that put a cup down rather than pick it up.
    put_down_share: float = 0.3
    # Distractors: people who stop at the counter (no object event), and who pass by.
    counter_visits: int = 6
    passers_by: int = 6
    # Where the counter is, and the door people come from (x, y), metres.
    counter: list = dataclasses.field(default_factory=lambda: [-2.0, 1.2])
    door: list = dataclasses.field(default_factory=lambda: [2.5, -2.5])
    # The table's robot-side edge (y in the world).
    table_edge_y: float = -TABLE_SIZE[1] / 2
    # Tracker rate (Hz), position noise (m) and heading noise (rad).
    rate: float = 25.0
    position_noise: float = 0.015
    heading_noise: float = 0.05
    random_seed: int = 0


@dataclasses.dataclass
class Demonstrations:
    """A simulated stream and its ground truth."""

    tracks: np.ndarray               # (N, 8) in TRACK_COLUMNS order
    events: list                     # (time, object_id, event, x, y)
    # Ground truth: per event, the person and the true standing position.
    truth: list

    def write(self, folder) -> tuple[pathlib.Path, pathlib.Path]:
        folder = pathlib.Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        tp, ep = folder / "tracks.csv", folder / "events.csv"
        with open(tp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(TRACK_COLUMNS)
            for row in self.tracks:
                w.writerow([f"{row[0]:.3f}", int(row[1])] + [f"{v:.4f}" for v in row[2:]])
        with open(ep, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(EVENT_COLUMNS)
            for t, oid, ev, x, y in self.events:
                w.writerow([f"{t:.3f}", oid, ev, f"{x:.4f}", f"{y:.4f}"])
        return tp, ep


def simulate(config: DemoConfig | None = None) -> Demonstrations:
    """Simulates people walking in, grasping cups at the table, and distractors.

    Visits do not overlap in time; each is: walk from the door to the standing place at
    about 1.2 m/s, stand 2.5-4 s while the right hand reaches for the cup and back (the
    event at the moment of contact), walk back to the door.
    """
    config = config or DemoConfig()
    rng = np.random.default_rng(config.random_seed)
    dt = 1.0 / config.rate
    rows, events, truth = [], [], []
    t = 0.0
    visits = [("demo", tuple(c)) for c in config.cup_positions for _ in range(config.demos_per_position)]
    visits += [("counter", None)] * config.counter_visits + [("pass", None)] * config.passers_by
    order = rng.permutation(len(visits))
    door = np.asarray(config.door, float)
    for pid, k in enumerate(order):
        kind, cup = visits[k]
        sex = "m" if rng.random() < 0.5 else "f"
        person = Person(sex, rng.normal(*STATURE[sex]))
        if kind == "demo":
            stand, heading = standing_place(person, cup, config.table_edge_y, rng)
        elif kind == "counter":
            stand, heading = np.asarray(config.counter, float) + rng.normal(0, 0.1, 2), math.pi
        else:
            stand, heading = np.array([-3.0, rng.uniform(-2.0, 0.5)]), math.pi
        speed = rng.uniform(1.0, 1.4)
        stay = rng.uniform(2.5, 4.0) if kind != "pass" else 0.0
        # The walk in (straight, via a point in front of the table), the stay, the walk out.
        via = np.array([stand[0], min(stand[1], config.table_edge_y - 0.8)]) if kind == "demo" else stand
        legs = [(door, via), (via, stand)]
        path = []
        for a, b in legs:
            n = max(int(np.linalg.norm(b - a) / speed / dt), 1)
            path += [a + (b - a) * s for s in np.linspace(0.0, 1.0, n, endpoint=False)]
        n_stay = int(stay / dt)
        out = path[::-1]
        for i, p in enumerate(path + [stand] * n_stay + out):
            phase_stay = len(path) <= i < len(path) + n_stay
            moving_heading = heading
            if not phase_stay and i > 0:
                prev = (path + [stand] * n_stay + out)[i - 1]
                d = p - prev
                if np.linalg.norm(d) > 1e-9:
                    moving_heading = math.atan2(d[1], d[0])
            hand = _hand(person, p, moving_heading, cup, (i - len(path)) / max(n_stay, 1) if phase_stay else None)
            noise = rng.normal(0.0, config.position_noise, 2)
            rows.append([t, pid, p[0] + noise[0], p[1] + noise[1],
                         moving_heading + rng.normal(0.0, config.heading_noise), *(hand + rng.normal(0, 0.01, 3))])
            if phase_stay and kind == "demo" and i == len(path) + n_stay // 2:
                ev = "put_down" if rng.random() < config.put_down_share else "picked_up"
                events.append((t, f"cup{len(events)}", ev, float(cup[0]), float(cup[1])))
                truth.append({"person_id": pid, "stand": stand.tolist(), "cup": list(cup), "event": ev})
            t += dt
        t += rng.uniform(1.0, 3.0)         # nobody in view between visits
    return Demonstrations(np.array(rows, float), events, truth)


def _hand(person: Person, stand, heading, cup, phase):
    """Right hand: by the hip, or (phase in [0, 1]) reaching to the cup and back."""
    right = np.array([math.sin(heading), -math.cos(heading)])
    rest = np.append(np.asarray(stand) + 0.2 * right, 0.8 * person.shoulder_height)
    if phase is None or cup is None:
        return rest
    target = np.array([cup[0], cup[1], TABLE_HEIGHT + 0.05])
    s = math.sin(math.pi * min(max(phase, 0.0), 1.0))     # out and back
    return rest + (target - rest) * s


# --------------------------------------------------------------------------------------
# Loading.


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


# --------------------------------------------------------------------------------------
# The §IV pipeline.


@dataclasses.dataclass
class Segment:
    person_id: int
    start: float
    end: float
    xy: np.ndarray
    heading: float


def stationary_segments(tracks: np.ndarray, *, speed: float = 0.15, min_duration: float = 1.0,
                        window: float = 0.4) -> list[Segment]:
    """Stretches where a person's (smoothed) speed stays below ``speed`` for ``min_duration``."""
    segments = []
    for pid in np.unique(tracks[:, 1]):
        tr = tracks[tracks[:, 1] == pid]
        t, xy = tr[:, 0], tr[:, 2:4]
        if len(t) < 3:
            continue
        rate = 1.0 / max(np.median(np.diff(t)), 1e-6)
        k = max(int(window * rate), 1)
        kernel = np.ones(2 * k + 1) / (2 * k + 1)
        smooth = np.column_stack([np.convolve(np.pad(xy[:, i], k, mode="edge"), kernel, "valid") for i in range(2)])
        v = np.linalg.norm(np.gradient(smooth, t, axis=0), axis=1)
        still = v < speed
        edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if t[b - 1] - t[a] >= min_duration:
                segments.append(Segment(int(pid), float(t[a]), float(t[b - 1]), xy[a:b].mean(axis=0),
                                        float(np.angle(np.mean(np.exp(1j * tr[a:b, 4]))))))
    return segments


@dataclasses.dataclass
class Place:
    """A cluster of standing positions."""

    centre: np.ndarray
    members: list          # indices of segments
    actions: dict          # event name -> count of events attributed here


class HumanPlaceModel:
    """Places learnt from a stream, and what people do there (§IV).

    Args:
        cluster_distance: largest distance between two segments of one place (complete
            linkage), metres.
        hand_radius: an event is attributed to a stationary person whose hand came within
            this distance of the object during the segment, metres.
    """

    def __init__(self, cluster_distance: float = 0.6, hand_radius: float = 0.25):
        self.cluster_distance = cluster_distance
        self.hand_radius = hand_radius

    def fit(self, tracks: np.ndarray, events: list) -> "HumanPlaceModel":
        from sklearn.cluster import AgglomerativeClustering
        self.segments_ = stationary_segments(tracks)
        if not self.segments_:
            raise HumanDataError("no stationary segment in the stream: nobody stood still for 1 s")
        X = np.array([s.xy for s in self.segments_])
        labels = (np.zeros(len(X), int) if len(X) == 1 else AgglomerativeClustering(
            n_clusters=None, distance_threshold=self.cluster_distance, linkage="complete").fit_predict(X))
        self.places_ = [Place(X[labels == c].mean(axis=0), list(np.flatnonzero(labels == c)), {})
                        for c in np.unique(labels)]
        self.labels_ = labels
        # Attribute events: the segment overlapping the event whose hand came nearest the object.
        self.attributions_ = []       # (event index, segment index) or (event index, None)
        samples = []                  # (event, object xy, standing xy, heading)
        by_person = {pid: tracks[tracks[:, 1] == pid] for pid in np.unique(tracks[:, 1])}
        for e, (t, _, ev, ox, oy) in enumerate(events):
            best, best_d = None, self.hand_radius
            for si, s in enumerate(self.segments_):
                if not s.start - 0.5 <= t <= s.end + 0.5:
                    continue
                tr = by_person[s.person_id]
                near = tr[(tr[:, 0] >= s.start) & (tr[:, 0] <= s.end)]
                d = np.min(np.linalg.norm(near[:, 5:7] - [ox, oy], axis=1))
                if d < best_d:
                    best, best_d = si, d
            self.attributions_.append((e, best))
            if best is not None:
                place = self.places_[[i for i, p in enumerate(self.places_) if best in p.members][0]]
                place.actions[ev] = place.actions.get(ev, 0) + 1
                s = self.segments_[best]
                samples.append((ev, np.array([ox, oy]), s.xy, s.heading))
        self.samples_ = samples
        return self

    @property
    def action_places(self) -> list[Place]:
        """Places where an object event happened (the places of actions)."""
        return [p for p in self.places_ if p.actions]

    def stand_positions(self, action: str, cup_xy, *, radius: float = 0.12) -> np.ndarray:
        """Where people stand to do ``action`` with a cup at (x, y): (N, 2) positions relative to the cup.

        Uses the events whose object lay within ``radius`` of the query (the nearest
        object positions when none does).
        """
        check = [s for s in self.samples_ if s[0] == action]
        if not check:
            raise HumanDataError(f"no demonstration of {action!r} in the data")
        obj = np.array([s[1] for s in check])
        d = np.linalg.norm(obj - np.asarray(cup_xy, float), axis=1)
        use = d <= max(radius, d.min() + 1e-9)
        return np.array([check[i][2] - check[i][1] for i in np.flatnonzero(use)])

    def place_for(self, action: str, cup_xy) -> "HumanPlace":
        """The human place for an action on a cup at (x, y): positions relative to the cup and their hull."""
        return HumanPlace(self.stand_positions(action, cup_xy))

    def most_probable_action(self, xy, *, radius: float = 0.4):
        """The most frequent action at the place nearest (x, y) (None if no action place is within radius)."""
        places = self.action_places
        if not places:
            return None
        d = [np.linalg.norm(p.centre - np.asarray(xy, float)) for p in places]
        p = places[int(np.argmin(d))]
        if min(d) > radius:
            return None
        return max(sorted(p.actions), key=lambda a: p.actions[a])


class HumanPlace:
    """Standing positions relative to the cup, their convex hull, and distances to it."""

    def __init__(self, positions: np.ndarray):
        from scipy.spatial import ConvexHull
        self.positions = np.asarray(positions, float).reshape(-1, 2)
        if len(self.positions) < 3:
            raise HumanDataError(f"a human place needs at least 3 standing positions, got {len(self.positions)}")
        hull = ConvexHull(self.positions)
        self.hull = self.positions[hull.vertices]            # counter-clockwise

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance of points (relative to the cup) to the hull; 0 inside."""
        return hull_distance(points, self.hull)


def hull_distance(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Euclidean distance from points (N, 2) to a convex polygon (counter-clockwise vertices); 0 inside."""
    P = np.atleast_2d(np.asarray(points, float))
    A = np.asarray(hull, float)
    B = np.roll(A, -1, axis=0)
    E = B - A                                                     # (M, 2)
    W = P[:, None, :] - A[None]                                   # (N, M, 2)
    cross = E[None, :, 0] * W[..., 1] - E[None, :, 1] * W[..., 0]
    inside = np.all(cross >= -1e-12, axis=1)
    t = np.clip(np.sum(W * E[None], axis=2) / np.maximum(np.sum(E * E, axis=1), 1e-18)[None], 0.0, 1.0)
    d = np.linalg.norm(W - t[..., None] * E[None], axis=2).min(axis=1)
    return np.where(inside, 0.0, d)


def load_or_simulate(folder, config: DemoConfig | None = None):
    """tracks and events from folder/tracks.csv and folder/events.csv (simulated there when missing)."""
    folder = pathlib.Path(folder)
    tp, ep = folder / "tracks.csv", folder / "events.csv"
    if not (tp.exists() and ep.exists()):
        simulate(config).write(folder)
    return load_tracks(tp), load_events(ep)


__all__ = ["DemoConfig", "HumanPlaceModel", "HumanPlace", "HumanDataError", "simulate", "load_tracks",
           "load_events", "hull_distance", "stationary_segments"]
