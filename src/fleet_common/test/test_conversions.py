"""Message <-> array conversions round-trip exactly, with frames and stamps."""
import math
import struct

import numpy as np
import pytest

from fleet_common import conversions as cv

RNG = np.random.default_rng(7)


def unit_quaternion():
    q = RNG.normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize('t_ns', [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012])
def test_stamp_round_trip(t_ns):
    assert cv.stamp_to_ns(cv.ns_to_stamp(t_ns)) == t_ns


def test_odometry_round_trip():
    eta, q, nu, omega = RNG.normal(size=3) * 100, unit_quaternion(), RNG.normal(size=3), RNG.normal(size=3)
    msg = cv.arrays_to_odometry('auv2', 5_100_000_000, eta, q, nu, omega)
    assert msg.header.frame_id == 'world_ned'
    assert msg.child_frame_id == 'auv2/base_link_frd'
    assert cv.stamp_to_ns(msg.header.stamp) == 5_100_000_000
    for got, want in zip(cv.odometry_to_arrays(msg), (eta, q, nu, omega)):
        np.testing.assert_array_equal(got, want)


def test_quaternion_order_is_wxyz_in_arrays_and_xyzw_in_message():
    msg = cv.arrays_to_odometry('auv0', 0, np.zeros(3), np.array([0.1, 0.2, 0.3, 0.4]), np.zeros(3), np.zeros(3))
    o = msg.pose.pose.orientation
    assert (o.w, o.x, o.y, o.z) == (0.1, 0.2, 0.3, 0.4)


def test_twist_round_trip():
    nu_r, omega = RNG.normal(size=3), RNG.normal(size=3)
    msg = cv.arrays_to_twist('auv1', 42, nu_r, omega)
    assert msg.header.frame_id == 'auv1/base_link_frd'
    got = cv.twist_to_arrays(msg)
    np.testing.assert_array_equal(got[0], nu_r)
    np.testing.assert_array_equal(got[1], omega)


def test_wrench_round_trip_keeps_actuated_inputs():
    tau = np.array([7.5, -1.25, 0.5])
    msg = cv.arrays_to_wrench('auv0', 10, tau, side_force_body=(0.3, -0.2))
    force, torque = cv.wrench_to_arrays(msg)
    np.testing.assert_array_equal(cv.tau_from_wrench(force, torque), tau)
    assert torque[0] == 0.0 and tuple(force[1:]) == (0.3, -0.2)
    assert msg.header.frame_id == 'auv0/base_link_frd'


def test_accel_round_trip():
    mu = RNG.normal(size=3)
    msg = cv.array_to_accel(77, mu)
    assert msg.header.frame_id == 'world_ned'
    np.testing.assert_array_equal(cv.accel_to_array(msg), mu)


@pytest.mark.parametrize('count', [0, 1, 5])
def test_obstacles_round_trip(count):
    ids = [f'o{k}' for k in range(count)]
    rows = RNG.normal(size=(count, 8))
    msg = cv.array_to_obstacles(3, ids, rows)
    assert msg.header.frame_id == 'world_ned'
    got_ids, got_rows = cv.obstacles_to_array(msg)
    assert got_ids == ids
    assert got_rows.shape == (count, 8)
    np.testing.assert_array_equal(got_rows, rows)


# ------------------------------------------------------------------ serialized (raw) form vs rclpy
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from fleet_common.cdr import CdrError  # noqa: E402
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402

VEHICLES = ['auv0', 'a', 'vehicle_with_a_long_name_12']


@pytest.mark.parametrize('t_ns', [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012, 2**31 * 1_000_000_000 - 1])
def test_clock_cdr_is_what_rclpy_serializes(t_ns):
    from rosgraph_msgs.msg import Clock
    assert cv.clock_cdr(t_ns) == serialize_message(Clock(clock=cv.ns_to_stamp(t_ns)))
    assert cv.stamp_to_ns(deserialize_message(cv.clock_cdr(t_ns), Clock).clock) == t_ns
    assert cv.clock_from_cdr(cv.clock_cdr(t_ns)) == t_ns


def test_clock_from_cdr_reads_big_endian_and_refuses_what_is_no_clock():
    assert cv.clock_from_cdr(b'\x00\x00\x00\x00' + struct.pack('>iI', 7, 5)) == 7_000_000_005
    for data, words in ((b'', '0 bytes, encapsulation none'), (cv.clock_cdr(1)[:11], '11 bytes'),
                        (b'\x00\x07\x00\x00' + bytes(8), 'encapsulation 0007')):
        with pytest.raises(CdrError, match=words):
            cv.clock_from_cdr(data)


@pytest.mark.parametrize('vehicle', VEHICLES)
def test_odometry_encoder_is_what_rclpy_deserializes(vehicle):
    eta, q, nu, omega = RNG.normal(size=3) * 100, unit_quaternion(), RNG.normal(size=3), RNG.normal(size=3)
    data = cv.OdometryEncoder(vehicle).encode(5_100_000_007, eta, q, nu, omega)
    msg = deserialize_message(data, Odometry)
    assert msg.header.frame_id == 'world_ned' and msg.child_frame_id == f'{vehicle}/base_link_frd'
    assert cv.stamp_to_ns(msg.header.stamp) == 5_100_000_007
    for got, want in zip(cv.odometry_to_arrays(msg), (eta, q, nu, omega)):
        np.testing.assert_array_equal(got, want)
    assert not np.any(msg.pose.covariance) and not np.any(msg.twist.covariance)


@pytest.mark.parametrize('vehicle', VEHICLES)
def test_odometry_from_cdr_reads_what_rclpy_serializes(vehicle):
    eta, q, nu, omega = RNG.normal(size=3), unit_quaternion(), RNG.normal(size=3), RNG.normal(size=3)
    msg = cv.arrays_to_odometry(vehicle, 123_456_789_012, eta, q, nu, omega)
    msg.pose.covariance[:] = RNG.normal(size=36)    # covariances sit between the fields we read
    msg.twist.covariance[:] = RNG.normal(size=36)
    t_ns, frame, child, *arrays = cv.odometry_from_cdr(serialize_message(msg))
    assert (t_ns, frame, child) == (123_456_789_012, 'world_ned', f'{vehicle}/base_link_frd')
    for got, want in zip(arrays, (eta, q, nu, omega)):
        np.testing.assert_array_equal(got, want)


def typed_vector_pair(msg_type, frame, first, second):
    msg = msg_type()
    msg.header.stamp = cv.ns_to_stamp(42_000_000_001)
    msg.header.frame_id = frame
    a, b = {TwistStamped: ('twist', ('linear', 'angular')), AccelStamped: ('accel', ('linear', 'angular')),
            WrenchStamped: ('wrench', ('force', 'torque'))}[msg_type]
    cv.set_vector3(getattr(getattr(msg, a), b[0]), first)
    cv.set_vector3(getattr(getattr(msg, a), b[1]), second)
    return msg


@pytest.mark.parametrize('msg_type, decode', [(TwistStamped, cv.twist_from_cdr), (AccelStamped, cv.accel_from_cdr),
                                              (WrenchStamped, cv.wrench_from_cdr)])
@pytest.mark.parametrize('frame', ['world_ned', 'auv3/base_link_frd', 'x'])
def test_vector_pairs_round_trip_through_rclpy(msg_type, decode, frame):
    first, second = RNG.normal(size=3), RNG.normal(size=3)
    # rclpy -> ours
    t_ns, got_frame, got_first, got_second = decode(serialize_message(typed_vector_pair(msg_type, frame, first,
                                                                                        second)))
    assert (t_ns, got_frame) == (42_000_000_001, frame)
    np.testing.assert_array_equal(got_first, first)
    np.testing.assert_array_equal(got_second, second)
    # ours -> rclpy
    msg = deserialize_message(cv.VectorPairEncoder(frame).encode(42_000_000_001, first, second), msg_type)
    assert serialize_message(msg) == serialize_message(typed_vector_pair(msg_type, frame, first, second))


def test_wrench_vectors_match_the_typed_wrench():
    tau, side = np.array([5.0, -1.5, 2.5]), (0.3, -0.2)
    typed = cv.arrays_to_wrench('auv0', 7, tau, side)
    force, torque = cv.tau_to_wrench_vectors(tau, side)
    raw = cv.VectorPairEncoder('auv0/base_link_frd').encode(7, force, torque)
    assert serialize_message(deserialize_message(raw, WrenchStamped)) == serialize_message(typed)


def test_other_encapsulations_go_through_rclpy_and_garbage_is_a_cdr_error():
    with pytest.raises(CdrError, match='cannot deserialize Odometry'):
        cv.odometry_from_cdr(b'\x00\x07\x00\x00' + bytes(8))
    with pytest.raises(CdrError, match='too short'):
        cv.wrench_from_cdr(b'\x00\x01\x00\x00')


@pytest.mark.parametrize('saturated, failsafe', [((False, False, False), False), ((True, False, True), True),
                                                 ((False, True, False), False)])
def test_hand_state_encoder_is_what_rclpy_deserializes(saturated, failsafe):
    from fleet_msgs.msg import HandState
    vectors = [RNG.normal(size=3) for _ in range(5)]
    data = cv.HandStateEncoder().encode(77_000_000_123, *vectors, saturated, failsafe)
    msg = deserialize_message(data, HandState)
    assert cv.stamp_to_ns(msg.header.stamp) == 77_000_000_123 and msg.header.frame_id == 'world_ned'
    for field, want in zip(('position_ned', 'velocity_ned', 'velocity_water_ned', 'accel_cmd_ned'), vectors):
        v = getattr(msg, field)
        assert [v.x, v.y, v.z] == want.tolist()
    assert [msg.thrust_n, msg.pitch_moment_nm, msg.yaw_moment_nm] == vectors[4].tolist()
    assert list(msg.saturated) == list(saturated) and msg.failsafe == failsafe


# ------------------------------------------------------------------ /tf, /tf_static and markers
@pytest.mark.parametrize('vehicles', [['auv0'], ['auv0', 'auv1', 'auv12'], ['a', 'bb', 'ccc', 'dddd', 'x' * 9]])
def test_transforms_encoder_is_what_rclpy_deserializes(vehicles):
    from tf2_msgs.msg import TFMessage
    eta, q = RNG.normal(size=(len(vehicles), 3)) * 100, np.array([unit_quaternion() for _ in vehicles])
    msg = deserialize_message(cv.TransformsEncoder('world_ned', [cv.body_frame(v) for v in vehicles])
                              .encode(123_456_789_012, eta, q), TFMessage)
    assert len(msg.transforms) == len(vehicles)
    for transform, v, p, quat in zip(msg.transforms, vehicles, eta, q):
        assert (transform.header.frame_id, transform.child_frame_id) == ('world_ned', f'{v}/base_link_frd')
        assert cv.stamp_to_ns(transform.header.stamp) == 123_456_789_012
        t, r = transform.transform.translation, transform.transform.rotation
        assert (t.x, t.y, t.z) == tuple(p)
        assert (r.w, r.x, r.y, r.z) == tuple(quat)


def test_static_transforms_name_the_enu_map_and_the_flu_bodies():
    msg = cv.static_transforms(0, ['auv0', 'auv1'])
    pairs = [(t.header.frame_id, t.child_frame_id) for t in msg.transforms]
    assert pairs == [('map', 'world_ned'), ('auv0/base_link_frd', 'auv0/base_link'),
                     ('auv1/base_link_frd', 'auv1/base_link')]
    for t in msg.transforms:
        r = t.transform.rotation
        assert math.isclose(r.w ** 2 + r.x ** 2 + r.y ** 2 + r.z ** 2, 1.0)


def typed_markers():
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker
    markers = []
    for k, (frame, ns, points, text) in enumerate([('world_ned', 'vehicle_hull', 0, ''), ('a', 'b', 2, 'auv0'),
                                                   ('abc', 'hand_velocity', 3, 'x' * 5), ('x' * 7, '', 5, ''),
                                                   ('world_ned', 'path', 200, 'label')]):
        m = Marker()
        m.header.frame_id, m.ns, m.id, m.type, m.text = frame, ns, k, Marker.LINE_LIST, text
        m.points = [Point(x=float(i), y=1.0, z=2.0) for i in range(points)]
        markers.append(m)
    return markers


def test_marker_array_bytes_move_exactly_what_rclpy_would_serialize():
    """Patched bytes deserialize to the typed array changed the same way (padding is not compared:
    rclpy leaves it uninitialized)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import MarkerArray
    markers = typed_markers()
    moved = cv.MarkerArrayBytes(MarkerArray(markers=markers))
    moved.set_stamp(12_345_000_000_001)
    for k, m in enumerate(markers):
        p, q, scale = RNG.normal(size=3), unit_quaternion(), RNG.random(3)
        rgba = RNG.random(4).astype(np.float32)
        moved.set_pose(k, p, q)
        moved.set_scale(k, scale)
        moved.set_color(k, rgba)
        m.header.stamp = cv.ns_to_stamp(12_345_000_000_001)
        cv.set_point(m.pose.position, p)
        o = m.pose.orientation
        o.w, o.x, o.y, o.z = (float(c) for c in q)
        cv.set_vector3(m.scale, scale)
        m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in rgba)
        if m.points and k != 4:                      # the path stays as built
            points = RNG.normal(size=(len(m.points), 3))
            moved.set_points(k, points)
            m.points = [Point(x=a, y=b, z=c) for a, b, c in points]
    assert deserialize_message(moved.data, MarkerArray) == MarkerArray(markers=markers)
    with pytest.raises(ValueError):
        moved.set_points(1, np.zeros((3, 3)))       # a marker keeps its number of points


def varied_markers(count=40):
    """Markers whose strings and point counts put the next one at every CDR alignment."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker
    markers = []
    for k in range(count):
        m = Marker()
        m.header.frame_id, m.ns, m.text = 'f' * (k % 9), 'n' * (k % 5), 't' * (k % 7)
        m.id, m.type = k, Marker.LINE_LIST if k % 3 else Marker.SPHERE
        m.points = [Point(x=float(i)) for i in range(k % 4)]
        markers.append(m)
    return markers


def test_marker_offsets_are_those_of_every_prefix_serialized():
    """The offsets come from each marker's size (one or two small serializations); they must be
    where serializing every prefix of the array puts each marker."""
    from visualization_msgs.msg import MarkerArray
    markers = varied_markers()
    moved = cv.MarkerArrayBytes(MarkerArray(markers=markers))
    for k, fields in enumerate(moved._fields):
        end = len(serialize_message(MarkerArray(markers=markers[:k])))
        assert fields['stamp'] == end + (-(end - 4)) % 4, k
    assert {(f['pose'] - 4) % 8 for f in moved._fields} == {0}
    assert {(f['stamp'] - 4) % 8 for f in moved._fields} == {0, 4}     # both alignments met


def test_the_bulk_setters_write_what_the_one_by_one_setters_write():
    """Every marker moved by both; the results are the same message, moved (not as built)."""
    from visualization_msgs.msg import MarkerArray
    markers = varied_markers()
    one, bulk = (cv.MarkerArrayBytes(MarkerArray(markers=markers)) for _ in range(2))
    ks = [k for k, m in enumerate(markers) if len(m.points) == 2]
    positions, q = RNG.normal(size=(len(markers), 3)), np.array([unit_quaternion() for _ in markers])
    rgba, points = RNG.random((len(markers), 4)), RNG.normal(size=(len(ks), 2, 3))
    for k in range(len(markers)):
        one.set_pose(k, positions[k], q[k])
        one.set_color(k, rgba[k])
    for k, p in zip(ks, points):
        one.set_points(k, p)
    one.set_stamp(7_000_000_123)
    every = range(len(markers))
    bulk.set_poses(bulk.index('pose', every), positions, q)
    bulk.set_colors(bulk.index('color', every), rgba)
    bulk.set_points_of(bulk.index('points', ks), points)
    bulk.set_stamp(7_000_000_123)
    # (not the bytes: rclpy leaves the padding of each serialization uninitialized)
    assert deserialize_message(one.data, MarkerArray) == deserialize_message(bulk.data, MarkerArray)
    assert deserialize_message(bulk.data, MarkerArray) != MarkerArray(markers=markers)
    assert deserialize_message(bulk.data, MarkerArray).markers[5].header.stamp.nanosec == 123
