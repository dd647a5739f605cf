"""The recorder: a real recorder process on the test's own ROS domain, read back with rosbags."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from fleet_mission import recorder as rec

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / 'test'))   # the suite's test helpers
from harness import flushed_messages, wait_for  # noqa: E402

RECORDER = [sys.executable, '-m', 'fleet_mission.recorder']


# --------------------------------------------------------------------------------------
# Without ROS processes
# --------------------------------------------------------------------------------------

def test_vehicle_topic_list_has_every_fleet_and_vehicle_topic():
    topics = rec.vehicle_topics(['auv0', 'auv1'])
    assert topics['/auv1/odom'] == 'nav_msgs/msg/Odometry'
    assert topics['/auv0/hand_state'] == 'fleet_msgs/msg/HandState'
    assert topics['/fleet/status'] == 'fleet_msgs/msg/FleetStatus'
    assert topics['/obstacles'] == 'fleet_msgs/msg/ObstacleTrackArray'
    assert len(topics) == len(rec.FLEET_TOPIC_TYPES) + 2 * len(rec.VEHICLE_TOPIC_TYPES)


def test_topic_arguments():
    topics = rec.parse_topic_args(['auv3/wrench_cmd', '/x:std_msgs/String', '/unknown'])
    assert topics == {'/auv3/wrench_cmd': 'geometry_msgs/msg/WrenchStamped',
                      '/x': 'std_msgs/msg/String', '/unknown': None}


def test_qos_per_topic():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    latched = rec.qos_for_topic('/obstacles')
    # Transient local like its publishers, but deep: the tracks come once a second of sim time,
    # tens of milliseconds apart in a fast lockstep mission.
    assert (latched.durability, latched.depth) == (DurabilityPolicy.TRANSIENT_LOCAL, rec.STATE_DEPTH)
    state = rec.qos_for_topic('/auv0/odom')
    assert state.reliability == ReliabilityPolicy.RELIABLE
    assert (state.durability, state.depth) == (DurabilityPolicy.VOLATILE, rec.STATE_DEPTH)
    # Topics with a publisher history are subscribed once their publishers are seen, matching them:
    # transient local only when every publisher offers it.
    from fleet_common.qos import LATCHED_QOS, STATE_PUB_QOS
    assert rec.adapted_qos([LATCHED_QOS]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert rec.adapted_qos([LATCHED_QOS, STATE_PUB_QOS]).durability == DurabilityPolicy.VOLATILE
    bag_qos = rec.to_bag_qos(latched)
    assert bag_qos.durability.name == 'TRANSIENT_LOCAL' and bag_qos.depth == rec.STATE_DEPTH


def test_typestore_has_fleet_msgs_with_rclpy_type_hashes(ros_context):
    """The RIHS01 hashes the typestore computes are those rclpy advertises."""
    from rclpy.node import Node
    typestore = rec.build_typestore()
    node = Node('hash_check', context=ros_context)
    try:
        for msgtype in ('fleet_msgs/msg/FleetStatus', 'fleet_msgs/msg/HandState',
                        'fleet_msgs/msg/ObstacleTrackArray', 'nav_msgs/msg/Odometry'):
            topic = '/hash_' + msgtype.split('/')[-1]
            node.create_publisher(rec.message_class(msgtype), topic, 1)
            (info,) = node.get_publishers_info_by_topic(topic)
            assert str(info.topic_type_hash) == typestore.hash_rihs01(msgtype), msgtype
    finally:
        node.destroy_node()


def test_refuses_an_existing_directory(tmp_path):
    result = subprocess.run(RECORDER + ['--out', str(tmp_path), '--topics', '/a'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert 'exists' in result.stderr


# --------------------------------------------------------------------------------------
# A real recorder process
# --------------------------------------------------------------------------------------


def _stamp(msg, t):
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    msg.header.frame_id = 'world_ned'


class _Publishers:
    """The fleet's topics published from the test process."""

    def __init__(self, context):
        from fleet_msgs.msg import FleetStatus, HandState, ObstacleTrack, ObstacleTrackArray
        from nav_msgs.msg import Odometry
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        self.types = dict(FleetStatus=FleetStatus, HandState=HandState, Odometry=Odometry,
                          ObstacleTrack=ObstacleTrack, ObstacleTrackArray=ObstacleTrackArray,
                          String=String)
        self.node = Node('test_publishers', context=context)
        self.odom = self.node.create_publisher(Odometry, '/auv0/odom', 10)
        self.hand = self.node.create_publisher(HandState, '/auv1/hand_state', 10)
        self.status = self.node.create_publisher(FleetStatus, '/fleet/status', 10)
        self.obstacles = self.node.create_publisher(ObstacleTrackArray, '/obstacles',
                                                    rec.qos_for_topic('/obstacles'))
        self.chatter = self.node.create_publisher(  # type found by discovery, best effort
            String, '/extra/chatter', QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def spin(self):
        self.executor.spin_once(timeout_sec=0.01)

    def publish_obstacles(self):
        msg = self.types['ObstacleTrackArray']()
        _stamp(msg, 0.0)
        track = self.types['ObstacleTrack']()
        _stamp(track, 0.0)
        track.id = 'rock'
        track.position_ned.x, track.position_ned.y = 40.0, -5.0
        track.radius_m, track.avoidance_radius_m = 3.0, 13.0
        msg.obstacles = [track]
        self.obstacles.publish(msg)

    def publish_odom(self, k):
        msg = self.types['Odometry']()
        _stamp(msg, 0.1 * k)
        msg.child_frame_id = 'auv0/base_link_frd'
        msg.pose.pose.position.x = float(k)
        msg.pose.pose.position.y = -2.0 * k
        msg.pose.pose.orientation.w = 1.0
        msg.twist.twist.angular.z = 0.01 * k
        self.odom.publish(msg)

    def publish_hand(self, k):
        msg = self.types['HandState']()
        _stamp(msg, 0.1 * k)
        msg.position_ned.x = 1.5 * k
        msg.thrust_n = 10.0
        msg.saturated = [k % 2 == 0, False, True]
        self.hand.publish(msg)

    def publish_status(self, k):
        msg = self.types['FleetStatus']()
        _stamp(msg, 0.1 * k)
        msg.vehicle_names = ['auv0', 'auv1']
        msg.xi = 0.5 * k
        msg.formation_error_m = 10.0 - k
        msg.formation_error_per_vehicle_m = [1.0, 2.0 * k]
        msg.colav_pair_first, msg.colav_pair_second = [0], [1]
        msg.colav_active = k >= 3
        msg.avoided_obstacle_id = 'rock' if k >= 4 else ''
        msg.avoidance_side = -1 if k >= 4 else 0
        msg.rejected_messages = 7
        self.status.publish(msg)

    def publish_chatter(self, k):
        msg = self.types['String']()
        msg.data = f'hello {k}'
        self.chatter.publish(msg)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def _acked(publisher, timeout_s=10.0):
    """Handshake for a reliable publisher: every matched reader has acknowledged what was sent.
    (Acknowledgements follow the writer's heartbeat, about every 3 s: once per topic, after its
    first message, which shows that both ends have matched; later messages are delivered.)"""
    from rclpy.duration import Duration
    assert publisher.wait_for_all_acked(Duration(seconds=timeout_s)), \
        f'{publisher.topic_name}: not acknowledged within {timeout_s} s'


def _wait_on_disk(bag, counts, spin=None, timeout_s=30):
    """Wait until the recorder has written at least `counts[topic]` messages of each topic."""
    deadline = time.monotonic() + timeout_s
    while True:
        have = {t: len(m) for t, m in flushed_messages(bag).items()}
        if all(have.get(t, 0) >= n for t, n in counts.items()):
            return have
        assert time.monotonic() < deadline, f'after {timeout_s} s on disk: {have}, waiting for {counts}'
        if spin is not None:
            spin()
        time.sleep(0.05)


def _chatter_on_disk(bag):
    typestore = rec.build_typestore()
    return [typestore.deserialize_cdr(data, 'std_msgs/msg/String').data
            for data in flushed_messages(bag).get('/extra/chatter', [])]


def _start_recorder(procs, bag, *extra):
    return procs.start('recorder', RECORDER + [
        '--out', str(bag), '--all-vehicle-topics', 'auv0', 'auv1', '--topics', '/extra/chatter',
        '--meta', 'scenario=unit-test', *extra])


def _read_bag(bag):
    from rosbags.rosbag2 import Reader
    typestore = rec.build_typestore()
    messages = {}
    with Reader(bag) as reader:
        connections = {c.topic: c for c in reader.connections}
        for connection, log_ns, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            messages.setdefault(connection.topic, []).append((log_ns, msg))
    return connections, messages


@pytest.mark.ros
def test_records_fleet_topics_and_closes_on_sigint(tmp_path, procs, ros_context):
    bag = tmp_path / 'bag'
    pubs = _Publishers(ros_context)
    try:
        pubs.publish_obstacles()  # latched: published before the recorder exists
        recorder = _start_recorder(procs, bag, '--flush-period', '0.2')
        for pub in (pubs.odom, pubs.hand, pubs.status, pubs.obstacles, pubs.chatter):
            wait_for(lambda p=pub: p.get_subscription_count() > 0, 30, pubs.spin,
                     f'the recorder to subscribe {pub.topic_name}')
            assert recorder.poll() is None, recorder.log_tail()
        # Best effort has no acknowledgement: a first message on disk shows the recorder's reader
        # has matched this publisher (probes sent before that are lost, those after are kept).
        probes = 0
        while not flushed_messages(bag).get('/extra/chatter'):
            assert probes < 300, 'no best-effort message reached the bag'
            pubs.chatter.publish(pubs.types['String'](data='probe'))
            probes += 1
            pubs.spin()
            time.sleep(0.1)
        wall_before = time.time_ns()
        for k in range(20):
            pubs.publish_odom(k)
            pubs.publish_hand(k)
            if k < 6:
                pubs.publish_status(k)
            pubs.publish_chatter(k)
            pubs.spin()
            if k == 0:
                for pub in (pubs.odom, pubs.hand, pubs.status):
                    _acked(pub)
        _wait_on_disk(bag, {'/auv0/odom': 20, '/auv1/hand_state': 20, '/fleet/status': 6, '/obstacles': 1},
                      pubs.spin)
        wait_for(lambda: _chatter_on_disk(bag)[-1:] == ['hello 19'], 30, pubs.spin, 'the last chatter on disk')
        wall_after = time.time_ns()
        hashes = {topic: str(pubs.node.get_publishers_info_by_topic(topic)[0].topic_type_hash)
                  for topic in ('/fleet/status', '/auv0/odom', '/auv1/hand_state', '/obstacles')}
    finally:
        pubs.close()
    assert procs.stop(recorder, timeout_s=10) == 0, recorder.log_tail()

    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['storage_identifier'] == 'mcap'
    assert metadata['version'] == 9
    assert metadata['custom_data']['scenario'] == 'unit-test'
    assert all(name.endswith('.mcap') for name in metadata['relative_file_paths'])
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in metadata['topics_with_message_count']}
    assert counts['/auv0/odom'] == 20 and counts['/auv1/hand_state'] == 20
    assert counts['/fleet/status'] == 6 and counts['/obstacles'] == 1
    chatter = _chatter_on_disk(bag)
    assert counts['/extra/chatter'] == len(chatter) and 1 <= len(chatter) - 20 <= probes
    assert chatter[-20:] == [f'hello {k}' for k in range(20)] and set(chatter[:-20]) == {'probe'}
    assert counts.get('/auv1/odom', 0) == 0  # subscribed, nothing published
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in metadata['topics_with_message_count']}
    assert qos['/obstacles'][0]['durability'] == 'transient_local'
    assert qos['/auv0/odom'][0]['reliability'] == 'reliable'
    assert qos['/extra/chatter'][0]['reliability'] == 'best_effort'

    connections, messages = _read_bag(bag)
    for topic, rclpy_hash in hashes.items():
        assert connections[topic].digest == rclpy_hash, topic
    assert connections['/fleet/status'].msgtype == 'fleet_msgs/msg/FleetStatus'
    assert connections['/extra/chatter'].msgtype == 'std_msgs/msg/String'

    odoms = messages['/auv0/odom']
    assert [round(m.pose.pose.position.x) for _, m in odoms] == list(range(20))
    log_times = [t for t, _ in odoms]
    assert log_times == sorted(log_times)
    assert wall_before <= log_times[0] and log_times[-1] <= wall_after  # wall receive time
    last_odom = odoms[-1][1]
    assert last_odom.header.stamp.sec == 1 and abs(last_odom.header.stamp.nanosec - 9e8) < 10
    assert last_odom.child_frame_id == 'auv0/base_link_frd'
    assert last_odom.pose.pose.position.y == pytest.approx(-38.0)
    assert last_odom.twist.twist.angular.z == pytest.approx(0.19)

    status = messages['/fleet/status'][5][1]
    assert list(status.vehicle_names) == ['auv0', 'auv1']
    assert status.xi == pytest.approx(2.5)
    assert status.formation_error_m == pytest.approx(5.0)
    assert list(status.formation_error_per_vehicle_m) == [1.0, 10.0]
    assert list(status.colav_pair_first) == [0] and list(status.colav_pair_second) == [1]
    assert status.colav_active and status.avoided_obstacle_id == 'rock'
    assert status.avoidance_side == -1 and status.rejected_messages == 7
    assert not messages['/fleet/status'][2][1].colav_active

    hand = messages['/auv1/hand_state'][4][1]
    assert hand.position_ned.x == pytest.approx(6.0)
    assert list(hand.saturated) == [True, False, True]
    (obstacles,) = [m for _, m in messages['/obstacles']]
    assert obstacles.obstacles[0].id == 'rock' and obstacles.obstacles[0].avoidance_radius_m == 13.0
    assert messages['/extra/chatter'][-1][1].data == 'hello 19'

    # Its chunks are zstd-compressed MCAP (the default --compression), and every chunk says so.
    from mcap.reader import make_reader
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        chunks = [index.compression for index in make_reader(stream).get_summary().chunk_indexes]
    assert chunks and set(chunks) == {'zstd'}
    assert metadata['compression_mode'] == ''       # not rosbag2 file/message compression

    # The bag carries its own definitions: readable without our typestore.
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/fleet/status']
        first = next(reader.messages(connections=conns))
        assert reader.deserialize(first[2], conns[0].msgtype).xi == 0.0


def _publish_once_subscribed(pubs, publisher, publish, count: int):
    """Once the recorder subscribes the topic, publish messages 0..count-1 (the first acknowledged)."""
    wait_for(lambda: publisher.get_subscription_count() > 0, 30, pubs.spin,
             f'the recorder to subscribe {publisher.topic_name}')
    for k in range(count):
        publish(k)
        pubs.spin()
        if k == 0:
            _acked(publisher)


@pytest.mark.ros
@pytest.mark.parametrize('executor', ['events', 'single'])
def test_bag_is_readable_after_sigterm(tmp_path, procs, ros_context, executor):
    bag = tmp_path / 'bag'
    pubs = _Publishers(ros_context)
    try:
        recorder = _start_recorder(procs, bag, '--executor', executor)
        _publish_once_subscribed(pubs, pubs.status, pubs.publish_status, 5)
        _wait_on_disk(bag, {'/fleet/status': 5}, pubs.spin)   # taken by the recorder, not just in flight
    finally:
        pubs.close()
    os.killpg(recorder.pid, signal.SIGTERM)
    assert recorder.popen.wait(15) == 0, recorder.log_tail()
    assert (bag / 'metadata.yaml').is_file()
    _, messages = _read_bag(bag)
    assert [m.xi for _, m in messages['/fleet/status']] == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert recorder.log_tail().strip() == ''  # silent on a non-tty when all goes well


@pytest.mark.ros
def test_chunks_reach_the_disk_while_recording(tmp_path, procs, ros_context):
    """Flushing: the MCAP file grows while the recorder runs, not only at close."""
    bag = tmp_path / 'bag'
    pubs = _Publishers(ros_context)
    try:
        recorder = _start_recorder(procs, bag)
        _publish_once_subscribed(pubs, pubs.odom, pubs.publish_odom, 50)
        # Every message readable from the file while the recorder still runs (bag not closed).
        _wait_on_disk(bag, {'/auv0/odom': 50}, pubs.spin, timeout_s=10)
        assert recorder.poll() is None and not (bag / 'metadata.yaml').exists()
    finally:
        pubs.close()
    assert procs.stop(recorder) == 0


@pytest.mark.ros
def test_adapts_to_a_publisher_with_another_qos(tmp_path, procs, ros_context):
    """A volatile publisher of a normally latched topic: the recorder re-subscribes to match."""
    from nav_msgs.msg import Path as PathMsg
    from rclpy.node import Node
    bag = tmp_path / 'bag'
    node = Node('volatile_path', context=ros_context)
    pub = node.create_publisher(PathMsg, '/fleet/path', 10)  # volatile, depth 10
    try:
        recorder = procs.start('recorder', RECORDER + ['--out', str(bag), '--topics', '/fleet/path'])
        # (matched only once the recorder re-subscribed with a compatible QoS)
        wait_for(lambda: pub.get_subscription_count() > 0, 30, what='the recorder to subscribe')
        empty_size = _mcap_size(bag)  # MCAP header only: connections are added at a first message

        def published_and_on_disk():
            msg = PathMsg()
            msg.header.frame_id = 'world_ned'
            pub.publish(msg)
            return _mcap_size(bag) > empty_size

        wait_for(published_and_on_disk, 20, what='the path on disk')
    finally:
        node.destroy_node()
    assert procs.stop(recorder) == 0
    assert 'incompatible QoS' in recorder.log_tail()  # a warning: shown on a non-tty
    _, messages = _read_bag(bag)
    assert messages['/fleet/path'] and messages['/fleet/path'][0][1].header.frame_id == 'world_ned'


def _mcap_size(bag):
    try:
        return (Path(bag) / 'bag.mcap').stat().st_size
    except OSError:
        return 0


@pytest.mark.parametrize('updates, reported', [
    # (topic, stamp) in arrival order -> what each update reports (None: no change)
    ([('/a', 1), ('/b', 2)], [None, 1]),                     # only once every topic has a stamp
    ([('/a', 1), ('/b', 2), ('/a', 3)], [None, 1, 2]),       # the oldest of the newest
    ([('/a', 1), ('/b', 1), ('/a', 1)], [None, 1, None]),    # a repeat moves nothing
    ([('/a', 5), ('/b', 5), ('/a', 4)], [None, 5, None]),    # an older stamp moves nothing
    ([('/a', 1), ('/c', 9), ('/b', None)], [None, None, None]),   # other topics, no stamp
    ([('/b', 2), ('/a', 2), ('/b', 3), ('/a', 4)], [None, 2, None, 3]),
])
def test_progress_is_the_oldest_newest_stamp_over_the_progress_topics(updates, reported):
    progress = rec.StreamProgress(['/a', 'b'])
    assert [progress.update(topic, stamp) for topic, stamp in updates] == reported


def test_progress_equals_the_minimum_recomputed_at_every_message():
    """The incremental minimum against the definition, on random lockstep-like arrival orders
    (each step's stamp on every topic, shuffled, with repeats, late stamps and foreign topics)."""
    import random
    rng = random.Random(7)
    topics = [f'/auv{k}/{s}' for k in range(6) for s in ('odom', 'hand_state')]
    for _ in range(20):
        progress, newest, reported = rec.StreamProgress(topics), {}, None
        for step in range(30):
            late = [(rng.choice(topics), rng.randrange(step * 100 + 1)) for _ in range(3)]
            arrivals = [(t, step * 100) for t in topics] + late + [('/other', step * 100)]
            rng.shuffle(arrivals)
            for topic, stamp in arrivals:
                got = progress.update(topic, stamp)
                if topic in topics:
                    newest[topic] = max(stamp, newest.get(topic, stamp))
                oldest = min(newest.values()) if len(newest) == len(topics) else None
                expected = oldest if oldest is not None and (reported is None or oldest > reported) else None
                assert got == expected
                reported = expected if expected is not None else reported


@pytest.mark.parametrize('seen,matched,asked', [
    (['reliable'], 1, False),               # every publisher seen at subscription is matched: no graph walk
    (['reliable', 'best_effort'], 2, False),
    (['reliable'], 2, True),                # another publisher came: ask
    (['reliable', 'best_effort'], 1, True),  # one is not matched (incompatible or gone): ask
    ([], 1, True),                          # none seen when subscribing
    (None, 1, True),                        # not asked when subscribing (latched topics, --topics)
])
def test_the_bag_takes_the_publishers_qos_seen_at_subscription_only_while_all_are_matched(seen, matched, asked):
    calls = []

    def ask():
        calls.append(1)
        return ['asked']
    assert rec.publishers_qos(seen, matched, ask) == (['asked'] if asked else seen)
    assert len(calls) == int(asked)
