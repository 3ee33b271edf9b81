"""Packaging: `python -m build` and `twine check --strict` run clean, and the wheel holds what the code loads."""

import os
import pathlib
import shutil
import subprocess
import sys
import tarfile
import zipfile

import pytest

from arplace_drake import __version__

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    if shutil.which("twine", path=str(pathlib.Path(sys.executable).parent)) is None:
        pytest.skip("twine is not installed (pip install -e '.[test]')")
    out = tmp_path_factory.mktemp("dist")
    src = out / "src"  # a copy, so that the build leaves no build/ or *.egg-info in the checkout
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "out", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".ruff_cache"
        ),
    )
    # The machine's PYTHONDONTWRITEBYTECODE makes setuptools warn about itself; it says nothing of the project.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    build = subprocess.run(
        [sys.executable, "-m", "build", "--outdir", str(out), str(src)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    return out, build.stdout + build.stderr


def test_build_is_clean_and_twine_accepts_it(dist):
    out, log = dist
    warnings = [line for line in log.splitlines() if "warning" in line.lower()]
    assert warnings == []
    files = sorted(str(p) for p in out.glob("arplace_drake-*"))
    assert [pathlib.Path(f).name for f in files] == [
        f"arplace_drake-{__version__}-py3-none-any.whl",
        f"arplace_drake-{__version__}.tar.gz",
    ]
    twine = pathlib.Path(sys.executable).parent / "twine"
    check = subprocess.run([str(twine), "check", "--strict", *files], capture_output=True, text=True)
    assert check.returncode == 0 and check.stdout.count("PASSED") == 2, check.stdout + check.stderr


def test_the_wheel_holds_the_models_robots_and_markers(dist):
    out, _ = dist
    names = set(zipfile.ZipFile(next(out.glob("*.whl"))).namelist())
    for robot in (ROOT / "models" / "robots").glob("*.yaml"):
        assert f"arplace_drake/models/robots/{robot.name}" in names
    for urdf in (ROOT / "models").glob("*.urdf"):
        assert f"arplace_drake/models/{urdf.name}" in names
    tasks = sorted((ROOT / "models" / "tasks").glob("*.*"))
    assert len(tasks) >= 12  # four task files and their models
    for f in tasks:
        assert f"arplace_drake/models/tasks/{f.name}" in names
    assert {
        "arplace_drake/py.typed",
        "arplace_drake/models/package.xml",
        "arplace_drake/systems/__init__.py",
        f"arplace_drake-{__version__}.dist-info/licenses/LICENSE",
    } <= names
    metadata = zipfile.ZipFile(next(out.glob("*.whl"))).read(f"arplace_drake-{__version__}.dist-info/METADATA")
    assert b"License-Expression: BSD-3-Clause" in metadata and b"Requires-Dist: contourpy" in metadata
    with tarfile.open(next(out.glob("*.tar.gz"))) as sdist:
        assert f"arplace_drake-{__version__}/LICENSE" in sdist.getnames()
