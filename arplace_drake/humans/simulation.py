"""Simulated human demonstrations (§IV): people walk in, grasp cups at the table, walk out.

The paper tracked people with a markerless full-body tracker and logged objects with RFID
tags; :func:`simulate` writes the same kind of data (:mod:`arplace_drake.humans.io` has the
format), with distractors: people who stop at the counter and people who pass by.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from arplace_drake.table import TABLE_HEIGHT, TABLE_SIZE, training_tasks

# Anthropometry and the human reach model.
# Stature, metres: mean and standard deviation for adult men and women (Pheasant &
# Haslegrave, "Bodyspace", 3rd ed., 2006, Table 10.1, British adults 19-65).
STATURE = {"m": (1.740, 0.070), "f": (1.610, 0.062)}
# Body proportions as shares of stature (Bodyspace, same table; Drillis & Contini 1966):
SHOULDER_HEIGHT = 0.818  # acromion height, standing
FORWARD_GRIP_REACH = 0.440  # shoulder to the centre of the gripping hand, arm straight forward
SHOULDER_HALF_WIDTH = 0.13  # half the bi-acromial breadth, share of stature (about 0.22 m)
# Comfortable reach: people grasp with the arm at most this share of its full extension.
COMFORT = 0.85
# Distance people keep between their body centre and the table edge, metres.
BODY_CLEARANCE = (0.22, 0.04)


@dataclasses.dataclass
class Person:
    """A simulated person: sex and stature, metres."""

    sex: str
    stature: float

    @property
    def shoulder_height(self) -> float:
        """Height of the shoulders, metres."""
        return SHOULDER_HEIGHT * self.stature

    @property
    def reach(self) -> float:
        """Forward grip reach from the shoulder, metres."""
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


def standing_place(
    person: Person, cup_xy, table_edge_y: float, rng: np.random.Generator, cup_height: float = TABLE_HEIGHT + 0.05
):
    """Where a person stands to grasp a cup on a table whose robot-side edge is at y.

    People face the table (heading +y) at their usual clearance from the edge, and step
    sideways so that the cup lies near the line of their right shoulder; those for whom
    the cup (its grasp point ``cup_height`` above the floor) is then not comfortably
    reachable step closer, down to touching the edge.
    """
    heading = math.pi / 2 + rng.normal(0.0, 0.08)
    cup = np.array([cup_xy[0], cup_xy[1], cup_height])
    clearance = max(rng.normal(*BODY_CLEARANCE), 0.14)
    x = cup_xy[0] - person.shoulder_offset + rng.normal(0.0, 0.05)
    for c in np.linspace(clearance, 0.12, 6):
        stand = np.array([x, table_edge_y - c])
        if comfortable(person, stand, heading, cup):
            break
    return stand, heading


@dataclasses.dataclass
class DemonstrationConfig:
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
    # Height above the floor where hands take the cup (the table top plus the grasp height), metres.
    cup_height: float = TABLE_HEIGHT + 0.05
    # Tracker rate (Hz), position noise (m) and heading noise (rad).
    rate: float = 25.0
    position_noise: float = 0.015
    heading_noise: float = 0.05
    random_seed: int = 0

    @classmethod
    def for_task(cls, task, random_seed: int = 0, **fields) -> "DemonstrationConfig":
        """Demonstrations of a task (:class:`arplace_drake.task.Task`).

        People take its object at its training positions from its furniture's front edge, at its
        first grasp's height (the furniture at the origin, S's x and y the world's). The obstacles
        are not simulated: people stand where they would at free furniture. The cup task gives
        the defaults.
        """
        return cls(
            cup_positions=[list(map(float, p)) for p in task.description.positions],
            table_edge_y=task.front_edge,
            cup_height=task.surface_height + float(task.X_OT[0][2, 3]),
            random_seed=random_seed,
            **fields,
        )


@dataclasses.dataclass
class Demonstrations:
    """A simulated stream and its ground truth."""

    tracks: np.ndarray  # (N, 8) in TRACK_COLUMNS order
    events: list  # (time, object_id, event, x, y)
    # Ground truth: per event, the person and the true standing position.
    truth: list


def simulate(config: DemonstrationConfig | None = None) -> Demonstrations:
    """Simulates people walking in, grasping cups at the table, and distractors.

    Visits do not overlap in time; each is: walk from the door to the standing place at
    about 1.2 m/s, stand 2.5-4 s while the right hand reaches for the cup and back (the
    event at the moment of contact), walk back to the door.
    """
    config = config or DemonstrationConfig()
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
            stand, heading = standing_place(person, cup, config.table_edge_y, rng, config.cup_height)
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
            hand = _hand(
                person,
                p,
                moving_heading,
                cup,
                (i - len(path)) / max(n_stay, 1) if phase_stay else None,
                config.cup_height,
            )
            noise = rng.normal(0.0, config.position_noise, 2)
            rows.append(
                [
                    t,
                    pid,
                    p[0] + noise[0],
                    p[1] + noise[1],
                    moving_heading + rng.normal(0.0, config.heading_noise),
                    *(hand + rng.normal(0, 0.01, 3)),
                ]
            )
            if phase_stay and kind == "demo" and i == len(path) + n_stay // 2:
                ev = "put_down" if rng.random() < config.put_down_share else "picked_up"
                events.append((t, f"cup{len(events)}", ev, float(cup[0]), float(cup[1])))
                truth.append({"person_id": pid, "stand": stand.tolist(), "cup": list(cup), "event": ev})
            t += dt
        t += rng.uniform(1.0, 3.0)  # nobody in view between visits
    return Demonstrations(np.array(rows, float), events, truth)


def _hand(person: Person, stand, heading, cup, phase, cup_height: float = TABLE_HEIGHT + 0.05):
    """Right hand: by the hip, or (phase in [0, 1]) reaching to the cup (``cup_height`` up) and back."""
    right = np.array([math.sin(heading), -math.cos(heading)])
    rest = np.append(np.asarray(stand) + 0.2 * right, 0.8 * person.shoulder_height)
    if phase is None or cup is None:
        return rest
    target = np.array([cup[0], cup[1], cup_height])
    s = math.sin(math.pi * min(max(phase, 0.0), 1.0))  # out and back
    return rest + (target - rest) * s
