"""Faults: hung trials, killed collections, killed Dask workers. Nothing is lost, nothing twice."""

import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from arplace_drake.trials import (
    ExecutorError,
    Outcome,
    TrialResult,
    TrialSpec,
    TrialStore,
    run_trial,
    run_trials,
    specs_around,
)
from arplace_drake.trials.parking import parked_cpu_seconds


def fake_trial(spec: TrialSpec) -> TrialResult:
    """A trial without Drake: succeeds on even seeds; seed 3 hangs, seed 5 raises."""
    if spec.seed == 3:
        time.sleep(3600)
    if spec.seed == 5:
        raise RuntimeError("a planner bug")
    return TrialResult(
        trial_id=spec.trial_id,
        outcome=Outcome.SUCCESS if spec.seed % 2 == 0 else Outcome.UNREACHABLE,
        cup_true=list(spec.cup_mean),
        cup_estimate=list(spec.cup_mean),
        base_pose=[*spec.base_goal, 0.0],
        timings={},
    )


def crash_once(spec: TrialSpec) -> TrialResult:
    """Kills its own worker the first time it sees seed 2 (a marker file remembers)."""
    marker = os.path.join(os.environ["ARPLACE_TEST_DIR"], f"crashed-{spec.seed}")
    if spec.seed == 2 and not os.path.exists(marker):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_trial(spec)


def slow_trial(spec: TrialSpec) -> TrialResult:
    time.sleep(0.15)
    return run_trial(spec)


def pid_trial(spec: TrialSpec) -> TrialResult:
    """fake_trial, telling which process ran it."""
    return dataclasses.replace(fake_trial(spec), detail=str(os.getpid()))


def _specs(seeds):
    return [TrialSpec(base_goal=[0.05 * (s % 7) - 0.15, -0.8], seed=s) for s in seeds]


def test_a_hung_trial_times_out_and_the_batch_goes_on(tmp_path):
    specs = _specs([0, 1, 2, 3, 4, 6, 7, 8])
    with TrialStore(tmp_path / "t.sqlite") as store:
        t0 = time.monotonic()
        results = run_trials(specs, store=store, workers=2, timeout=3.0, trial_fn=fake_trial)
        assert time.monotonic() - t0 < 60
        assert store.count() == len(specs)
        assert store.get(specs[3].trial_id).outcome == Outcome.TIMEOUT
    by_seed = {s.seed: r for s, r in zip(specs, results)}
    assert by_seed[3].outcome == Outcome.TIMEOUT and "3 s" in by_seed[3].detail
    assert by_seed[3].cup_true == list(specs[3].cup_mean)  # the trial's own first draw
    for s in specs:
        if s.seed != 3:
            assert by_seed[s.seed].same_outcome(fake_trial(s))


def test_a_trial_error_stops_the_run_but_keeps_what_finished(tmp_path):
    specs = _specs([0, 2, 4, 6, 5, 8])
    with TrialStore(tmp_path / "t.sqlite") as store:
        with pytest.raises(ExecutorError, match="a planner bug"):
            run_trials(specs, store=store, workers=2, timeout=30.0, trial_fn=fake_trial)
        done = store.done([s.trial_id for s in specs])
    assert specs[4].trial_id not in done and len(done) >= 1


def test_a_crashed_worker_is_replaced_and_its_trial_retried(tmp_path, monkeypatch):
    monkeypatch.setenv("ARPLACE_TEST_DIR", str(tmp_path))
    specs = _specs([0, 1, 2, 4, 6, 7])
    results = run_trials(specs, workers=2, timeout=30.0, trial_fn=crash_once)
    assert (tmp_path / "crashed-2").exists()
    assert all(r.same_outcome(fake_trial(s)) for s, r in zip(specs, results))


def test_idle_workers_serve_the_next_run_unless_the_environment_changed(monkeypatch):
    specs = _specs([0, 1, 2, 4, 6, 7, 8, 9])
    first = run_trials(specs, workers=2, timeout=30.0, trial_fn=pid_trial)
    again = run_trials(_specs([10, 11, 12, 13]), workers=2, timeout=30.0, trial_fn=pid_trial)
    pids = {r.detail for r in first}
    assert len(pids) == 2 and {r.detail for r in again} <= pids  # no worker started afresh
    assert [r.outcome for r in first] == [fake_trial(s).outcome for s in specs]
    # The parked workers' CPU is counted while they live (the stages' CPU-seconds include it).
    assert parked_cpu_seconds() > 0.05
    # A variable set since (a robot listed in ARPLACE_ROBOTS, say) reaches only a new worker.
    monkeypatch.setenv("ARPLACE_TEST_PARKING", "1")
    fresh = run_trials(_specs([14, 15]), workers=2, timeout=30.0, trial_fn=pid_trial)
    assert not {r.detail for r in fresh} & pids and str(os.getpid()) not in {r.detail for r in fresh}
    for pid in pids:  # ... and the workers of the old environment were shut down, not kept
        with pytest.raises(ProcessLookupError):
            os.kill(int(pid), 0)


def _collect_cmd(store, n):
    return [
        sys.executable,
        "-m",
        "arplace_drake.cli",
        "collect",
        "--random",
        str(n),
        "--cup",
        "0.0",
        "-0.2",
        "--rect",
        "-0.5",
        "0.4",
        "-0.95",
        "-0.6",
        "--seed",
        "4",
        "--store",
        str(store),
        "--workers",
        "2",
        "-q",
        "--json",
    ]


def _stored(path) -> int:
    import sqlite3

    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as db:
            return db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.Error:  # not created yet
        return 0


def test_collection_killed_20_times_ends_with_exactly_the_uninterrupted_trials(tmp_path):
    n = 400
    store_path = tmp_path / "killed.sqlite"
    rng = np.random.default_rng(0)
    kills, counts = 0, []
    while kills < 20:
        p = subprocess.Popen(
            _collect_cmd(store_path, n), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        # A random moment: during start-up (a quarter of the kills), or after 1 to 15 more
        # trials are stored, so that 20 kills cannot finish the collection on a fast machine.
        early, after = rng.random() < 0.25, int(rng.integers(1, 16))
        deadline, before = time.monotonic() + float(rng.uniform(0.2, 2.0)), _stored(store_path)
        while p.poll() is None:
            if (time.monotonic() > deadline) if early else (_stored(store_path) - before >= after):
                break
            time.sleep(0.02)
        assert p.poll() is None, "the collection finished before its 20th kill"
        os.killpg(p.pid, signal.SIGKILL)  # the CLI and its workers, as a dying node would
        p.wait()
        kills += 1
        counts.append(_stored(store_path))
    subprocess.run(_collect_cmd(store_path, n), check=True, capture_output=True)
    # The uninterrupted reference: the same command's specs, run here serially in memory.
    offsets = np.random.default_rng(4).uniform([-0.5, -0.95], [0.4, -0.6], size=(n, 2))
    specs = specs_around([0.0, -0.2], offsets, [4 * 1_000_003 + i for i in range(n)])
    reference = run_trials(specs, workers=1)
    with TrialStore(store_path) as store:
        assert store.count() == n  # none lost, none twice
        assert store.done([s.trial_id for s in specs]) == {s.trial_id for s in specs}
        assert all(store.get(s.trial_id).same_outcome(r) for s, r in zip(specs, reference))
    assert counts == sorted(counts) and 0 < counts[-1] < n  # progress kept across kills


def test_a_killed_dask_worker_has_its_trials_retried_with_the_same_results():
    distributed = pytest.importorskip("dask.distributed")
    specs = [
        TrialSpec(cup_cov=[0.0025, 0, 0, 0.0025], base_goal=[0.02 * (i % 20) - 0.2, -0.8], seed=i) for i in range(40)
    ]
    reference = run_trials(specs, workers=1)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        out = {}
        runner = threading.Thread(
            target=lambda: out.update(r=run_trials(specs, dask=cluster.scheduler_address, batch=2, trial_fn=slow_trial))
        )
        runner.start()
        deadline = time.monotonic() + 60
        while not client.run(lambda: True) and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(3.0)  # mid-run
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        os.kill(victim, signal.SIGKILL)
        runner.join(timeout=300)
        assert not runner.is_alive()
        assert victim not in client.run(os.getpid).values()  # it did die (the nanny replaced it)
    assert all(a.same_outcome(b) for a, b in zip(out["r"], reference))
