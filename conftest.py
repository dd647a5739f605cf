"""Suite-wide pytest settings: Hypothesis profiles, so a failing property run can be reproduced.

HYPOTHESIS_PROFILE=ci (default): derandomized, the examples follow from each test's own source,
    so every run (and CI) tries the same ones and a failure comes back on the next run;
HYPOTHESIS_PROFILE=explore: random examples (pytest then prints the seed of a failing run;
    replay it with --hypothesis-seed=N);
HYPOTHESIS_PROFILE=mutation: derandomized, no example database (make mutation).
Each prints the reproduction blob of a failing example.
"""
import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

WORKSPACE = Path(__file__).resolve().parent


def _source_trees_first() -> None:
    """Unit tests import the packages from src/ (no install needed), and the workspace's test
    helpers (test/: the synthetic bag) from anywhere. In a full run this holds for the integration
    tests too; with colcon's symlink install, install/ points at these same files."""
    for package_dir in sorted((WORKSPACE / 'src').iterdir(), reverse=True):
        if (package_dir / package_dir.name / '__init__.py').is_file() and str(package_dir) not in sys.path:
            sys.path.insert(0, str(package_dir))
    if str(WORKSPACE / 'test') not in sys.path:
        sys.path.append(str(WORKSPACE / 'test'))


_source_trees_first()

settings.register_profile('ci', derandomize=True, print_blob=True)
settings.register_profile('explore', derandomize=False, print_blob=True)
settings.register_profile('mutation', derandomize=True, print_blob=True, database=None)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'ci'))


VEHICLE_FILES = WORKSPACE / 'config' / 'vehicles'


def lauv_model(name: str):
    """The LAUV model of config/vehicles/<name>.yaml (unit tests of any package)."""
    from auv_model.lauv import LauvModel
    from auv_model.params import load_params
    return LauvModel(load_params(VEHICLE_FILES / f'{name}.yaml'))


@pytest.fixture(scope='session')
def nominal_lauv():
    return lauv_model('lauv_nominal')


@pytest.fixture(scope='session')
def vsim_lauv():
    return lauv_model('lauv_vsim')
