"""Running many trials: in this process, in a local process pool, or on Dask.

Only plain data crosses processes: specs go out, results come back (pydrake objects do not
pickle); each worker builds its trial runner once (:func:`arplace_drake.trials.run_trial`).
Results are written to the store by this process alone, as each batch returns, so a run
that is killed keeps every finished trial and a run started again skips them. Since a
trial is a pure function of its spec, serial, pool and Dask runs give the same outcomes.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os

from arplace_drake.progress import Progress
from arplace_drake.trials import TrialResult, TrialSpec, run_trial


def _run_batch(specs: list[TrialSpec]) -> list[TrialResult]:
    import logging
    logging.getLogger("drake").setLevel(logging.WARNING)
    return [run_trial(s) for s in specs]


def run_trials(specs: list[TrialSpec], *, store=None, tag: str = "", workers: int = 0,
               dask: str | None = None, batch: int = 8, quiet: bool = True,
               stage: str = "trials") -> list[TrialResult]:
    """Runs specs (skipping those already in the store) and returns results in spec order.

    Args:
        specs: the trials.
        store: a :class:`arplace_drake.store.TrialStore` to read done trials from and write
            new ones to; None keeps results in memory only.
        tag: the store's tag for these trials (e.g. the strategy).
        workers: 1 runs in this process; 0 uses one process per core.
        dask: a Dask scheduler address, or "local" for a LocalCluster of ``workers``
            processes; None uses the local process pool.
        batch: specs per task sent to a worker.
        quiet: no progress bar.
    """
    for s in specs:
        s.validate()
    results: dict[str, TrialResult] = {}
    if store is not None:
        for tid in store.done([s.trial_id for s in specs]):
            results[tid] = store.get(tid)
    todo = [s for s in dict((s.trial_id, s) for s in specs).values() if s.trial_id not in results]
    workers = workers or os.cpu_count() or 1
    batches = [todo[i:i + batch] for i in range(0, len(todo), batch)]
    by_id = {s.trial_id: s for s in todo}
    with Progress(stage, len(specs), unit="trials", quiet=quiet) as bar:
        bar.update(len(specs) - len(todo))

        def finish(batch_results):
            for r in batch_results:
                if store is not None:
                    store.add(by_id[r.trial_id], r, tag)
                results[r.trial_id] = r
            bar.update(len(batch_results))

        if batches and dask is not None:
            _run_dask(batches, finish, dask, workers)
        elif workers == 1:
            for b in batches:
                finish(_run_batch(b))
        elif batches:
            ctx = multiprocessing.get_context("spawn")
            with concurrent.futures.ProcessPoolExecutor(workers, mp_context=ctx) as pool:
                futures = [pool.submit(_run_batch, b) for b in batches]
                for f in concurrent.futures.as_completed(futures):
                    finish(f.result())
        counts: dict = {}
        for s in specs:
            counts[results[s.trial_id].outcome.value] = counts.get(results[s.trial_id].outcome.value, 0) + 1
        bar.summary = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    return [results[s.trial_id] for s in specs]


def _run_dask(batches, finish, address: str, workers: int) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        from arplace_drake.errors import ArplaceError
        raise ArplaceError("Dask is not installed: pip install 'arplace-drake[dask]'") from None
    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        # pure=False: a batch is a pure function, but Dask must not merge equal batches
        # submitted by different runs into one key that another client may have cancelled.
        futures = client.map(_run_batch, batches, pure=False, retries=3)
        for f in as_completed(futures):
            finish(f.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
