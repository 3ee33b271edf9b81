"""The bad inputs and faults of the second reliability round (issue 19), one test per case.

Each case failed before its fix: the store path parsed as a URI, timeouts kept as failures,
a YAML alias bomb, a hang on equal timestamps, a map naming /dev/zero, Meshcat on every
interface, a PDM of NaN, zip bombs, unbounded workers, unchecked map sizes, non-atomic
outputs, unhelpful messages, silently accepted nonsense, and collectors repeating each other.
"""

import errno
import json
import os
import pathlib
import sqlite3
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from support import rewrite_npz

from arplace_drake import capability_map as cm
from arplace_drake import cli, files, humans
from arplace_drake.errors import ConfigError
from arplace_drake.learning.pdm import PdmError, PointDistributionModel
from arplace_drake.scenario import load_scenario
from arplace_drake.trials import Outcome, TrialResult, TrialSpec, TrialStore, TrialStoreError, run_trials
from arplace_drake.trials.executor import check_timeout, check_workers
from arplace_drake.yaml_io import load_yaml

PY = sys.executable


def _result(spec, outcome=Outcome.SUCCESS):
    return TrialResult(
        trial_id=spec.trial_id,
        outcome=outcome,
        cup_true=list(spec.cup_mean),
        cup_estimate=list(spec.cup_mean),
        base_pose=[*spec.base_goal, 0.0],
        timings={},
    )


def quick_trial(spec: TrialSpec) -> TrialResult:
    """A trial without Drake: succeeds on even seeds."""
    return _result(spec, Outcome.SUCCESS if spec.seed % 2 == 0 else Outcome.UNREACHABLE)


def _cli(capsys, *argv) -> tuple[int, str]:
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.err.strip()


def _argparse_error(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as e:
        cli.main([str(a) for a in argv])
    assert e.value.code == 2
    return capsys.readouterr().err


# 1. The store path is a path, not an SQLite URI.


@pytest.mark.parametrize("name", ["a?b.sqlite", "a#b.sqlite", "a%41.sqlite", "run#1/trials.sqlite"])
def test_store_paths_with_uri_characters_are_kept_as_they_are(tmp_path, name):
    spec = TrialSpec(seed=2)
    with TrialStore(tmp_path / name) as store:
        store.add(spec, quick_trial(spec))
    assert (tmp_path / name).is_file()
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file() and "sqlite" in p.name) == [
        pathlib.Path(name).name
    ]
    with TrialStore(tmp_path / name, readonly=True) as store:
        assert store.count() == 1
    # Two stores whose names differ after '?' are two files.
    with TrialStore(tmp_path / "a?c.sqlite") as other:
        assert other.count() == 0


# 2. Timeouts are retried by a later run, and never learnt from.


@pytest.mark.parametrize("value", [-1, 0, float("nan"), float("inf"), "10", True])
def test_bad_timeouts_are_refused(value):
    with pytest.raises(ConfigError, match="timeout must be a positive, finite number"):
        check_timeout(value)
    assert check_timeout(None) is None and check_timeout(1e-9) == 1e-9


@pytest.mark.parametrize("text, match", [("-1", "negative"), ("nan", "not a finite"), ("inf", "not a finite")])
def test_cli_refuses_bad_timeouts(capsys, tmp_path, text, match):
    err = _argparse_error(capsys, "collect", "--random", "2", "--store", tmp_path / "t.sqlite", "--timeout", text)
    assert match in err


def test_a_timeout_is_stored_as_retryable_and_replaced_by_the_next_run(tmp_path):
    specs = [TrialSpec(seed=s) for s in range(4)]
    with TrialStore(tmp_path / "t.sqlite") as store:
        store.add(specs[1], _result(specs[1], Outcome.TIMEOUT))  # a loaded machine's timeout
        store.add(specs[2], quick_trial(specs[2]))
        assert store.done([s.trial_id for s in specs]) == {specs[2].trial_id}
        assert store.done([s.trial_id for s in specs], timeouts=True) == {specs[1].trial_id, specs[2].trial_id}
        assert len(store.samples()[0]) == 1  # the timeout is not a sample
        kept = run_trials(specs, store=store, workers=1, keep_timeouts=True, trial_fn=quick_trial)
        assert kept[1].outcome == Outcome.TIMEOUT
        results = run_trials(specs, store=store, workers=1, trial_fn=quick_trial)
        assert [r.outcome for r in results] == [quick_trial(s).outcome for s in specs]
        assert store.get(specs[1].trial_id).outcome == Outcome.UNREACHABLE  # the row was replaced
        assert store.count() == 4 and len(store.samples()[0]) == 4
        assert not store.add(specs[2], _result(specs[2], Outcome.TIMEOUT))  # a result is never overwritten


def test_an_experiment_refuses_to_learn_from_timeouts(tmp_path, monkeypatch):
    from arplace_drake.experiments import common

    monkeypatch.setattr(common, "run_trials", lambda specs, **kw: [_result(s, Outcome.TIMEOUT) for s in specs])
    with pytest.raises(common.ExperimentError, match="run the same command again to retry"):
        common.run_stored([TrialSpec()], common.RunSettings(out_dir=tmp_path), "x")


# 3. YAML alias bombs.

# Anchors under private keys (Drake's templates, dropped after loading), then one alias.
BOMB = "\n".join(
    ["_a: &a [x, x, x, x, x, x, x, x, x, x]"]
    + [
        f"_{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]"
        for p, c in zip("abcdefghi", "bcdefghij")
    ]
    + ["cup: *j"]
)


def test_an_alias_bomb_is_refused_at_once_in_a_scenario_and_a_map_config(tmp_path):
    assert len(BOMB) < 700
    code = (
        "import sys; from arplace_drake.yaml_io import load_yaml; "
        "from arplace_drake.scenario import ArplaceScenario as Scenario; "
        "from arplace_drake.capability_map import CapabilityMapConfig\n"
        "for schema in (Scenario, CapabilityMapConfig):\n"
        "    try:\n        load_yaml(schema, data=sys.stdin.read() if schema is Scenario else BOMB)\n"
        "    except Exception as e:\n        print(type(e).__name__, str(e)[:200])\n"
    )
    p = subprocess.run(
        [PY, "-c", f"BOMB = {BOMB.replace('cup:', 'n_points:')!r}\n" + code],
        input=BOMB,
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = p.stdout.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("ConfigError") and "alias" in line for line in lines), p.stdout
    # Anchors used as Drake's templates still load.
    ok = "_t: &t {x: 0.1, y: -0.2}\ncup: *t\n"
    assert load_scenario(data=ok).cup.x == 0.1


def test_a_huge_value_is_not_echoed_whole_into_the_error():
    with pytest.raises(ConfigError) as e:
        load_scenario(data="arm: '" + "x" * 20_000_000 + "'")
    assert len(str(e.value)) < 300 and "arm" in str(e.value)


# 4. Human data with equal timestamps does not hang.


def test_equal_timestamps_are_refused_naming_the_row(tmp_path):
    rows = "".join(f"5.0,1,{i * 1e-4},0,0,0,0,1\n" for i in range(200_000))
    (tmp_path / "tracks.csv").write_text(",".join(humans.TRACK_COLUMNS) + "\n" + rows)
    p = subprocess.run(
        [
            PY,
            "-c",
            "import sys\nfrom arplace_drake.humans import load_tracks\n"
            "try:\n    load_tracks(sys.argv[1])\nexcept Exception as e:\n    print(e)\n",
            str(tmp_path / "tracks.csv"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "row 3, column time: person 1 is at 5 s again" in p.stdout


def test_stationary_segments_at_a_kilohertz_are_found():
    t = np.arange(0.0, 30.0, 0.001)
    xy = np.where((t > 10) & (t < 20), 0.0, (t - 15.0) * 0.5)  # walks, stands 10 s, walks
    tracks = np.column_stack([t, np.zeros_like(t), xy, np.zeros_like(t), np.zeros_like(t), np.zeros((len(t), 3))])
    (seg,) = humans.stationary_segments(tracks)
    assert seg.start == pytest.approx(10.0, abs=0.5) and seg.end == pytest.approx(20.0, abs=0.5)


# 5. A map's metadata cannot make the loader read what it should not.


def _map_with_model(path, small, arm_model):
    meta = {
        "format_version": cm.FORMAT_VERSION,
        "config": {**__import__("dataclasses").asdict(small.config), "arm_model": arm_model},
        "hash": small.hash,
        "build_seconds": 0.0,
        "extent": small._layout.extent,
    }
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("meta.npy", _npy(np.frombuffer(json.dumps(meta).encode(), np.uint8)))
        z.writestr("packed.npy", _npy(small._packed))


def _npy(a) -> bytes:
    import io

    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


@pytest.fixture(scope="module")
def tiny_map():
    return cm.build(cm.CapabilityMapConfig(voxel_size=0.2, n_points=20, n_rolls=4))


@pytest.mark.parametrize(
    "model, match",
    [
        ("/dev/zero", "outside the folders"),
        ("package://arplace/../../../etc/passwd", "leaves its package"),
        ("/etc/hostname", "outside the folders"),
        ("fifo", "not a regular file"),
    ],
)
def test_a_crafted_map_cannot_make_the_loader_read_a_device_a_fifo_or_another_folder(
    tmp_path, tiny_map, model, match, monkeypatch
):
    if model == "fifo":
        os.mkfifo(tmp_path / "arm.urdf")
        model = str(tmp_path / "arm.urdf")
        monkeypatch.chdir(tmp_path)  # the working folder is allowed
    _map_with_model(tmp_path / "m.npz", tiny_map, model)
    code = (
        "import sys; from arplace_drake.capability_map import CapabilityMap\n"
        "m = CapabilityMap.load(sys.argv[1], check_hash=False); print('info', m.info()['voxels'])\n"
        "try:\n    CapabilityMap.load(sys.argv[1])\nexcept Exception as e:\n    print(type(e).__name__, e)\n"
    )
    p = subprocess.run(
        [PY, "-c", code, str(tmp_path / "m.npz")], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert p.stdout.startswith("info 729"), p.stderr[-500:]  # information needs no model file
    assert "CapabilityMapError" in p.stdout and match in p.stdout, p.stdout


# 6. Meshcat listens on this machine only unless asked.


def test_meshcat_listens_on_localhost_only():
    import psutil

    from arplace_drake.viz.meshcat import MakeMeshcat

    meshcat = MakeMeshcat()
    ours = [
        c
        for c in psutil.Process().net_connections(kind="tcp")
        if c.status == "LISTEN" and c.laddr.port == meshcat.port()
    ]
    assert ours and all(c.laddr.ip in ("127.0.0.1", "::1") for c in ours), ours
    package = pathlib.Path(__file__).resolve().parents[1]
    for path in [*package.glob("arplace_drake/**/*.py"), *package.glob("systems/*.py"), *package.glob("scripts/*.py")]:
        assert "StartMeshcat(" not in path.read_text(), path  # every server goes through MakeMeshcat


# 7. A PDM of NaN, or of the wrong shapes, is refused.


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda a: a["W_"].__setitem__((0, 0), np.nan), "not all finite"),
        (lambda a: a["mean_"].__setitem__(0, np.inf), "not all finite"),
        (lambda a: a.__setitem__("mean_", a["mean_"][:5]), "inconsistent shapes"),
        (lambda a: a.__setitem__("P_", a["P_"].astype(np.int64)), "not all finite"),
    ],
)
def test_a_pdm_of_nan_or_wrong_shapes_is_refused(pdm_file, tmp_path, change, match):
    assert PointDistributionModel.load(pdm_file).predict([[0.0, -0.2]]).shape == (1, 20, 2)  # the valid one loads
    rewrite_npz(pdm_file, tmp_path / "bad.npz", change)
    with pytest.raises(PdmError, match=match):
        PointDistributionModel.load(tmp_path / "bad.npz")


# 8. Zip bombs are refused before they inflate.


def test_a_map_or_pdm_member_that_inflates_beyond_its_size_is_refused_before_inflating(tmp_path, tiny_map, pdm_file):
    path = tmp_path / "bomb.npz"
    tiny_map.save(tmp_path / "good.npz")
    with zipfile.ZipFile(tmp_path / "good.npz") as z:
        meta = z.read("meta.npy")
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("meta.npy", meta)
        z.writestr("packed.npy", b"\0" * 300_000_000)  # 300 MB of zeros, 300 KB on disk
    assert path.stat().st_size < 2_000_000
    with pytest.raises(cm.CapabilityMapError, match="inflates to 300000000 bytes"):
        cm.CapabilityMap.load(path, check_hash=False)
    with zipfile.ZipFile(pdm_file) as z:
        members = {n: z.read(n) for n in z.namelist()}
    with zipfile.ZipFile(tmp_path / "pdm_bomb.npz", "w", compression=zipfile.ZIP_DEFLATED) as z:
        for n, data in members.items():
            z.writestr(n, b"\0" * 300_000_000 if n == "W_.npy" else data)
    with pytest.raises(PdmError, match="inflates to"):
        PointDistributionModel.load(tmp_path / "pdm_bomb.npz")


# 9. Workers are bounded.


@pytest.mark.parametrize("value", ["1000", "-1", "two"])
def test_cli_refuses_unbounded_or_negative_workers(capsys, tmp_path, value):
    err = _argparse_error(capsys, "collect", "--random", "2", "--store", tmp_path / "t.sqlite", "--workers", value)
    assert "workers must be from 0" in err or "not an integer" in err
    with pytest.raises(ConfigError, match="workers must be an integer from 0"):
        check_workers(1000)


# 10. Map sizes are checked before anything is allocated; scratch chunks are small.


def test_a_map_too_large_to_build_is_refused_before_allocating(tmp_path):
    with pytest.raises(ConfigError, match="G frames"):
        cm.build_or_load(tmp_path / "m.npz", cm.CapabilityMapConfig(voxel_size=0.005))
    assert not (tmp_path / "m.npz.partial").exists()
    with pytest.raises(ConfigError, match="is a folder"):
        cm.build_or_load(tmp_path, cm.CapabilityMapConfig(voxel_size=0.2, n_points=20, n_rolls=4))
    assert list(tmp_path.iterdir()) == []


def test_scratch_chunks_are_packed_and_compressed(tmp_path):
    from arplace_drake.capability_map.chunks import ChunkStore

    bits = np.zeros((500, 200, 12), bool)
    bits[:, :50, :4] = True
    store = ChunkStore(tmp_path, "h")
    store.save(0, bits)
    (chunk,) = tmp_path.glob("chunk_*.npz")
    assert chunk.stat().st_size < bits.nbytes / 50
    ((first, back),) = store.load_all(500, 200 * 12)
    assert first == 0 and np.array_equal(back, bits)


# 11. Every artefact is written atomically; killed writers leave nothing for ever.


def test_a_killed_writers_temporary_file_is_removed_by_the_next_write(tmp_path):
    stale = tmp_path / ".capmap.npz.tmp999999999"  # no such process
    stale.write_bytes(b"half a map")
    live = tmp_path / f".capmap.npz.tmp{os.getpid()}x"
    files.atomic_write(tmp_path / "capmap.npz", b"map")
    assert not stale.exists() and (tmp_path / "capmap.npz").read_bytes() == b"map"
    assert not live.exists()


def test_a_full_disk_names_the_file_and_keeps_the_old_one(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    target.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(files.FileError, match=f"cannot write {target}: No space left on device"):
        files.atomic_write_text(target, "new")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_half_written_human_pair_is_simulated_again(tmp_path):
    config = humans.DemonstrationConfig(cup_positions=[[0.0, -0.2]], demos_per_position=3, random_seed=2)
    tracks, events = humans.load_or_simulate(tmp_path, config)
    (tmp_path / "events.csv").write_text(",".join(humans.EVENT_COLUMNS) + "\n")  # a pair that does not match
    again_tracks, again_events = humans.load_or_simulate(tmp_path, config)
    assert np.array_equal(again_tracks, tracks) and again_events == events
    assert json.loads((tmp_path / "manifest.json").read_text()).keys() == {"tracks.csv", "events.csv"}


# 12. Errors say what is wrong, and where.


def test_a_latin1_or_binary_file_is_named_in_the_error(tmp_path):
    (tmp_path / "s.yaml").write_bytes("cup: {x: 0.0}  # caf\xe9\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"s\.yaml is not UTF-8"):
        load_scenario(tmp_path / "s.yaml")
    (tmp_path / "tracks.csv").write_bytes(os.urandom(4000) + b"\xff\xfe")
    with pytest.raises(humans.HumanDataError, match=r"tracks\.csv"):
        humans.load_tracks(tmp_path / "tracks.csv")


def test_a_field_beyond_the_csv_limit_names_the_file_and_row(tmp_path):
    (tmp_path / "events.csv").write_text(
        ",".join(humans.EVENT_COLUMNS) + "\n1,c,picked_up,0,0\n" + '1,"' + "x" * 200_000 + '",picked_up,0,0\n'
    )
    with pytest.raises(humans.HumanDataError, match=r"events\.csv: row 3: not CSV"):
        humans.load_events(tmp_path / "events.csv")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["collect", "--random", "-5"], "must be at least 1"),
        (["collect", "--random", "3", "--seed", "-1"], "seeds are integers from 0"),
        (["collect", "--random", "3", "--rect", "nan", "0.6", "-1", "-0.2"], "not a finite number"),
        (["humans", "simulate", "--demos", "0"], "must be at least 1"),
        (["humans", "simulate", "--demos", "-3"], "must be at least 1"),
        (["capmap", "validate", "--samples", "0"], "must be at least 1"),
        (["trial", "--goal", "0", "inf"], "not a finite number"),
    ],
)
def test_cli_arguments_are_checked_by_kind(capsys, tmp_path, argv, match):
    assert match in _argparse_error(
        capsys, *argv, *(["--store", tmp_path / "t.sqlite"] if argv[0] == "collect" else [])
    )


def test_cli_refuses_an_empty_rect(capsys, tmp_path):
    code, err = _cli(
        capsys, "collect", "--random", "3", "--rect", "0.6", "-0.6", "-1", "-0.2", "--store", tmp_path / "t.sqlite"
    )
    assert code == 2 and "DX0 < DX1" in err


def test_a_spec_with_a_string_seed_names_the_key(tmp_path, capsys):
    (tmp_path / "specs.jsonl").write_text('{"seed": "7"}\n')
    code, err = _cli(capsys, "collect", "--specs", tmp_path / "specs.jsonl", "--store", tmp_path / "t.sqlite")
    assert code == 2 and "specs.jsonl:1: seed must be an integer, not '7'" in err
    assert TrialSpec.from_json('{"seed": 7}').seed == 7  # a valid one loads


def test_a_full_store_names_its_file_and_keeps_what_it_has(tmp_path):
    path = tmp_path / "t.sqlite"
    with TrialStore(path) as store:
        store.add(TrialSpec(seed=0), quick_trial(TrialSpec(seed=0)))
        store._db.execute(f"PRAGMA max_page_count = {store._db.execute('PRAGMA page_count').fetchone()[0]}")
        big = TrialSpec(seed=1)
        result = quick_trial(big)
        result.detail = "x" * 200_000
        with pytest.raises(TrialStoreError, match=f"cannot write trial .* to {path}.*full"):
            store.add(big, result)
        assert store.count() == 1


def test_a_store_on_a_read_only_disk_is_not_called_foreign(tmp_path, monkeypatch):
    path = tmp_path / "t.sqlite"
    TrialStore(path).close()
    real = sqlite3.connect
    # As on a read-only disk: SQLite opens the file, but cannot write it.
    monkeypatch.setattr(sqlite3, "connect", lambda target, **kw: real(target.replace("mode=rwc", "mode=ro"), **kw))
    with TrialStore(path) as store:
        with pytest.raises(TrialStoreError, match=f"to {path} .*readonly.*read-only") as e:
            store.add(TrialSpec(), quick_trial(TrialSpec()))
    assert "not a trial store" not in str(e.value)
    monkeypatch.setattr(
        sqlite3,
        "connect",
        lambda target, **kw: (_ for _ in ()).throw(sqlite3.OperationalError("attempt to write a readonly database")),
    )
    with pytest.raises(TrialStoreError, match="cannot write the trial store .* read-only"):
        TrialStore(path)


# 13. Nonsense is no longer accepted silently.


@pytest.mark.parametrize(
    "text, match",
    [
        ("cup: {x: 0.0, y: -0.2}\ncup: {x: 0.1, y: -0.2}\n", "key 'cup' is given twice"),
        (
            "robot_start: {x: 0.0, y: 0.0, theta: 0.0}",
            r"0.00 m from the table, but robot b21.s footprint reaches 0.26 m",
        ),
        (
            "robot_start: {x: 0.0, y: -0.5, theta: 0.0}",
            r"0.10 m from the table, but robot b21.s footprint reaches 0.26 m",
        ),
        ("table: {x: 1.0e+308, y: 0.0, yaw: 0.0}", "from the world's origin"),
    ],
)
def test_nonsense_scenarios_are_refused(text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(data=text)
    assert load_scenario(data="robot_start: {x: 0.0, y: -1.0, theta: 0.0}").robot_start.y == -1.0


def test_an_empty_scenario_file_is_refused(tmp_path):
    (tmp_path / "s.yaml").write_text("\n  \n")
    with pytest.raises(ConfigError, match=r"s\.yaml is empty"):
        load_scenario(tmp_path / "s.yaml")


def test_a_csv_with_a_byte_order_mark_loads(tmp_path):
    demo = humans.simulate(humans.DemonstrationConfig(cup_positions=[[0.0, -0.2]], demos_per_position=2))
    tp, ep = humans.write_demonstrations(demo, tmp_path)
    for p in (tp, ep):
        p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    assert np.allclose(humans.load_tracks(tp), humans.load_tracks(tp)) and len(humans.load_events(ep)) == 2


def test_a_valid_capability_map_config_file_loads(tmp_path):
    (tmp_path / "arm.yaml").write_text(
        "backend: drake\nvoxel_size: 0.1\nn_points: 50\nn_rolls: 8\narm_joints: [arm_joint1, arm_joint2]\n"
    )
    config = load_yaml(cm.CapabilityMapConfig, tmp_path / "arm.yaml")
    assert (config.backend, config.voxel_size, config.n_points, config.arm_joints) == (
        "drake",
        0.1,
        50,
        ["arm_joint1", "arm_joint2"],
    )


# 14. Two collectors on one store share the work.


def test_a_collector_skips_trials_another_process_stored_since_it_started(tmp_path):
    specs = [TrialSpec(seed=s) for s in range(10)]
    path = tmp_path / "t.sqlite"
    ran = []

    def racing(spec):
        ran.append(spec.seed)
        if spec.seed == 0:  # meanwhile, another collector stores 5..9
            with TrialStore(path) as other:
                for s in specs[5:]:
                    other.add(s, quick_trial(s))
        return quick_trial(spec)

    with TrialStore(path) as store:
        results = run_trials(specs, store=store, workers=1, trial_fn=racing)
        assert ran == [0, 1, 2, 3, 4] and store.count() == 10
    assert [r.outcome for r in results] == [quick_trial(s).outcome for s in specs]
