"""The built workspace is what `ros2 run` and a user's Python expect (issue: toolchain)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXECUTABLES = {
    'auv_model': ['lauv_model_info'],
    'auv_fleet_sim': ['fleet_sim'],
    'hand_position_ctrl': ['hand_position_controller'],
    'nsb_controller': ['nsb_supervisor'],
    'fleet_mission': ['fleet_mission'],
}


def ament_prefixes():
    return [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


@pytest.mark.parametrize('package', sorted(EXECUTABLES) + ['fleet_msgs', 'fleet_common', 'fleet_comms'])
def test_package_registered_in_ament_index(package):
    hits = [p for p in ament_prefixes()
            if (p / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).exists()]
    assert hits, f'{package} is not in the ament index of AMENT_PREFIX_PATH'
    assert hits[0] == REPO / 'install' / package, hits


@pytest.mark.parametrize('package,executable',
                         [(p, e) for p, exes in sorted(EXECUTABLES.items()) for e in exes])
def test_executable_resolvable_like_ros2_run(package, executable):
    from fleet_mission.processes import find_executable
    path = Path(find_executable(package, executable))
    assert path == REPO / 'install' / package / 'lib' / package / executable
    assert os.access(path, os.X_OK)


def test_fleet_msgs_import_in_a_fresh_interpreter():
    code = ('from fleet_msgs.msg import ObstacleTrack, ObstacleTrackArray, FleetStatus, HandState;'
            'import fleet_msgs.msg as m;'
            'print(m.FleetStatus.__name__)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'FleetStatus'
