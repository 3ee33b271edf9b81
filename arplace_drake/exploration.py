"""Exploration strategies (§V): which base positions the robot tries to grasp from.

A strategy works on base positions *relative to the cup* (dx, dy), the robot facing the
cup. Two ways of using one:

* ``select(samples, success)``: the paper's objective comparison. From the Default
  strategy's samples (in their order) it returns the indices it would have tried; the
  outcomes of samples it tries may steer it (HumanData stops on them).
* ``explore(run, rng)``: online. It proposes its own samples, calls ``run(positions)`` for
  their outcomes, and returns all positions tried and their outcomes.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class ExplorationConfig:
    """The sampling area and budgets of §V."""

    # Rectangle of base positions relative to the cup, metres: the generous estimate of
    # the arm's reach (the table's robot-side edge runs along x, the robot is at -y).
    lower: list = dataclasses.field(default_factory=lambda: [-0.6, -0.95])
    upper: list = dataclasses.field(default_factory=lambda: [0.6, -0.3])
    # Training samples per cup position (the paper: 300) and test samples (150).
    n_train: int = 300
    n_test: int = 150
    # Width of the rings around the human place, metres (the paper: 5 cm).
    ring_step: float = 0.05


def uniform(n: int, config: ExplorationConfig, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(config.lower, config.upper, size=(n, 2))


class Default:
    """Uniform samples in the rectangle (the paper's previous strategy)."""

    name = "default"

    def __init__(self, config: ExplorationConfig):
        self.config = config

    def select(self, samples, success) -> np.ndarray:
        return np.arange(len(samples))

    def explore(self, run, rng):
        xy = uniform(self.config.n_train, self.config, rng)
        return xy, np.asarray(run(xy), bool)


class CapabilityMap:
    """The Default samples without those from which the capability map says the cup is
    unreachable (§V-A: the position query on the grasp position in the arm-mount frame).

    Args:
        reachable: callable (positions (N, 2) relative to the cup) -> bool (N,).
    """

    name = "capability_map"

    def __init__(self, config: ExplorationConfig, reachable):
        self.config = config
        self.reachable = reachable

    def select(self, samples, success) -> np.ndarray:
        return np.flatnonzero(self.reachable(np.asarray(samples)))

    def explore(self, run, rng):
        xy = uniform(self.config.n_train, self.config, rng)
        keep = self.reachable(xy)
        xy = xy[keep]
        return xy, np.asarray(run(xy), bool)


class HumanData:
    """Start inside the human place's hull, then rings 5 cm, 10 cm, ... further out; after
    each ring, rebuild the histogram of distances of successes and failures to the hull
    and stop when the last bin holds no success (§V-B) and an earlier one did. (People
    stand closer to the table than the 0.52 m B21 can, so the first rings may hold no
    success at all; stopping there would learn nothing.)

    Args:
        distance: callable (positions relative to the cup) -> distance to the hull (0 inside).
    """

    name = "human_data"

    def __init__(self, config: ExplorationConfig, distance, max_rings: int = 40):
        self.config = config
        self.distance = distance
        self.max_rings = max_rings

    def rings(self, d: np.ndarray) -> np.ndarray:
        """Ring of each distance: 0 inside the hull, k for ((k-1) step, k step]."""
        return np.where(d <= 0.0, 0, np.ceil(d / self.config.ring_step)).astype(int)

    def select(self, samples, success) -> np.ndarray:
        samples, success = np.asarray(samples), np.asarray(success, bool)
        ring = self.rings(self.distance(samples))
        chosen, seen = [], False
        for k in range(self.max_rings + 1):
            idx = np.flatnonzero(ring == k)
            chosen.extend(idx.tolist())
            hit = bool(success[idx].any()) if len(idx) else False
            if seen and len(idx) and not hit:
                break
            seen |= hit
        return np.array(sorted(chosen, key=lambda i: (ring[i], i)), int)

    def explore(self, run, rng):
        """Samples each ring at the Default's density (rejection sampling in the rectangle)."""
        area = np.prod(np.subtract(self.config.upper, self.config.lower))
        density = self.config.n_train / area
        xs, ys, seen = [], [], False
        for k in range(self.max_rings + 1):
            cand = uniform(int(8 * self.config.n_train), self.config, rng)
            in_ring = cand[self.rings(self.distance(cand)) == k]
            n = int(round(density * area * len(in_ring) / len(cand)))
            if n == 0:
                if k > 0 and len(in_ring) == 0:
                    break          # the ring lies outside the rectangle
                continue
            xy = in_ring[:n]
            ok = np.asarray(run(xy), bool)
            xs.append(xy)
            ys.append(ok)
            if seen and not ok.any():
                break
            seen |= bool(ok.any())
        return np.concatenate(xs), np.concatenate(ys)
