"""In-process delivery with real rclpy and Fast DDS: two participants in this test process.

The *container* context hosts nodes of ``in_process_class`` on one bus; the *outside* context is
another DDS participant, as ``ros2 topic echo`` or a node in another process would be. Each
message must reach each reader exactly once, whichever way it travels."""
import time

import pytest

pytestmark = pytest.mark.ros

TOPIC = '/in_process_test/chatter'


@pytest.fixture
def graph(ros_context):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from fleet_mission.in_process_bus import InProcessBus
    from fleet_mission.in_process_nodes import in_process_class, start_delivery

    bus = InProcessBus()
    contained = in_process_class(Node, bus)
    talker = contained('ipc_talker', context=ros_context)
    listener = contained('ipc_listener', context=ros_context)
    start_delivery(bus, talker)
    inside = EventsExecutor(context=ros_context)
    inside.add_node(talker), inside.add_node(listener)
    outside_context = rclpy.Context()
    rclpy.init(context=outside_context)
    stranger = rclpy.create_node('ipc_stranger', context=outside_context)
    outside = EventsExecutor(context=outside_context)
    outside.add_node(stranger)

    def spin_until(predicate, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not predicate():
            inside.spin_once(timeout_sec=0.01)
            outside.spin_once(timeout_sec=0.01)
        return predicate()
    yield {'bus': bus, 'talker': talker, 'listener': listener, 'stranger': stranger, 'spin_until': spin_until}
    for executor, nodes in ((inside, (talker, listener)), (outside, (stranger,))):
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
    rclpy.try_shutdown(context=outside_context)


def chatter(text):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    return serialize_message(String(data=text))


def subscribe(node, got, raw=True, qos=None):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    qos = qos or QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    return node.create_subscription(String, TOPIC, got.append, qos, raw=raw)


def publisher(node):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    return node.create_publisher(String, TOPIC, QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))


def publish_all(graph, pub, texts):
    for text in texts:
        pub.publish(chatter(text))
        graph['spin_until'](lambda: False, 0.02)   # what a running node does between two publishes


def test_inside_the_container_a_message_is_handed_over_once_and_the_graph_is_unchanged(graph):
    got = []
    subscribe(graph['listener'], got)
    pub = publisher(graph['talker'])
    assert graph['spin_until'](lambda: pub.get_subscription_count() == 1)
    texts = [f'm{i}' for i in range(20)]
    publish_all(graph, pub, texts)
    assert graph['spin_until'](lambda: len(got) >= 20)
    graph['spin_until'](lambda: False, 0.3)            # nothing else arrives (no DDS copy)
    assert got == [chatter(t) for t in texts]
    assert graph['bus'].delivered == 20
    route, = graph['bus'].routes(TOPIC)
    assert route.echoes_dropped == 0 and not route.echoes     # nothing was sent over DDS
    # The graph still shows the endpoints, as with plain nodes.
    assert graph['stranger'].count_subscribers(TOPIC) == 1 and graph['stranger'].count_publishers(TOPIC) == 1


def test_a_reader_outside_gets_every_message_and_the_inside_reader_no_second_copy(graph):
    inside_got, outside_got = [], []
    subscribe(graph['listener'], inside_got)
    subscribe(graph['stranger'], outside_got)
    pub = publisher(graph['talker'])
    assert graph['spin_until'](lambda: pub.get_subscription_count() == 2)
    time.sleep(0.15)     # older than the publisher's cached reader count
    texts = [f'm{i}' for i in range(20)]
    publish_all(graph, pub, texts)
    assert graph['spin_until'](lambda: len(outside_got) >= 20 and len(inside_got) >= 20)
    graph['spin_until'](lambda: False, 0.3)
    assert outside_got == [chatter(t) for t in texts]
    assert inside_got == [chatter(t) for t in texts]
    route, = graph['bus'].routes(TOPIC)
    assert route.echoes_dropped == 20


def test_a_message_from_outside_the_container_is_delivered_inside(graph):
    got = []
    subscribe(graph['listener'], got)
    publisher(graph['talker'])          # the topic has a publisher inside too
    foreign = publisher(graph['stranger'])
    assert graph['spin_until'](lambda: foreign.get_subscription_count() == 1)
    foreign.publish(chatter('from outside'))
    assert graph['spin_until'](lambda: got == [chatter('from outside')])


def test_a_typed_subscription_inside_is_left_to_dds_and_still_gets_every_message(graph):
    from std_msgs.msg import String
    typed, raw = [], []
    subscribe(graph['listener'], typed, raw=False)
    subscribe(graph['listener'], raw)
    pub = publisher(graph['talker'])
    assert graph['spin_until'](lambda: pub.get_subscription_count() == 2)
    time.sleep(0.15)
    publish_all(graph, pub, ['a', 'b', 'c'])
    pub.publish(String(data='d'))       # a typed message: the same bytes both ways
    assert graph['spin_until'](lambda: len(typed) >= 4 and len(raw) >= 4)
    graph['spin_until'](lambda: False, 0.3)
    assert [m.data for m in typed] == ['a', 'b', 'c', 'd']
    assert raw == [chatter(t) for t in 'abcd']


def test_a_transient_local_subscription_gets_the_last_message_from_dds_even_late(graph):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    from std_msgs.msg import String
    pub = graph['talker'].create_publisher(String, TOPIC, latched)
    pub.publish(chatter('latched'))
    got = []
    subscribe(graph['listener'], got, qos=latched)      # joins after the publish
    assert graph['spin_until'](lambda: got == [chatter('latched')])
    assert list(graph['bus'].routes(TOPIC)) == []


def test_a_destroyed_subscription_is_no_longer_served(graph):
    got = []
    subscription = subscribe(graph['listener'], got)
    pub = publisher(graph['talker'])
    assert graph['spin_until'](lambda: pub.get_subscription_count() == 1)
    publish_all(graph, pub, ['before'])
    assert graph['spin_until'](lambda: got == [chatter('before')])
    graph['listener'].destroy_subscription(subscription)
    assert list(graph['bus'].routes(TOPIC)) == []
    publish_all(graph, pub, ['after'])
    graph['spin_until'](lambda: False, 0.3)
    assert got == [chatter('before')]


def test_a_message_of_the_wrong_type_is_refused_as_by_rclpy(graph):
    from std_msgs.msg import Int32
    subscribe(graph['listener'], [])
    pub = publisher(graph['talker'])
    with pytest.raises(TypeError, match='Expected'):
        pub.publish(Int32(data=3))
