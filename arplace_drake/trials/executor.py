"""Running many trials: in this process, in local worker processes, or on Dask.

Only plain data crosses processes: specs go out, results come back (pydrake objects do not
pickle); each worker builds its trial runner once (:func:`arplace_drake.trials.runner.run_trial`).
Results are written to the store by this process alone, as each trial returns, so a run
that is killed keeps every finished trial and a run started again skips them. Since a
trial is a pure function of its spec, serial, local and Dask runs give the same outcomes.

Local workers are supervised: one trial at a time each, and a trial that gives no result
within ``timeout`` seconds (a planner that never returns, a solver stuck in C++) has its
worker killed and is recorded as ``timeout``; a fresh worker takes the next trial. Idle workers
are kept for the process's next run with the same trial function and environment. A worker
that dies (a crash in native code) has its trial retried once on a fresh worker. A timeout
is not an outcome of the trial but of the machine: the store keeps it as retryable, and the
next run with the same store tries it again (``keep_timeouts`` makes it final).

Several collectors may share one store: before a trial is run, the store is asked whether
another process has stored it since this run started, and then its result is read instead.
"""

from __future__ import annotations

import collections
import math
import multiprocessing
import multiprocessing.connection
import os
import time
import traceback

from arplace_drake.config import WORKERS_PER_CORE
from arplace_drake.errors import ArplaceError, ConfigError, shown
from arplace_drake.progress import Progress
from arplace_drake.trials.cache import cacheable
from arplace_drake.trials.parking import park, parking_key, unpark
from arplace_drake.trials.runner import run_trial
from arplace_drake.trials.spec import Outcome, TrialResult, TrialSpec, timed_out
from arplace_drake.trials.store import lease_owner

# Seconds a trial may take in a local worker before it is stopped (physics trials take
# about 2 to 10 s on this project's machines).
DEFAULT_TIMEOUT = 300.0


def max_workers() -> int:
    """The most worker processes a run may start on this machine."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(workers) -> int:
    """The number of workers if it is 0 (one per core) to :func:`max_workers`; a ConfigError otherwise."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 0 <= workers <= max_workers():
        raise ConfigError(
            f"workers must be an integer from 0 (one per core) to {max_workers()} "
            f"({WORKERS_PER_CORE} per core), not {shown(workers)}"
        )
    return workers


def check_timeout(timeout) -> float | None:
    """A per-trial timeout: None (no limit) or a positive, finite number of seconds."""
    if timeout is None:
        return None
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not math.isfinite(timeout) or timeout <= 0:
        raise ConfigError(
            f"timeout must be a positive, finite number of seconds (or none for no limit), not {shown(timeout)}"
        )
    return float(timeout)


class ExecutorError(ArplaceError, RuntimeError):
    """A trial raised an error, or crashed its worker twice."""


def _quiet_drake() -> None:
    import logging

    logging.getLogger("drake").setLevel(logging.WARNING)


def _run_batch(specs: list[TrialSpec], trial_fn=run_trial) -> list[TrialResult]:
    _quiet_drake()
    return [trial_fn(s) for s in specs]


def _worker(conn, trial_fn) -> None:
    """A local worker: trials in, ("ok", result) or ("error", text) out, until None."""
    _quiet_drake()
    try:
        while True:
            spec = conn.recv()
            if spec is None:
                return
            try:
                reply = ("ok", trial_fn(spec))
            except Exception:
                reply = ("error", traceback.format_exc())
            conn.send(reply)
    except (EOFError, OSError):  # the supervisor is gone: nobody wants the result
        return


def run_trials(
    specs: list[TrialSpec],
    *,
    store=None,
    tag: str = "",
    workers: int = 0,
    dask: str | None = None,
    batch: int = 8,
    quiet: bool = True,
    stage: str = "trials",
    timeout: float | None = DEFAULT_TIMEOUT,
    keep_timeouts: bool = False,
    trial_fn=run_trial,
    cache=None,
) -> list[TrialResult]:
    """Runs specs (skipping those already in the store) and returns results in spec order.

    Args:
        specs: the trials.
        store: a :class:`arplace_drake.trials.store.TrialStore` to read done trials from and write
            new ones to; None keeps results in memory only.
        tag: the store's tag for these trials (e.g. the strategy).
        workers: 1 runs in this process (no timeout); 0 uses one worker process per core.
        dask: a Dask scheduler address, or "local" for a LocalCluster of ``workers``
            processes; None uses local workers. Dask retries a batch whose worker died.
        batch: specs per task sent to a Dask worker.
        quiet: no progress bar.
        stage: the progress bar's label.
        timeout: seconds a trial may run in a local worker before it is stopped and
            recorded as ``timeout``; None waits for ever.
        keep_timeouts: treat trials stored as ``timeout`` as done (by default they run again).
        trial_fn: the function that runs a trial (an importable top-level function; the
            default builds this project's runner once per process).
        cache: a trial cache (:func:`arplace_drake.trials.cache.open_trial_cache`): trials it holds
            are copied into ``store`` instead of being run, new results of cacheable trials go
            into it too.

    Raises:
        ExecutorError: a trial raised an error or crashed its worker twice; every trial
            finished before it is in the store.
    """
    for s in specs:
        s.validate()
    workers = check_workers(workers) or os.cpu_count() or 1
    timeout = check_timeout(timeout)
    results: dict[str, TrialResult] = {}
    ids = [s.trial_id for s in specs]  # each id once: it hashes the spec's JSON
    unique = dict(zip(ids, specs))
    if store is not None:
        for tid in store.done(list(unique), timeouts=keep_timeouts):
            results[tid] = store.get(tid)
    if cache is not None:
        hits = cache.done([t for t, s in unique.items() if t not in results and cacheable(s)])
        for tid in hits:
            results[tid] = cache.get(tid)
        if store is not None:
            store.add_many(((unique[t], results[t]) for t in hits), tag)
    by_id = {t: s for t, s in unique.items() if t not in results}
    todo = list(by_id.values())
    batches = [todo[i : i + batch] for i in range(0, len(todo), batch)]
    with Progress(stage, len(specs), unit="trials", quiet=quiet) as bar:
        bar.already = len(specs) - len(todo)
        bar.update(bar.already)

        def finish(batch_results):
            for r in batch_results:
                if store is not None:
                    store.add(by_id[r.trial_id], r, tag)
                if cache is not None and r.outcome != Outcome.TIMEOUT and cacheable(by_id[r.trial_id]):
                    cache.add(by_id[r.trial_id], r)
                results[r.trial_id] = r
            bar.update(len(batch_results))

        owner = lease_owner()
        lease = 2 * (timeout or DEFAULT_TIMEOUT) + 60.0

        def claim(spec: TrialSpec) -> str:
            """Whose a trial is: "run" (this run's), "done" or "wait".

            "done": another process stored it (its result is taken); "wait": another live
            collector on the store runs it now.
            """
            if store is None:
                return "run"
            state = store.claim(spec.trial_id, owner, lease, timeouts=keep_timeouts)
            if state == "done":
                results[spec.trial_id] = store.get(spec.trial_id)
                bar.update(1)
            return state

        try:
            if batches and dask is not None:
                _run_dask(batches, finish, dask, workers, trial_fn)
            elif workers == 1:
                _run_here(todo, finish, trial_fn, claim)
            elif todo:
                _run_local(todo, finish, workers, timeout, trial_fn, claim)
        finally:
            if store is not None:
                store.release(owner)
        counts: dict = {}
        for t in ids:
            counts[results[t].outcome.value] = counts.get(results[t].outcome.value, 0) + 1
        bar.summary = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    return [results[t] for t in ids]


# How often a collector looks again at trials another collector holds, seconds.
WAIT_POLL_SECONDS = 0.5


def _run_here(todo: list[TrialSpec], finish, trial_fn, claim) -> None:
    """Runs the trials in this process, those another collector holds last (waiting for them)."""
    queue = collections.deque(todo)
    waiting: list = []
    while queue or waiting:
        if not queue:
            time.sleep(WAIT_POLL_SECONDS)
            queue.extend(waiting)
            waiting.clear()
        spec = queue.popleft()
        state = claim(spec)
        if state == "run":
            finish([trial_fn(spec)])
        elif state == "wait":
            waiting.append(spec)


def _run_local(todo: list[TrialSpec], finish, workers: int, timeout: float | None, trial_fn, claim) -> None:
    """Supervised worker processes, one trial at a time each (see the module docstring).

    A trial another collector on the same store holds (``claim`` says "wait") is set aside and
    looked at again every WAIT_POLL_SECONDS: its result is taken when stored, or it is run here
    when the other collector's lease ends.
    """
    ctx = multiprocessing.get_context("spawn")
    queue = collections.deque(todo)
    waiting: list = []
    crashes: dict[str, int] = {}
    busy: dict = {}  # connection -> (process, spec, start time)
    idle: list = []

    key = parking_key(trial_fn)

    def start():
        if (worker := unpark(key)) is not None:
            return worker
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child, trial_fn), daemon=True)
        proc.start()
        child.close()
        return parent, proc

    def give(conn, proc):
        while queue:
            spec = queue.popleft()
            state = claim(spec)
            if state == "run":
                conn.send(spec)
                busy[conn] = (proc, spec, time.monotonic())
                return
            if state == "wait":
                waiting.append(spec)
        idle.append((conn, proc))

    def stop(conn, proc):
        proc.kill()
        proc.join()
        conn.close()

    try:
        for _ in range(min(workers, len(todo))):
            give(*start())
        while busy or waiting:
            if waiting and not queue:  # look again at what others hold, with the idle workers
                if not busy:
                    time.sleep(WAIT_POLL_SECONDS)
                queue.extend(waiting)
                waiting.clear()
                while idle and queue:
                    give(*idle.pop())
            wait = None
            if timeout is not None and busy:
                wait = max(0.0, min(t0 + timeout for _, _, t0 in busy.values()) - time.monotonic())
            if waiting:
                wait = WAIT_POLL_SECONDS if wait is None else min(wait, WAIT_POLL_SECONDS)
            for conn in multiprocessing.connection.wait(list(busy), timeout=wait):
                proc, spec, _ = busy.pop(conn)
                try:
                    kind, payload = conn.recv()
                except (EOFError, OSError):  # the worker died with the trial
                    stop(conn, proc)
                    crashes[spec.trial_id] = crashes.get(spec.trial_id, 0) + 1
                    if crashes[spec.trial_id] > 1:
                        raise ExecutorError(
                            f"trial {spec.trial_id} crashed its worker twice "
                            f"(exit code {proc.exitcode}); finished trials are stored"
                        ) from None
                    queue.appendleft(spec)
                    give(*start())
                    continue
                if kind == "error":
                    idle.append((conn, proc))  # shut down with the others below
                    cause = payload.strip().splitlines()[-1] if payload.strip() else "no message"
                    raise ExecutorError(
                        f"trial {spec.trial_id} raised {shown(cause, 300)}; finished trials are "
                        f"stored (traceback below, or run it with arplace trial):\n{payload}"
                    )
                finish([payload])
                give(conn, proc)
            if timeout is not None:
                now = time.monotonic()
                for conn, (proc, spec, t0) in list(busy.items()):
                    if now - t0 > timeout:
                        del busy[conn]
                        stop(conn, proc)
                        finish([timed_out(spec, timeout)])
                        give(*start())
    finally:
        for conn, (proc, _, _) in list(busy.items()):
            stop(conn, proc)
        park(key, idle, max_workers())


def _run_dask(batches, finish, address: str, workers: int, trial_fn) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ArplaceError("Dask is not installed: pip install 'arplace-drake[dask]'") from None
    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        # pure=False: a batch is a pure function, but Dask must not merge equal batches
        # submitted by different runs into one key that another client may have cancelled.
        futures = client.map(_run_batch, batches, trial_fn=trial_fn, pure=False, retries=3)
        for f in as_completed(futures):
            finish(f.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
