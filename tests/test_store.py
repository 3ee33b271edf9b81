"""The trial store: append-only, idempotent, refuses foreign files, survives SIGKILL."""

import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from arplace_drake.trials import TrialSpec
from arplace_drake.trials import store as dut
from arplace_drake.trials.executor import run_trials


def _specs(n, seed=0):
    import numpy as np

    rng = np.random.default_rng(seed)
    return [
        TrialSpec(base_goal=[float(rng.uniform(-0.4, 0.4)), float(rng.uniform(-1.1, -0.65))], seed=i) for i in range(n)
    ]


def test_add_get_done_and_duplicates(tmp_path):
    specs = _specs(6)
    with dut.TrialStore(tmp_path / "t.sqlite") as st:
        results = run_trials(specs, store=st, workers=1, tag="x")
        assert st.count() == 6 and st.count("x") == 6 and st.count("y") == 0
        assert not st.add(specs[0], results[0], "x")  # stored once
        assert st.done([s.trial_id for s in specs] + ["nope"]) == {s.trial_id for s in specs}
        assert st.get(specs[2].trial_id).same_outcome(results[2])
        xy, ok, cup = st.samples("x")
        assert xy.shape == (6, 2) and ok.sum() == sum(r.success for r in results)
    with dut.TrialStore(tmp_path / "t.sqlite", readonly=True) as st:
        assert st.count() == 6
        assert sum(st.outcomes().values()) == 6


def test_add_many_stores_what_add_stores_or_nothing(tmp_path):
    specs = _specs(5)
    results = run_trials(specs, workers=1)
    with dut.TrialStore(tmp_path / "one.sqlite") as one, dut.TrialStore(tmp_path / "many.sqlite") as many:
        for s, r in zip(specs, results):
            one.add(s, r, "x")
        many.add_many(zip(specs, results), "x")
        rows = "SELECT trial_id, tag, spec, outcome, result FROM trials ORDER BY trial_id"
        assert many._db.execute(rows).fetchall() == one._db.execute(rows).fetchall()
    # A pair that does not belong together rolls the whole batch back: nothing half-copied.
    with dut.TrialStore(tmp_path / "bad.sqlite") as bad:
        with pytest.raises(ValueError, match="not of this spec"):
            bad.add_many([(specs[0], results[0]), (specs[1], results[2])])
        assert bad.count() == 0
        bad.add(specs[0], results[0])  # and the store is usable after it
        assert bad.count() == 1


@pytest.mark.parametrize("content", ["random", "other_db", "text"])
def test_a_file_that_is_not_a_trial_store_is_refused_unchanged(tmp_path, content):
    p = tmp_path / "f.sqlite"
    if content == "random":
        p.write_bytes(os.urandom(4096))
    elif content == "text":
        p.write_text("trial_id,outcome\n")
    else:
        db = sqlite3.connect(p)
        db.execute("CREATE TABLE x (a)")
        db.commit()
        db.close()
    before = hashlib.sha256(p.read_bytes()).hexdigest()
    with pytest.raises(dut.TrialStoreError, match="is not a trial store"):
        dut.TrialStore(p)
    assert hashlib.sha256(p.read_bytes()).hexdigest() == before


def test_a_store_of_another_version_is_refused(tmp_path):
    p = tmp_path / "t.sqlite"
    dut.TrialStore(p).close()
    db = sqlite3.connect(p)
    db.execute("UPDATE meta SET value = '99' WHERE key = 'version'")
    db.commit()
    db.close()
    with pytest.raises(dut.TrialStoreError, match="version 99"):
        dut.TrialStore(p)


def test_collection_killed_with_sigkill_resumes_without_loss_or_duplicates(tmp_path):
    path = tmp_path / "t.sqlite"

    def cmd(store):
        return [
            sys.executable,
            "-m",
            "arplace_drake.cli",
            "collect",
            "--random",
            "60",
            "--store",
            str(store),
            "--workers",
            "1",
            "-q",
            "--rect",
            "-0.4",
            "0.4",
            "-0.9",
            "-0.4",
        ]

    proc = subprocess.Popen(cmd(path))
    deadline = time.time() + 120
    n = 0
    while time.time() < deadline:
        time.sleep(0.05)
        if path.exists():
            try:
                with dut.TrialStore(path, readonly=True) as st:
                    n = st.count()
            except dut.TrialStoreError:
                continue
            if n >= 10:
                break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with dut.TrialStore(path, readonly=True) as st:
        partial = st.count()
    assert 10 <= partial < 60
    subprocess.run(cmd(path), check=True)
    ref = tmp_path / "ref.sqlite"
    subprocess.run(cmd(ref), check=True)
    rows = {}
    for p in (path, ref):
        db = sqlite3.connect(p)
        rows[p] = sorted(db.execute("SELECT trial_id, outcome, cup_true_x, cup_true_y FROM trials").fetchall())
        db.close()
    assert len(rows[path]) == 60 and rows[path] == rows[ref]


def test_queries_at_10000_trials_return_what_was_stored(tmp_path):
    import numpy as np

    from arplace_drake.trials import Outcome, TrialResult

    rng = np.random.default_rng(1)
    cups = [[0.1 * (k % 4) - 0.15, -0.1 * (k // 4) - 0.1] for k in range(12)]
    truth = []
    with dut.TrialStore(tmp_path / "big.sqlite") as st:
        for i in range(10_000):
            cup = cups[i % 12]
            spec = TrialSpec(cup_mean=cup, base_goal=[float(rng.uniform(-0.5, 0.5)), -0.8], seed=i)
            ok = bool(rng.random() < 0.3)
            st.add(
                spec,
                TrialResult(
                    trial_id=spec.trial_id,
                    outcome=Outcome.SUCCESS if ok else Outcome.UNREACHABLE,
                    cup_true=cup,
                    cup_estimate=cup,
                    base_pose=[*spec.base_goal, 1.0],
                    timings={},
                ),
                "big",
            )
            truth.append((spec.trial_id, cup, spec.base_goal, ok))
    with dut.TrialStore(tmp_path / "big.sqlite", readonly=True) as st:
        assert st.count() == 10_000 and st.done([t[0] for t in truth]) == {t[0] for t in truth}
        xy, ok, cm = st.samples("big", cups[5])
        mine = [t for t in truth if t[1] == cups[5]]
        np.testing.assert_allclose(xy, [t[2] for t in mine])  # insertion order kept
        np.testing.assert_array_equal(ok, [t[3] for t in mine])
        assert st.outcomes("big") == {"success": sum(t[3] for t in truth), "unreachable": sum(not t[3] for t in truth)}
