"""hand_position_ctrl unit tests: the root conftest's LAUV models under this package's names."""

import pytest


@pytest.fixture(scope="session")
def nominal_model(nominal_lauv):
    return nominal_lauv          # the root conftest's


@pytest.fixture(scope="session")
def vsim_model(vsim_lauv):
    return vsim_lauv          # the root conftest's
