"""fleet_mission tests: isolated ROS graphs, process cleanup (the root conftest puts src/ first on sys.path)."""
import pytest

from fleet_mission.processes import ProcessGroup, reserve_domain_id, ros_environment


@pytest.fixture
def ros_env():
    """Environment of a ROS graph of this test alone (own domain id, localhost discovery)."""
    with reserve_domain_id() as reservation:
        yield ros_environment(reservation.domain_id)


@pytest.fixture
def procs(tmp_path, ros_env):
    """A ProcessGroup whose processes are all stopped when the test ends."""
    with ProcessGroup(tmp_path / 'logs', ros_env) as group:
        yield group
    leftovers = [p.name for p in group.processes if p.poll() is None]
    assert not leftovers, f'processes still running after cleanup: {leftovers}'


@pytest.fixture
def ros_context(ros_env, monkeypatch):
    """rclpy in the test process itself, on the test's domain, with a fresh Context."""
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
        rclpy.try_shutdown(context=context)
