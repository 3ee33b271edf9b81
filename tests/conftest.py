import logging

import pytest

logging.getLogger("drake").setLevel(logging.WARNING)


@pytest.fixture(scope="session")
def scenario():
    from arplace_drake.config import load_scenario
    return load_scenario()


@pytest.fixture(scope="session")
def checker(scenario):
    from arplace_drake.scene import MakeCollisionChecker
    return MakeCollisionChecker(scenario)
