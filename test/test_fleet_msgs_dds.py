"""fleet_msgs crosses DDS between two separate processes intact (issue: toolchain)."""
import subprocess

import pytest

from harness import script

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('count', [0, 1, 3])
def test_obstacle_tracks_cross_processes(procs, ros_env, count):
    sender = procs.start('sender', script('obstacle_sender.py') + [str(count)])
    checker = subprocess.run(script('obstacle_checker.py') + [str(count)], env=ros_env,
                             capture_output=True, text=True, timeout=60)
    assert sender.poll() is None, f'sender died: {sender.log_tail()}'
    assert checker.returncode == 0, checker.stdout + checker.stderr


def test_checker_detects_wrong_content(procs, ros_env):
    """The receiving check can fail: it expects 2 tracks, the sender sends 1."""
    procs.start('sender', script('obstacle_sender.py') + ['1'])
    checker = subprocess.run(script('obstacle_checker.py') + ['2'], env=ros_env,
                             capture_output=True, text=True, timeout=60)
    assert checker.returncode == 1, checker.stdout + checker.stderr


def test_other_domain_does_not_see_the_message(procs, ros_env):
    """Isolation: a receiver on another domain id gets nothing."""
    from fleet_mission.processes import reserve_domain_id, ros_environment
    procs.start('sender', script('obstacle_sender.py') + ['1'])
    with reserve_domain_id() as other:
        env = ros_environment(other.domain_id)
        checker = subprocess.run(script('obstacle_checker.py') + ['1', '5'], env=env,
                                 capture_output=True, text=True, timeout=60,
                                 )
    assert checker.returncode == 3, checker.stdout + checker.stderr
