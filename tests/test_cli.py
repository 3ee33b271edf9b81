"""The first hour of a new user: help with defaults and examples, version, quiet output, the map cache, interrupts."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from support import command_parsers

from arplace_drake import __version__
from arplace_drake.cli import build_parser

EXE = [sys.executable, "-m", "arplace_drake.cli"]


def test_every_command_shows_its_defaults_and_an_example():
    commands = list(command_parsers(build_parser()))
    assert len(commands) >= 18
    for path, sub in commands:
        text = sub.format_help()
        assert "examples:" in text, path
        for action in sub._actions:
            if (
                action.help
                and action.default not in (None, "", False)
                and not action.required
                and action.default != "==SUPPRESS=="
            ):
                assert "default" in action.help or "default" in sub._get_formatter()._get_help_string(action), (
                    path,
                    action.dest,
                )
            if action.option_strings and action.dest != "help":
                assert action.help, (path, action.dest)  # every option says what it is


def test_version_has_one_source():
    import pathlib
    import tomllib

    root = pathlib.Path(__file__).resolve().parents[1]
    p = subprocess.run(EXE + ["--version"], capture_output=True, text=True, check=True)
    assert p.stdout.strip() == f"arplace {__version__}"
    conf = tomllib.loads((root / "pyproject.toml").read_text())
    assert "version" not in conf["project"] and "version" in conf["project"]["dynamic"]
    assert f"<version>{__version__}</version>" in (root / "models" / "package.xml").read_text()


def test_output_is_quiet_by_default_and_verbose_on_request(tmp_path):
    store = tmp_path / "t.sqlite"
    args = ["collect", "--random", "4", "--store", str(store), "--workers", "1"]
    quiet = subprocess.run(EXE + args, capture_output=True, text=True, check=True)
    assert "Allocating contexts" not in quiet.stderr and "INFO" not in quiet.stderr
    assert quiet.stdout.startswith("4 trials (") and "{" not in quiet.stdout  # a sentence, not JSON
    again = subprocess.run(EXE + args, capture_output=True, text=True, check=True)
    assert "4 trials, all already stored" in again.stderr
    loud = subprocess.run(EXE + ["-v", *args, "--tag", "v", "--seed", "1"], capture_output=True, text=True, check=True)
    assert "INFO" in loud.stderr


def test_a_map_built_for_one_output_folder_is_copied_for_another(tmp_path):
    env = {**os.environ, "ARPLACE_CACHE_DIR": str(tmp_path / "cache")}
    small = ["--voxel-size", "0.2", "--points", "20", "--rolls", "4", "--json"]
    first = json.loads(
        subprocess.run(
            EXE + ["capmap", "build", "--out", str(tmp_path / "a" / "m.npz"), *small],
            capture_output=True,
            text=True,
            check=True,
            env=env,
        ).stdout
    )
    second = json.loads(
        subprocess.run(
            EXE + ["capmap", "build", "--out", str(tmp_path / "b" / "m.npz"), *small],
            capture_output=True,
            text=True,
            check=True,
            env=env,
        ).stdout
    )
    assert second["hash"] == first["hash"] and second["build_seconds"] == first["build_seconds"]
    assert (tmp_path / "a" / "m.npz").read_bytes() == (tmp_path / "b" / "m.npz").read_bytes()
    assert len(list((tmp_path / "cache" / "capmaps").glob("*.npz"))) == 1  # one map, keyed by its hash


def _stored(store) -> int:
    import sqlite3

    if not store.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=1) as c:
            return c.execute("select count(*) from trials").fetchone()[0]
    except sqlite3.Error:
        return 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_collection_says_what_it_kept(tmp_path, sig):
    store = tmp_path / "t.sqlite"
    p = subprocess.Popen(
        # Enough trials that the signal comes mid-way (a kinematic trial takes about 15 ms), none from the cache.
        EXE + ["collect", "--random", "4000", "--store", str(store), "--workers", "1", "--no-trial-cache"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A command run in the background (CI launched with &) inherits SIGINT ignored; a user's Ctrl-C is not.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 120
    while time.time() < deadline:
        time.sleep(1.0)
        if _stored(store):
            break
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted; everything finished so far is stored" in err and "run the same command again" in err
    from arplace_drake.trials import TrialStore

    with TrialStore(store) as s:
        assert 0 < s.count() < 4000
