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

from arplace_drake.learning.rbf import ConstantClassifier, fit_or_constant
from arplace_drake.learning.svm_boundary import SvmBoundary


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
    """N base positions uniform in the rectangle, relative to the cup."""
    return rng.uniform(config.lower, config.upper, size=(n, 2))


class DefaultStrategy:
    """Uniform samples in the rectangle (the paper's previous strategy)."""

    name = "default"

    def __init__(self, config: ExplorationConfig):
        self.config = config

    def select(self, samples, success) -> np.ndarray:
        """All the samples, in their order."""
        return np.arange(len(samples))

    def explore(self, run, rng):
        """Tries n_train uniform samples; returns them and their outcomes."""
        xy = uniform(self.config.n_train, self.config, rng)
        return xy, np.asarray(run(xy), bool)


class CapabilityMapStrategy:
    """The capability map's strategy (§V-A).

    The Default strategy's samples without those from which the capability map says the cup is
    unreachable (§V-A: the position query on the grasp position in the arm-mount frame).

    Args:
        reachable: callable (positions (N, 2) relative to the cup) -> bool (N,).
    """

    name = "capability_map"

    def __init__(self, config: ExplorationConfig, reachable):
        self.config = config
        self.reachable = reachable

    def select(self, samples, success) -> np.ndarray:
        """The samples the capability map keeps, in their order."""
        return np.flatnonzero(self.reachable(np.asarray(samples)))

    def explore(self, run, rng):
        """Tries the uniform samples the capability map keeps; returns them and their outcomes."""
        xy = uniform(self.config.n_train, self.config, rng)
        keep = self.reachable(xy)
        xy = xy[keep]
        return xy, np.asarray(run(xy), bool)


class HumanDataStrategy:
    """The human data's strategy (§V-B).

    Start inside the human place's hull, then rings 5 cm, 10 cm, ... further out; after
    each ring, rebuild the histogram of distances of successes and failures to the hull
    and stop when the last bin holds no success (§V-B) and an earlier one did. (People
    stand closer to the table than the 0.52 m B21 can, so the first rings may hold no
    success at all; stopping there would learn nothing.)

    ``patience`` is how many rings in a row without a success (after one with) end the search:
    the paper's 1 stops at the first, so one lucky success in a ring short of the region ends
    it there; 2 looks one ring further.

    Args:
        distance: callable (positions relative to the cup) -> distance to the hull (0 inside).
        max_rings: the farthest ring searched.
        patience: rings in a row without a success that stop the search (the paper: 1).
    """

    name = "human_data"

    def __init__(self, config: ExplorationConfig, distance, max_rings: int = 40, patience: int = 1):
        if isinstance(patience, bool) or not isinstance(patience, int) or patience < 1:
            raise ValueError(f"patience must be a whole number of rings >= 1, not {patience!r}")
        self.config = config
        self.distance = distance
        self.max_rings = max_rings
        self.patience = patience

    def rings(self, d: np.ndarray) -> np.ndarray:
        """Ring of each distance: 0 inside the hull, k for ((k-1) step, k step]."""
        return np.where(d <= 0.0, 0, np.ceil(d / self.config.ring_step)).astype(int)

    def select(self, samples, success) -> np.ndarray:
        """The samples ring by ring from the hull outwards, until a ring holds no success."""
        samples, success = np.asarray(samples), np.asarray(success, bool)
        ring = self.rings(self.distance(samples))
        chosen, stop = [], self._stop()
        for k in range(self.max_rings + 1):
            idx = np.flatnonzero(ring == k)
            chosen.extend(idx.tolist())
            if len(idx) and stop(bool(success[idx].any())):
                break
        return np.array(sorted(chosen, key=lambda i: (ring[i], i)), int)

    def _stop(self):
        """A callable taking each tried ring's "held a success" in turn: True once the search ends."""
        state = {"seen": False, "empty": 0}

        def stop(hit: bool) -> bool:
            state["empty"] = 0 if hit else state["empty"] + state["seen"]
            state["seen"] |= hit
            return state["empty"] >= self.patience

        return stop

    def explore(self, run, rng):
        """Samples each ring at the Default's density (rejection sampling in the rectangle)."""
        area = np.prod(np.subtract(self.config.upper, self.config.lower))
        density = self.config.n_train / area
        xs, ys, stop = [], [], self._stop()
        for k in range(self.max_rings + 1):
            cand = uniform(int(8 * self.config.n_train), self.config, rng)
            in_ring = cand[self.rings(self.distance(cand)) == k]
            n = int(round(density * area * len(in_ring) / len(cand)))
            if n == 0:
                if k > 0 and len(in_ring) == 0:
                    break  # the ring lies outside the rectangle
                continue
            xy = in_ring[:n]
            ok = np.asarray(run(xy), bool)
            xs.append(xy)
            ys.append(ok)
            if stop(bool(ok.any())):
                break
        return np.concatenate(xs), np.concatenate(ys)


class ActiveStrategy:
    """Active learning over the Default samples (beyond the paper, §VIII's "actively assist").

    It starts with the ``n_seed`` reachable samples nearest the human place, then, one
    sample at a time, tries the reachable untried sample the current SVM is least sure
    about (smallest |decision value|, plus ``prior_weight`` x its distance to the human
    place), or with probability ``epsilon`` a random reachable one, so that a second region
    of success away from the first boundary can still be found (the weakness §V-B admits).
    The SVM is refitted every ``refit_every`` samples; it stops when the predicted labels on
    a 2 cm grid over the rectangle change in less than ``tolerance`` of the cells for
    ``patience`` refits running (the boundary no longer moves), after at least ``min_samples``.

    Args:
        reachable: callable (positions relative to the cup) -> bool, the capability map's query.
        distance: callable (positions) -> distance to the human place's hull (0 inside).
        sigma, C: the SVM's kernel width and cost (those of the other strategies).
    """

    name = "active"

    def __init__(
        self,
        config: ExplorationConfig,
        reachable,
        distance,
        sigma: float,
        C: float,
        *,
        n_seed: int = 10,
        epsilon: float = 0.1,
        prior_weight: float = 1.0,
        refit_every: int = 3,
        tolerance: float = 0.003,
        patience: int = 4,
        min_samples: int = 30,
        seed: int = 0,
    ):
        self.config, self.reachable, self.distance = config, reachable, distance
        self.sigma, self.C = sigma, C
        self.n_seed, self.epsilon, self.prior_weight = n_seed, epsilon, prior_weight
        self.refit_every, self.tolerance, self.patience = refit_every, tolerance, patience
        self.min_samples, self.seed = min_samples, seed

    def _grid(self) -> np.ndarray:
        xs = np.arange(self.config.lower[0], self.config.upper[0], 0.02)
        ys = np.arange(self.config.lower[1], self.config.upper[1], 0.02)
        return np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)

    def _labels(self, X, y, grid):
        m = fit_or_constant(SvmBoundary(self.sigma, self.C), X, y)
        return m, m.predict(grid)

    def select(self, samples, success) -> np.ndarray:
        """The samples in the order the active search tries them, until the boundary stops moving."""
        samples, success = np.asarray(samples, float), np.asarray(success, bool)
        rng = np.random.default_rng(self.seed)
        pool = np.flatnonzero(self.reachable(samples))
        if len(pool) == 0:
            return pool
        prior = self.distance(samples[pool])
        chosen = list(pool[np.argsort(prior, kind="stable")[: self.n_seed]])
        grid = self._grid()
        model, labels = self._labels(samples[chosen], success[chosen], grid)
        calm = 0
        while len(chosen) < len(pool):
            for _ in range(self.refit_every):
                left = np.setdiff1d(pool, chosen, assume_unique=True)
                if len(left) == 0:
                    break
                if isinstance(model, ConstantClassifier) or rng.random() < self.epsilon:
                    pick = int(rng.choice(left))
                else:
                    score = np.abs(model.decision_function(samples[left])) + self.prior_weight * self.distance(
                        samples[left]
                    )
                    pick = int(left[np.argmin(score)])
                chosen.append(pick)
            model, new = self._labels(samples[chosen], success[chosen], grid)
            calm = calm + 1 if np.mean(new != labels) < self.tolerance else 0
            labels = new
            if calm >= self.patience and len(chosen) >= self.min_samples and success[chosen].any():
                break
        return np.array(chosen, int)
