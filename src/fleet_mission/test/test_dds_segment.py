"""The shared-memory segment a local mission's sender gets (fleet_mission.dds_segment), ROS-free."""
import xml.etree.ElementTree as ET

import pytest

from fleet_mission import dds_segment as segment
from fleet_mission.processes import LOOPBACK_PROFILE

NS = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
MIB = segment.MIB


@pytest.mark.parametrize('samples, lag, expected', [
    (0, 10, segment.FAST_DDS_DEFAULT_SEGMENT_BYTES),               # nothing to send
    (7, 10, segment.FAST_DDS_DEFAULT_SEGMENT_BYTES),               # 3 vehicles' supervisor: the default holds it
    (10, 10, segment.FAST_DDS_DEFAULT_SEGMENT_BYTES),              # 10 x 12 x 4 KiB = 480 KiB, still the default
    (11, 10, MIB),                                                 # 528 KiB: whole MiB from there on
    (13, 10, MIB),                                                 # 3 vehicles' simulator
    (13, 0, segment.FAST_DDS_DEFAULT_SEGMENT_BYTES),               # no recorder to wait for
    (604, 10, 29 * MIB),                                           # 200 vehicles' simulator: 28.3 MiB, rounded up
    (604, 20, 52 * MIB),                                           # a recorder allowed to lag twice as far
])
def test_the_segment_holds_every_sample_a_lagging_recorder_may_still_read(samples, lag, expected):
    assert segment.segment_bytes(samples, lag) == expected


def test_the_segment_never_shrinks_when_a_sender_sends_more_or_the_recorder_lags_further():
    sizes = [segment.segment_bytes(samples, lag) for samples in range(0, 700, 7) for lag in (0, 5, 10)]
    by_samples = [segment.segment_bytes(samples, 10) for samples in range(0, 700, 7)]
    assert by_samples == sorted(by_samples) and min(sizes) == segment.FAST_DDS_DEFAULT_SEGMENT_BYTES


def test_the_samples_per_step_of_each_sender_count_its_per_vehicle_streams():
    assert segment.simulator_samples_per_step(200) == 604
    assert segment.supervisor_samples_per_step(200) == 203
    assert segment.controllers_samples_per_step(50) == 101


@pytest.mark.parametrize('samples, free, reserved, expected', [
    (7, 0, 0, (None, False)),                 # the default holds it: no room asked for
    (604, None, 0, (29 * MIB, False)),        # no /dev/shm to look at: not checked
    (604, 64 * MIB, 0, (29 * MIB, False)),    # Docker's default /dev/shm, nothing given yet
    (604, 64 * MIB, 7 * MIB, (None, True)),   # 57 MiB left after the others: less than twice 29
    (604, 58 * MIB, 0, (29 * MIB, False)),    # exactly twice: enough
    (604, 57 * MIB, 0, (None, True)),
    (203, 64 * MIB, 29 * MIB, (10 * MIB, False)),    # the supervisor after the simulator: 35 MiB left
])
def test_a_larger_segment_is_given_only_with_twice_its_size_free_beyond_the_others(samples, free, reserved,
                                                                                   expected):
    assert segment.larger_segment(samples, 10, free, reserved) == expected


def _shm_descriptor(path):
    descriptors = ET.parse(path).getroot().findall('.//dds:transport_descriptor', NS)
    return [d for d in descriptors if d.findtext('dds:type', namespaces=NS) == 'SHM'][0]


def test_the_written_profile_is_the_loopback_profile_with_the_segment_size_set(tmp_path):
    out = segment.profile_with_segment(LOOPBACK_PROFILE, 29 * MIB, tmp_path / 'params' / 'fastdds_fleet_sim.xml')
    shm = _shm_descriptor(out)
    assert shm.findtext('dds:segment_size', namespaces=NS) == str(29 * MIB)
    assert shm.findtext('dds:port_queue_capacity', namespaces=NS) == _shm_descriptor(
        LOOPBACK_PROFILE).findtext('dds:port_queue_capacity', namespaces=NS)
    # Everything else as in the loopback profile: the same elements in the same order, default namespace.
    tags = [e.tag for e in ET.parse(out).getroot().iter() if not e.tag.endswith('segment_size')]
    assert tags == [e.tag for e in ET.parse(LOOPBACK_PROFILE).getroot().iter()]
    assert 'fleet_mission (dds_segment): 29 MiB' in out.read_text()
    assert '<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">' in out.read_text()


def test_a_profile_that_has_a_segment_size_gets_it_replaced_not_doubled(tmp_path):
    first = segment.profile_with_segment(LOOPBACK_PROFILE, 8 * MIB, tmp_path / 'a.xml')
    second = segment.profile_with_segment(first, 16 * MIB, tmp_path / 'b.xml')
    sizes = _shm_descriptor(second).findall('dds:segment_size', NS)
    assert [s.text for s in sizes] == [str(16 * MIB)]


def test_a_profile_without_one_shared_memory_transport_is_refused_by_name(tmp_path):
    udp_only = tmp_path / 'udp.xml'
    udp_only.write_text(LOOPBACK_PROFILE.read_text().replace('<type>SHM</type>', '<type>UDPv4</type>'))
    with pytest.raises(ValueError, match=r'udp\.xml: 0 shared-memory transport descriptors'):
        segment.profile_with_segment(udp_only, MIB, tmp_path / 'out.xml')
