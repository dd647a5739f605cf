"""MessageWriter writes the bag rosbags' own Writer.write writes, byte for byte."""
import random

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

from fleet_mission import recorder as rec
from fleet_mission.message_writer import MessageWriter, MessageWriterError

#: topic, type, the topic whose QoS its publishers offer (two offers alike, one other, one of two publishers)
TOPICS = [('/auv0/odom', 'nav_msgs/msg/Odometry', ['/auv0/odom']),
          ('/clock', 'rosgraph_msgs/msg/Clock', ['/clock']),
          ('/auv1/odom', 'nav_msgs/msg/Odometry', ['/auv1/odom']),
          ('/fleet/status', 'fleet_msgs/msg/FleetStatus', ['/fleet/status', '/tf_static'])]


def _messages(seed=3, count=6000):
    """(topic index, timestamp, data) with out-of-order stamps and sizes that cross chunk limits."""
    rng = random.Random(seed)
    return [(rng.randrange(len(TOPICS)), 10_000 + k * 1000 - rng.randrange(5000), rng.randbytes(rng.randrange(1, 900)))
            for k in range(count)]


def _bag(path, fast: bool, compressed: bool):
    typestore = rec.build_typestore()
    path.parent.mkdir()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    messages = MessageWriter(writer)
    offers = [[rec.to_bag_qos(rec.qos_for_topic(name)) for name in names] for _, _, names in TOPICS]
    if fast:
        connections = [messages.add_connection(t, m, typestore, qos) for (t, m, _), qos in zip(TOPICS, offers)]
    else:
        connections = [writer.add_connection(t, m, typestore=typestore, offered_qos_profiles=qos)
                       for (t, m, _), qos in zip(TOPICS, offers)]
    for index, stamp, data in _messages():
        (messages.write if fast else writer.write)(connections[index], stamp, data)
    chunks_closed_by_size = len(writer.storage.chunks)
    writer.close()
    return (path / f'{path.name}.mcap').read_bytes(), (path / 'metadata.yaml').read_text(), chunks_closed_by_size


@pytest.mark.parametrize('compressed', [False, True])
def test_the_same_bag_byte_for_byte_as_rosbags_writer(tmp_path, compressed):
    reference = _bag(tmp_path / 'reference' / 'bag', fast=False, compressed=compressed)
    fast = _bag(tmp_path / 'fast' / 'bag', fast=True, compressed=compressed)
    assert reference[2] >= 2                      # chunks closed on their size, and a last one
    assert fast[0] == reference[0]
    assert fast[1] == reference[1] and fast[2] == reference[2]


def test_a_topic_added_twice_is_refused(tmp_path):
    writer = Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    messages = MessageWriter(writer)
    messages.add_connection('/clock', 'rosgraph_msgs/msg/Clock', rec.build_typestore(), [])
    with pytest.raises(MessageWriterError, match='/clock: a connection exists already'):
        messages.add_connection('/clock', 'rosgraph_msgs/msg/Clock', rec.build_typestore(), [])
    writer.close()


def test_a_rosbags_writer_without_the_internals_is_refused_naming_them():
    class Bare:
        counts = {}
    with pytest.raises(MessageWriterError, match='McapWriter.channel_stats'):
        MessageWriter(Bare())
