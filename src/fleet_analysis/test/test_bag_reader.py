"""BagReader reads a bag as rosbags' AnyReader does, parsing each stored definition once."""

import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinition, MessageDefinitionFormat

from fleet_analysis.bag_reader import BagReader, BagTypeError, bag_typestore
from fleet_analysis.typestore import default_typestore
from synthetic_bag import write_synthetic_bag   # a workspace test helper (test/)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return write_synthetic_bag(default_typestore(), tmp_path_factory.mktemp('bag_reader') / 'bag', steps=40)


def test_the_messages_are_anyreaders(bag):
    with BagReader(bag) as ours, AnyReader([bag], default_typestore=default_typestore()) as theirs:
        assert [(c.topic, c.msgtype) for c in ours.connections] == \
            [(c.topic, c.msgtype) for c in theirs.connections]
        pairs = list(zip(ours.messages(), theirs.messages(), strict=True))
        assert len(pairs) > 100
        for (conn, log_ns, raw), (their_conn, their_log_ns, their_raw) in pairs:
            assert (conn.topic, log_ns, raw) == (their_conn.topic, their_log_ns, their_raw)
            mine, theirs_msg = ours.deserialize(raw, conn.msgtype), theirs.deserialize(raw, conn.msgtype)
            # equal field by field: each serializes back to the recorded bytes
            assert ours.typestore.serialize_cdr(mine, conn.msgtype) == raw
            assert theirs.typestore.serialize_cdr(theirs_msg, conn.msgtype) == raw
            assert type(mine).__name__ == type(theirs_msg).__name__


def test_each_distinct_definition_is_parsed_once(bag, monkeypatch):
    import rosbags.typesys
    parsed = []
    real = rosbags.typesys.get_types_from_msg

    def counting(text, name):
        parsed.append(name)
        return real(text, name)

    monkeypatch.setattr(rosbags.typesys, 'get_types_from_msg', counting)
    with BagReader(bag) as reader:
        connections = reader.connections
    distinct = {(c.msgtype, c.msgdef.data) for c in connections}
    assert len(connections) > len(distinct)              # several vehicles share each type
    assert sorted(parsed) == sorted(msgtype for msgtype, _ in distinct)


def test_a_definition_that_does_not_hash_to_the_recorded_digest_is_refused(bag):
    with BagReader(bag) as reader:
        connections = list(reader.connections)
    odom = next(c for c in connections if c.msgtype == 'nav_msgs/msg/Odometry')
    forged = odom._replace(digest='RIHS01_' + '0' * 64)
    with pytest.raises(BagTypeError, match='nav_msgs/msg/Odometry'):
        bag_typestore([*connections, forged])


def test_without_stored_definitions_the_installed_types_are_used(bag):
    with BagReader(bag) as reader:
        bare = [c._replace(msgdef=MessageDefinition(MessageDefinitionFormat.NONE, ''))
                for c in reader.connections]
    store = bag_typestore(bare)
    assert 'fleet_msgs/msg/HandState' in store.fielddefs and 'nav_msgs/msg/Odometry' in store.fielddefs
