"""Places learnt from a human stream (§IV), and where people stand to grasp a cup.

The pipeline: find stationary segments per person; cluster their positions by Euclidean
distance into places (scikit-learn, agglomerative with a distance threshold); attribute each
object event to the stationary person whose hand is nearest the object; learn, from the
events, which places serve which action at which object position. The place model answers
"where do people stand to pick up a cup at (x, y)" (standing positions relative to the cup
and their convex hull) and "what is the most probable action of a person standing here".
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import ConvexHull
from sklearn.cluster import AgglomerativeClustering

from arplace_drake.errors import shown
from arplace_drake.humans.io import HumanDataError


@dataclasses.dataclass
class Segment:
    """A stretch of time a person stood still: when, where and facing where."""

    person_id: int
    start: float
    end: float
    xy: np.ndarray
    heading: float


def stationary_segments(
    tracks: np.ndarray, *, speed: float = 0.15, min_duration: float = 1.0, window: float = 0.4
) -> list[Segment]:
    """Stretches where a person's (smoothed) speed stays below ``speed`` for ``min_duration``."""
    segments = []
    for pid in np.unique(tracks[:, 1]):
        tr = tracks[tracks[:, 1] == pid]
        t, xy = tr[:, 0], tr[:, 2:4]
        if len(t) < 3:
            continue
        rate = 1.0 / max(np.median(np.diff(t)), 1e-6)
        k = min(max(int(window * rate), 1), len(t))
        # A moving mean over 2k+1 samples (edges padded), by a running sum: O(n) for any rate.
        c = np.cumsum(np.pad(xy, ((k + 1, k), (0, 0)), mode="edge"), axis=0)
        smooth = (c[2 * k + 1 :] - c[: -2 * k - 1]) / (2 * k + 1)
        v = np.linalg.norm(np.gradient(smooth, t, axis=0), axis=1)
        still = v < speed
        edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if t[b - 1] - t[a] >= min_duration:
                segments.append(
                    Segment(
                        int(pid),
                        float(t[a]),
                        float(t[b - 1]),
                        xy[a:b].mean(axis=0),
                        float(np.angle(np.mean(np.exp(1j * tr[a:b, 4])))),
                    )
                )
    return segments


@dataclasses.dataclass
class Place:
    """A cluster of standing positions."""

    centre: np.ndarray
    members: list  # indices of segments
    actions: dict  # event name -> count of events attributed here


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
        """Learns the places and their actions from a stream (tracks) and object events."""
        self.segments_ = stationary_segments(tracks)
        if not self.segments_:
            raise HumanDataError("no stationary segment in the stream: nobody stood still for 1 s")
        X = np.array([s.xy for s in self.segments_])
        labels = (
            np.zeros(len(X), int)
            if len(X) == 1
            else AgglomerativeClustering(
                n_clusters=None, distance_threshold=self.cluster_distance, linkage="complete"
            ).fit_predict(X)
        )
        self.places_ = [
            Place(X[labels == c].mean(axis=0), list(np.flatnonzero(labels == c)), {}) for c in np.unique(labels)
        ]
        self.labels_ = labels
        # Attribute events: the segment overlapping the event whose hand came nearest the object.
        self.attributions_ = []  # (event index, segment index) or (event index, None)
        samples = []  # (event, object xy, standing xy, heading)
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
            raise HumanDataError(f"no demonstration of {shown(action)} in the data")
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
        self.positions = np.asarray(positions, float).reshape(-1, 2)
        if len(self.positions) < 3:
            raise HumanDataError(f"a human place needs at least 3 standing positions, got {len(self.positions)}")
        hull = ConvexHull(self.positions)
        self.hull = self.positions[hull.vertices]  # counter-clockwise

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance of points (relative to the cup) to the hull; 0 inside."""
        return hull_distance(points, self.hull)


def hull_distance(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Euclidean distance from points (N, 2) to a convex polygon (counter-clockwise vertices); 0 inside."""
    P = np.atleast_2d(np.asarray(points, float))
    A = np.asarray(hull, float)
    B = np.roll(A, -1, axis=0)
    E = B - A  # (M, 2)
    W = P[:, None, :] - A[None]  # (N, M, 2)
    cross = E[None, :, 0] * W[..., 1] - E[None, :, 1] * W[..., 0]
    inside = np.all(cross >= -1e-12, axis=1)
    t = np.clip(np.sum(W * E[None], axis=2) / np.maximum(np.sum(E * E, axis=1), 1e-18)[None], 0.0, 1.0)
    d = np.linalg.norm(W - t[..., None] * E[None], axis=2).min(axis=1)
    return np.where(inside, 0.0, d)
