"""The trial cache (arplace_drake.trials.cache): trials reused across output folders, stores the same either way."""

import json
import sqlite3
import subprocess
import sys

import pytest
from support import quick

from arplace_drake.trials import TrialSpec, TrialStore, run_trials
from arplace_drake.trials import cache as dut

CALLS = []


def counted(spec):
    CALLS.append(spec.trial_id)
    return quick(spec)


def _rows(path):
    with sqlite3.connect(path) as db:
        out = {}
        for tid, tag, outcome, result in db.execute("SELECT trial_id, tag, outcome, result FROM trials"):
            r = json.loads(result)
            r.pop("timings")
            out[tid] = (tag, outcome, r)
    return out


def test_a_second_output_folder_takes_its_trials_from_the_cache_and_ends_with_the_same_store(tmp_path):
    specs = [TrialSpec(seed=s) for s in range(12)] + [TrialSpec(seed=3)]  # one twice
    CALLS.clear()
    with dut.open_trial_cache(tmp_path / "cache") as cache:
        with TrialStore(tmp_path / "a.sqlite") as a:
            first = run_trials(specs, store=a, tag="t", workers=1, trial_fn=counted, cache=cache)
        assert len(CALLS) == 12
        CALLS.clear()
        with TrialStore(tmp_path / "b.sqlite") as b:
            second = run_trials(specs, store=b, tag="t", workers=1, trial_fn=counted, cache=cache)
        assert CALLS == []  # nothing ran again
    assert [r.same_outcome(s) for r, s in zip(first, second)] == [True] * 13
    assert _rows(tmp_path / "a.sqlite") == _rows(tmp_path / "b.sqlite")
    # Without the cache the same store results: the reference.
    with TrialStore(tmp_path / "c.sqlite") as c:
        run_trials(specs, store=c, tag="t", workers=1, trial_fn=counted)
    assert len(CALLS) == 12 and _rows(tmp_path / "c.sqlite") == _rows(tmp_path / "a.sqlite")


def test_a_users_robot_and_other_code_are_not_served_from_the_cache(tmp_path, monkeypatch):
    assert dut.cacheable(TrialSpec()) and dut.cacheable(TrialSpec(robot="ridgeback_panda", arm="arm"))
    assert not dut.cacheable(TrialSpec(robot=str(tmp_path / "mine.yaml")))
    first = dut.open_trial_cache(tmp_path)
    first.close()
    monkeypatch.setattr(dut, "trial_code_hash", lambda: "f" * 64)  # a change to the code
    other = dut.open_trial_cache(tmp_path)
    other.close()
    assert first.path != other.path and first.path.parent == other.path.parent == tmp_path / "trials"


_RUN_AND_LIST = """
import json, sys
from arplace_drake.trials import TrialSpec
from arplace_drake.trials.runner import run_trial
for judge in ("kinematic", "physics"):
    r = run_trial(TrialSpec(base_goal=[-0.19, -0.76], cup_mean=[0.0, -0.2], seed=0, judge=judge))
    assert r.outcome.value == "success", r
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] == "arplace_drake")))
"""


def test_the_code_hash_covers_every_module_a_trial_runs_and_not_the_experiments():
    # The oracle: the modules a fresh process has imported after running a successful trial with
    # each judge (the model package is hashed file by file).
    out = subprocess.run([sys.executable, "-c", _RUN_AND_LIST], capture_output=True, text=True, check=True)
    ran = set(json.loads(out.stdout)) - {"arplace_drake.models"}
    modules, third_party = dut.trial_modules()
    assert ran <= set(modules), ran - set(modules)
    assert {"arplace_drake.trials.judges", "arplace_drake.trials.physics", "arplace_drake.ik.solver"} <= ran
    assert {"pydrake", "ompl", "numpy"} <= third_party and "json" not in third_party
    for unrelated in ("arplace_drake.experiments.table2", "arplace_drake.cli.app", "arplace_drake.report"):
        assert unrelated not in modules  # an edit there keeps the cache
    h = dut.trial_code_hash()
    assert len(h) == 64 and h == dut.trial_code_hash()


def test_the_code_hash_changes_with_a_module_a_trial_runs_and_with_a_dependency(tmp_path, monkeypatch):
    source = tmp_path / "runner.py"
    source.write_text("x = 1\n")
    monkeypatch.setattr(dut, "trial_modules", lambda: ({"arplace_drake.trials.runner": source}, frozenset({"numpy"})))

    def digest():
        dut.trial_code_hash.cache_clear()
        return dut.trial_code_hash()

    first = digest()
    assert digest() == first
    source.write_text("x = 2\n")
    second = digest()
    assert second != first
    monkeypatch.setattr(dut, "_distribution_versions", lambda mods: ["numpy==0.0"])
    assert digest() != second
    dut.trial_code_hash.cache_clear()


@pytest.mark.parametrize("flag, ran", [([], 0), (["--no-trial-cache"], 6)])
def test_collect_into_a_new_store_reuses_the_cache_unless_told_not_to(tmp_path, flag, ran):
    base = [
        "collect",
        "--random",
        "6",
        "--seed",
        "11",
        "--workers",
        "1",
        "--cache-dir",
        str(tmp_path / "cache"),
        "--json",
    ]
    exe = [sys.executable, "-m", "arplace_drake.cli"]
    subprocess.run(exe + base + ["--store", str(tmp_path / "a.sqlite")], check=True, capture_output=True, timeout=600)
    p = subprocess.run(
        exe + ["-v"] + base + ["--store", str(tmp_path / "b.sqlite"), *flag],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    assert _rows(tmp_path / "a.sqlite") == _rows(tmp_path / "b.sqlite")
    # The runner is built only when a trial runs ("Allocating contexts" is Drake's first INFO line of it).
    assert ("Allocating contexts" in p.stderr) == bool(ran)


def test_numba_caches_into_the_cache_folder_and_keeps_a_users_choice(tmp_path):
    code = "import os, arplace_drake; print(os.environ.get('NUMBA_CACHE_DIR', ''))"
    env = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**env, "ARPLACE_CACHE_DIR": str(tmp_path / "c")},
    ).stdout.strip()
    assert out == str(tmp_path / "c" / "numba")
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**env, "ARPLACE_CACHE_DIR": str(tmp_path / "c"), "NUMBA_CACHE_DIR": "/mine"},
    ).stdout
    assert out.strip() == "/mine"
    (tmp_path / "file").write_text("x")  # a cache folder that cannot be: numba's own default
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**env, "ARPLACE_CACHE_DIR": str(tmp_path / "file")},
    ).stdout
    assert out.strip() == ""
