"""Make ``hand_position_ctrl`` and ``auv_model`` importable from the source tree; shared fixtures."""

import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]               # src/
CONFIG_DIR = SRC.parent / "config" / "vehicles"

for pkg in ("auv_model", "hand_position_ctrl"):
    path = str(SRC / pkg)
    if path not in sys.path:
        sys.path.insert(0, path)


@pytest.fixture(scope="session")
def nominal_model():
    from auv_model.lauv import LauvModel
    from auv_model.params import load_params
    return LauvModel(load_params(CONFIG_DIR / "lauv_nominal.yaml"))


@pytest.fixture(scope="session")
def vsim_model():
    from auv_model.lauv import LauvModel
    from auv_model.params import load_params
    return LauvModel(load_params(CONFIG_DIR / "lauv_vsim.yaml"))
