import atexit
import logging
import os
import pathlib
import shutil
import tempfile

import pytest

logging.getLogger("drake").setLevel(logging.WARNING)
# The suite's capability maps are cached in a folder of its own, never in the user's cache
# (the commands the tests start inherit it).
os.environ["ARPLACE_CACHE_DIR"] = tempfile.mkdtemp(prefix="arplace-test-cache-")
# ... removed when this process ends (each xdist worker makes and removes its own).
atexit.register(shutil.rmtree, os.environ["ARPLACE_CACHE_DIR"], ignore_errors=True)
# numba's compiled code (code, not results) is kept across sessions and shared by the xdist
# workers and the commands they start: compiling the IK kernels afresh costs each process that
# first needs them about 40 CPU-seconds (numba checks each cached function against its source).
os.environ.setdefault(
    "NUMBA_CACHE_DIR", str(pathlib.Path(__file__).resolve().parent.parent / ".pytest_cache" / "numba")
)


@pytest.fixture(scope="session")
def scenario():
    from arplace_drake.scenario import load_scenario

    return load_scenario()


@pytest.fixture(scope="session")
def checker(scenario):
    from arplace_drake.scene import MakeCollisionChecker

    return MakeCollisionChecker(scenario)


@pytest.fixture(scope="module")
def pdm_file(tmp_path_factory):
    """A PDM file fitted on synthetic boundaries in front of the 12 training cups."""
    import numpy as np

    from arplace_drake.learning.pdm import PointDistributionModel
    from arplace_drake.table import training_tasks

    tasks = np.array(training_tasks())
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    bounds = [np.column_stack([0.3 * np.cos(ang), -0.55 + (0.1 - 0.3 * y) * np.sin(ang)]) for _, y in tasks]
    path = tmp_path_factory.mktemp("pdm") / "pdm.npz"
    PointDistributionModel().fit(bounds, tasks).save(path)
    return path


# `make test` runs the suite on two pytest-xdist workers, a file per worker at a time
# (--dist loadfile, so module fixtures are built once). Files are handed out in collection
# order; the longest go first so that none is left running alone at the end.
LONGEST_FIRST = (
    "test_demo.py",
    "test_executor_faults.py",
    "test_exploration.py",
    "test_task.py",
    "test_robot_import.py",
)


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
