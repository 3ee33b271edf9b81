"""Serial, process-pool and Dask runs of the same specs give the same outcomes."""

import pytest

from arplace_drake.trials import TrialSpec
from arplace_drake.trials.executor import run_trials


def test_serial_pool_and_dask_agree():
    pytest.importorskip("dask.distributed")
    import numpy as np

    rng = np.random.default_rng(5)
    specs = [
        TrialSpec(
            cup_cov=[0.0025, 0, 0, 0.0025],
            base_goal=[float(rng.uniform(-0.3, 0.4)), float(rng.uniform(-1.0, -0.65))],
            seed=i,
        )
        for i in range(16)
    ]
    serial = run_trials(specs, workers=1)
    pooled = run_trials(specs, workers=2, batch=3)
    dasked = run_trials(specs, workers=2, dask="local", batch=3)
    assert all(a.same_outcome(b) and a.same_outcome(c) for a, b, c in zip(serial, pooled, dasked))
    assert len({r.outcome for r in serial}) >= 2  # a mix, not one trivial outcome
