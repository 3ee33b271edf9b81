"""Every trial's seed, from one documented formula per experiment (trial ids depend on them).

Here, below the experiments, so that ``arplace collect`` reads it without importing them.
"""

from __future__ import annotations

# The bases of each experiment's seed formula (see trial_seeds).
_TASK_STRIDE, _PART_STRIDE = 1_000_000, 7919


def trial_seeds(experiment: str, seed: int, n: int, *, block: int = 0, part: int = 0) -> list[int]:
    """The seeds of n trials of an experiment.

    The seeds of n trials, one documented formula per experiment (trial ids depend on them,
    so they never change; ``i`` runs over the n trials).

    * ``table1``: ``block`` is the task (cup) index k, ``part`` 1 for training and 2 for test
      trials: ``1_000_000 k + seed + 7919 part + i``;
    * ``turn`` (the heading offset candidates of Table II): ``block`` is the candidate j:
      ``8_000_000 + 100_000 j + seed + 7919 * 3 + i``;
    * ``offgrid`` (the PDM's generalisation): ``block`` is the cup k, ``part`` 1 or 2:
      ``5_000_000 + 1_000_000 k + seed + 7919 part + i``;
    * ``table2``: ``block`` is the cell (cup index * 3 + covariance index):
      ``10_000_019 seed + 100_003 block + i``;
    * ``heading``: ``block`` is the model (0 facing the cup, 1 free heading), ``part`` 0 for
      training and 1 for evaluation: ``1_000_003 seed + 9_000_000 + 500_000 part + 100_000 block + i``;
    * ``collect`` (``arplace collect --random``): ``1_000_003 seed + i``;
    * ``calibration`` (the map's calibration and its measurement): ``block`` is the set:
      ``100_000_007 seed + 20_000_000 + 100_000 block + i``;
    * ``sweep`` (FIXED at a grid of offsets): ``block`` is the (cup, covariance) cell:
      ``100_000_007 seed + 40_000_000 + 100_000 block + i``;
    * ``episode`` (closed-loop episodes, scripts/bench_episode.py's online row): ``block`` is
      the (cup, covariance) cell: ``100_000_007 seed + 60_000_000 + 100_000 block + i``.
    """
    if experiment == "table1":
        first = _TASK_STRIDE * block + seed + _PART_STRIDE * part
    elif experiment == "turn":
        first = 8_000_000 + 100_000 * block + seed + _PART_STRIDE * 3
    elif experiment == "offgrid":
        first = 5_000_000 + _TASK_STRIDE * block + seed + _PART_STRIDE * part
    elif experiment == "table2":
        first = seed * 10_000_019 + block * 100_003
    elif experiment == "heading":
        first = seed * 1_000_003 + 9_000_000 + 500_000 * part + 100_000 * block
    elif experiment == "collect":
        first = seed * 1_000_003
    elif experiment == "calibration":
        first = seed * 100_000_007 + 20_000_000 + 100_000 * block
    elif experiment == "sweep":
        first = seed * 100_000_007 + 40_000_000 + 100_000 * block
    elif experiment == "episode":
        first = seed * 100_000_007 + 60_000_000 + 100_000 * block
    else:
        raise ValueError(f"no seed formula for experiment {experiment!r}")
    return [first + i for i in range(n)]
