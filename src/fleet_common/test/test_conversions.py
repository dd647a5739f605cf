"""Message <-> array conversions round-trip exactly, with frames and stamps."""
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
