"""Navigate-reach-grasp trials (§V): specs, the runner, its judges, the store, the executor.

* :mod:`~arplace_drake.trials.spec`: :class:`TrialSpec`, :class:`TrialResult`, :class:`Outcome`;
* :mod:`~arplace_drake.trials.runner`: :class:`TrialRunner` and :func:`run_trial`;
* :mod:`~arplace_drake.trials.judges` and :mod:`~arplace_drake.trials.physics`: the
  geometric and the contact-simulation judge;
* :mod:`~arplace_drake.trials.store`: the SQLite trial store;
* :mod:`~arplace_drake.trials.executor`: running many trials serially, in supervised worker
  processes, or on Dask.
"""

from arplace_drake.trials.executor import ExecutorError, run_trials
from arplace_drake.trials.judges import KinematicJudge
from arplace_drake.trials.physics import PhysicsJudge
from arplace_drake.trials.runner import TrialRunner, run_trial
from arplace_drake.trials.spec import (
    MAP_HALF_SIZE,
    Outcome,
    TrialResult,
    TrialSpec,
    draw_true_cup,
    specs_around,
    timed_out,
)
from arplace_drake.trials.store import TrialStore, TrialStoreError

__all__ = [
    "ExecutorError",
    "KinematicJudge",
    "MAP_HALF_SIZE",
    "Outcome",
    "PhysicsJudge",
    "TrialResult",
    "TrialRunner",
    "TrialSpec",
    "TrialStore",
    "TrialStoreError",
    "draw_true_cup",
    "run_trial",
    "run_trials",
    "specs_around",
    "timed_out",
]
