"""One process pool for the capability map's Drake work: the drake backend and the oracle.

Plans and IK programs do not pickle, so each worker builds its own once
(:func:`arplace_drake.capability_map.drake_ik.worker_ik`) and only plain data crosses.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
import os

from arplace_drake.capability_map.config import CapabilityMapConfig
from arplace_drake.capability_map.drake_ik import warm_worker


def worker_pool(workers: int = 0, config: CapabilityMapConfig | None = None) -> concurrent.futures.Executor:
    """A pool of spawned worker processes (0: one per core); with config, each builds its IK first."""
    workers = workers or os.cpu_count() or 1
    pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
    if config is not None:
        cfg = dataclasses.asdict(config)
        for f in [pool.submit(warm_worker, cfg, 0.2) for _ in range(workers)]:
            f.result()
    return pool


def run_jobs(fn, jobs: dict, finish, workers: int = 0, pool=None) -> None:
    """Runs ``fn(*args)`` for each ``key: args`` of jobs, calling ``finish(key, value)`` as each ends.

    Args:
        fn: an importable top-level function.
        jobs: the arguments of each job, by key.
        finish: called in this process, in the order jobs end.
        workers: processes (0: one per core; 1 and no pool: this process, in order).
        pool: an executor to use (:func:`worker_pool`); one is made and shut down when None.
    """
    workers = workers or os.cpu_count() or 1
    if workers == 1 and pool is None:
        for key, args in jobs.items():
            finish(key, fn(*args))
        return
    own = pool is None
    pool = pool or worker_pool(workers)
    try:
        futures = {pool.submit(fn, *args): key for key, args in jobs.items()}
        for f in concurrent.futures.as_completed(futures):
            finish(futures[f], f.result())
    finally:
        if own:
            pool.shutdown(cancel_futures=True)
