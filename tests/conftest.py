import logging
import os
import tempfile

import pytest

logging.getLogger("drake").setLevel(logging.WARNING)
# The suite's capability maps are cached in a folder of its own, never in the user's cache
# (the commands the tests start inherit it).
os.environ["ARPLACE_CACHE_DIR"] = tempfile.mkdtemp(prefix="arplace-test-cache-")


@pytest.fixture(scope="session")
def scenario():
    from arplace_drake.config import load_scenario
    return load_scenario()


@pytest.fixture(scope="session")
def checker(scenario):
    from arplace_drake.scene import MakeCollisionChecker
    return MakeCollisionChecker(scenario)
