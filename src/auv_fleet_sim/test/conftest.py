"""auv_fleet_sim unit tests (the root conftest puts the source trees first on sys.path)."""

import pytest


@pytest.fixture(scope="session")
def model(nominal_lauv):
    return nominal_lauv          # the root conftest's
