"""The local missions' Fast DDS profile (fleet_mission/dds/loopback_only.xml) is applied as written.

Its shared-memory queue (port_queue_capacity 4096, not Fast DDS's 512) is what lets a 200-vehicle
mission over several processes keep up (make bench, fleet200 grouped). Fast DDS skips a profile it
cannot parse and runs on its defaults without failing, so the test looks at what a participant
actually maps: its listening shared-memory port (/dev/shm/fastrtps_port<N>, sized by the queue's
capacity) is larger under the profile than the same participant's without it.
"""
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros

# A participant that lives long enough for its shared-memory ports to be read from /proc.
PARTICIPANT = "import rclpy, time; rclpy.init(); node = rclpy.create_node('shm_probe'); time.sleep(6)"


def largest_shm_port_mapping(env) -> int:
    """Bytes of the largest /dev/shm/fastrtps_port* mapping of a fresh rclpy participant."""
    proc = subprocess.Popen([sys.executable, '-c', PARTICIPANT], env=env)
    try:
        # Its discovery port is mapped first, its data port a moment later: wait for two.
        deadline, sizes = time.monotonic() + 20.0, []
        while len(sizes) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            with open(f'/proc/{proc.pid}/maps') as maps:
                sizes = [_mapped_bytes(line) for line in maps if 'fastrtps_port' in line]
        assert len(sizes) >= 2, f'the participant mapped {len(sizes)} shared-memory port(s), not 2'
        return max(sizes)
    finally:
        proc.kill()
        proc.wait()


def _mapped_bytes(maps_line: str) -> int:
    start, end = (int(address, 16) for address in maps_line.split()[0].split('-'))
    return end - start


def test_the_shared_memory_queue_of_the_local_profile_is_larger_than_fast_dds_default():
    from fleet_mission.processes import PROFILE_VARIABLES, reserve_domain_id, ros_environment
    with reserve_domain_id() as domain:
        ours = ros_environment(domain.domain_id)
        assert all(ours[variable].endswith('loopback_only.xml') for variable in PROFILE_VARIABLES)
        default = {key: value for key, value in ours.items() if key not in PROFILE_VARIABLES}
        with_profile, without = largest_shm_port_mapping(ours), largest_shm_port_mapping(default)
    # 512 slots map 52 KiB here, 4096 slots 124 KiB; a profile Fast DDS skipped maps the same as none.
    assert with_profile > 2 * without, (with_profile, without)
