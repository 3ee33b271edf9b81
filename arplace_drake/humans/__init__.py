"""Human demonstrations (§IV): simulated streams, their file format, and the places learnt from them.

* :mod:`~arplace_drake.humans.simulation`: people grasping cups at the table, and distractors;
* :mod:`~arplace_drake.humans.io`: ``tracks.csv`` and ``events.csv``, written and read;
* :mod:`~arplace_drake.humans.places`: stationary segments, places, where people stand to
  grasp a cup and the distance to that place's hull.
"""

from arplace_drake.humans.io import (
    EVENT_COLUMNS,
    EVENTS,
    TRACK_COLUMNS,
    HumanDataError,
    load_events,
    load_or_simulate,
    load_tracks,
    write_demonstrations,
)
from arplace_drake.humans.places import HumanPlace, HumanPlaceModel, Place, Segment, hull_distance, stationary_segments
from arplace_drake.humans.simulation import DemonstrationConfig, Demonstrations, Person, simulate

__all__ = [
    "EVENTS",
    "EVENT_COLUMNS",
    "TRACK_COLUMNS",
    "DemonstrationConfig",
    "Demonstrations",
    "HumanDataError",
    "HumanPlace",
    "HumanPlaceModel",
    "Person",
    "Place",
    "Segment",
    "hull_distance",
    "load_events",
    "load_or_simulate",
    "load_tracks",
    "simulate",
    "stationary_segments",
    "write_demonstrations",
]
