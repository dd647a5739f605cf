"""Fixtures for integration tests that start real ROS 2 processes.

Every test that starts processes gets a ROS domain id of its own (reserved with a
lock file, so parallel test runs and missions on this machine never share a DDS
graph) and a ProcessGroup that stops every process it started, pass or fail.
"""
from pathlib import Path

import pytest

from fleet_mission.processes import reserve_domain_id, ros_environment

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = Path(__file__).resolve().parent / 'scripts'


@pytest.fixture
def ros_domain():
    with reserve_domain_id() as reservation:
        yield reservation.domain_id


@pytest.fixture
def ros_env(ros_domain):
    return ros_environment(ros_domain)


@pytest.fixture
def procs(tmp_path, ros_env):
    from harness import stopped_process_group
    with stopped_process_group(tmp_path / 'logs', ros_env) as group:
        yield group


@pytest.fixture
def ros_in_test(ros_env, monkeypatch):
    """Use rclpy inside the test process itself, on the test's own domain."""
    from fleet_mission.processes import PROFILE_VARIABLES
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', *PROFILE_VARIABLES):
        if key in ros_env:       # the loopback-only Fast DDS profile of local graphs, as the nodes have it
            monkeypatch.setenv(key, ros_env[key])
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        from harness import destroy_test_nodes
        destroy_test_nodes(context)
        rclpy.shutdown(context=context)
        context.destroy()
