"""auv_model unit tests: the parameter sets and the model (the root conftest puts src/ first on sys.path)."""

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[3]         # repository root
CONFIG_DIR = REPO_ROOT / "config" / "vehicles"


@pytest.fixture(scope="session")
def nominal_params():
    from auv_model.params import load_params
    return load_params(CONFIG_DIR / "lauv_nominal.yaml")


@pytest.fixture(scope="session")
def vsim_params():
    from auv_model.params import load_params
    return load_params(CONFIG_DIR / "lauv_vsim.yaml")


@pytest.fixture(scope="session")
def model(nominal_params):
    from auv_model.lauv import LauvModel
    return LauvModel(nominal_params)
