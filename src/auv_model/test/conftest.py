"""Make ``auv_model`` importable from the source tree (no installation needed) and share fixtures."""

import sys
from pathlib import Path

import pytest

PKG_ROOT = Path(__file__).resolve().parents[1]          # src/auv_model
REPO_ROOT = Path(__file__).resolve().parents[3]         # repository root
CONFIG_DIR = REPO_ROOT / "config" / "vehicles"

if str(PKG_ROOT) not in sys.path:
    sys.path.insert(0, str(PKG_ROOT))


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
