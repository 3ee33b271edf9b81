"""Where an arm's configuration goes in a position vector: its joints, their followers, the base's turn.

An arm's configuration holds its independent joints (and first, for an arm that turns its base,
the base's turn); the joints that mimic them (a telescoping arm's segments) are set from their
drivers. :class:`ArmSlots` writes a configuration into a plant's position vector or the PD
controller's, the same way everywhere.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Followers:
    """Joints that follow an arm's joints (its ``mimic``), as indices into one position vector.

    An arm's configuration holds its independent joints only; wherever it is written into a
    plant's position vector (or the PD controller's), :meth:`apply` then sets each follower to
    ``scale * driver + shift`` from its driver's entry in the same vector.
    """

    index: np.ndarray
    driver: np.ndarray
    scale: np.ndarray
    shift: np.ndarray

    @classmethod
    def of(cls, mimic: dict, index_of) -> "Followers":
        """From a description's ``mimic`` (follower -> [driver, multiplier, offset]) and joint name -> index."""
        rows = [(index_of(f), index_of(d), float(m), float(o)) for f, (d, m, o) in mimic.items()]
        index, driver, scale, shift = zip(*rows) if rows else ((), (), (), ())
        return cls(np.array(index, int), np.array(driver, int), np.array(scale, float), np.array(shift, float))

    def apply(self, q: np.ndarray) -> np.ndarray:
        """Sets the followers in ``q`` (in place) from their drivers there; returns ``q``."""
        if len(self.index):
            q[self.index] = q[self.driver] * self.scale + self.shift
        return q


@dataclasses.dataclass(frozen=True)
class ArmSlots:
    """Where one arm's configuration goes in a position vector (a plant's, or the PD controller's).

    A configuration is the arm's joints, and first, for an arm that turns the base
    (``turn_base``), the base's turn from its pose: :meth:`write` adds that to the base's heading,
    sets the joints and then the joints that follow them.
    """

    joints: np.ndarray
    followers: Followers
    # The base's heading in the vector, for an arm that turns the base (else None).
    heading: int | None = None

    @classmethod
    def of(cls, arm, base_joints, index_of) -> "ArmSlots":
        """An arm's (an :class:`ArmDescription`) slots, from joint name -> index."""
        return cls(
            np.array([index_of(j) for j in arm.joints], int),
            Followers.of(arm.mimic, index_of),
            index_of(base_joints[2]) if arm.turn_base else None,
        )

    def write(self, q: np.ndarray, qa) -> np.ndarray:
        """Writes configuration ``qa`` into ``q`` (in place; the base's pose already there); returns ``q``."""
        qa = np.asarray(qa, float)
        if self.heading is not None:
            q[self.heading] += qa[0]
            qa = qa[1:]
        q[self.joints] = qa
        return self.followers.apply(q)
