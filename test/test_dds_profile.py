"""The local missions' Fast DDS profile (fleet_mission/dds/loopback_only.xml) is applied as written.

Its shared-memory queue (port_queue_capacity 4096, not Fast DDS's 512) is what lets a 200-vehicle
mission over several processes keep up (make bench, fleet200 grouped). Fast DDS skips a profile it
cannot parse and runs on its defaults without failing, so the test looks at what a participant
actually maps: its listening shared-memory port (/dev/shm/fastrtps_port<N>, sized by the queue's
capacity) is larger under the profile than the same participant's without it.

A process that sends many samples per step (dds_segment) gets the same profile with a larger
shared-memory segment; the segment it maps (/dev/shm/fastrtps_<id>) is checked the same way.
"""
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.ros

# A participant that lives long enough for its shared-memory ports to be read from /proc.
PARTICIPANT = "import rclpy, time; rclpy.init(); node = rclpy.create_node('shm_probe'); time.sleep(6)"


def shm_mappings(env, kind: str = 'port', count: int = 2) -> list:
    """Bytes of each /dev/shm mapping of a fresh rclpy participant: its ports (``/dev/shm/fastrtps_port*``)
    or its segment (``kind`` 'segment': ``/dev/shm/fastrtps_<id>``), once ``count`` of them are mapped."""
    proc = subprocess.Popen([sys.executable, '-c', PARTICIPANT], env=env)
    try:
        # Its discovery port is mapped first, its data port a moment later: wait for two.
        deadline, sizes = time.monotonic() + 20.0, []
        while len(sizes) < count and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            with open(f'/proc/{proc.pid}/maps') as maps:
                sizes = [_mapped_bytes(line) for line in maps if _is_kind(line, kind)]
        assert len(sizes) >= count, f'the participant mapped {len(sizes)} shared-memory {kind}(s), not {count}'
        return sizes
    finally:
        proc.kill()
        proc.wait()


def _is_kind(maps_line: str, kind: str) -> bool:
    path = maps_line.split()[-1]
    return path.startswith('/dev/shm/fastrtps_') and path.startswith('/dev/shm/fastrtps_port') == (kind == 'port')


def largest_shm_port_mapping(env) -> int:
    return max(shm_mappings(env))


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


def test_a_sender_given_a_larger_segment_maps_a_segment_of_that_size(tmp_path):
    from fleet_mission import dds_segment as segment
    from fleet_mission.processes import LOOPBACK_PROFILE, PROFILE_VARIABLES, reserve_domain_id, ros_environment
    size = segment.segment_bytes(segment.simulator_samples_per_step(200), 10)
    profile = segment.profile_with_segment(LOOPBACK_PROFILE, size, tmp_path / 'fastdds_fleet_sim.xml')
    with reserve_domain_id() as domain:
        plain = ros_environment(domain.domain_id)
        larger = {**plain, **{variable: str(profile) for variable in PROFILE_VARIABLES}}
        (plain_segment,), (larger_segment,) = shm_mappings(plain, 'segment', 1), shm_mappings(larger, 'segment', 1)
    # Fast DDS maps the segment with some bookkeeping on top of the size asked for.
    assert plain_segment < segment.MIB <= 16 * segment.MIB < size <= larger_segment < size + 4 * segment.MIB, \
        (plain_segment, larger_segment, size)
