"""Plausibility checks: table-driven, each bad case names its field."""
import math

import numpy as np
import pytest

from fleet_common import validation as val

GOOD_ODOM = (np.zeros(3), np.array([1.0, 0, 0, 0]), np.array([1.0, 0, 0]), np.zeros(3))


def test_good_odometry_accepted():
    assert val.check_odometry(*GOOD_ODOM) is None


@pytest.mark.parametrize('index,value,field', [
    (0, [math.nan, 0, 0], 'pose.position'),
    (0, [1e9, 0, 0], 'pose.position'),
    (1, [0.0, 0, 0, 0], 'pose.orientation'),
    (1, [2.0, 0, 0, 0], 'pose.orientation'),
    (1, [math.inf, 0, 0, 0], 'pose.orientation'),
    (2, [100.0, 0, 0], 'twist.linear'),
    (2, [0, -math.inf, 0], 'twist.linear'),
    (3, [0, 0, 50.0], 'twist.angular'),
])
def test_bad_odometry_names_field(index, value, field):
    fields = list(GOOD_ODOM)
    fields[index] = np.array(value, dtype=float)
    problem = val.check_odometry(*fields)
    assert problem is not None and problem.startswith(field), problem


@pytest.mark.parametrize('mu,ok', [([0.1, 0, 0], True), ([math.nan, 0, 0], False), ([0, 0, 100], False)])
def test_hand_accel(mu, ok):
    assert (val.check_hand_accel(np.array(mu)) is None) == ok


@pytest.mark.parametrize('t_ns,last,now,ok', [
    (10, 5, 10, True), (10, 10, 10, True), (4, 5, 10, False), (int(1e12), 5, 0, False), (5, None, None, True)])
def test_stamp(t_ns, last, now, ok):
    assert (val.check_stamp(t_ns, last, now) is None) == ok


def test_frame():
    assert val.check_frame('header.frame_id', 'world_ned', 'world_ned') is None
    assert 'expected' in val.check_frame('header.frame_id', 'map', 'world_ned')


@pytest.mark.parametrize('force,torque,ok', [
    ([5, 0, 0], [0, 1, 1], True), ([50, 0, 0], [0, 1, 1], True),   # clipped later, not rejected
    ([500, 0, 0], [0, 0, 0], False), ([math.nan, 0, 0], [0, 0, 0], False),
    ([5, 0, 0], [0, 1e3, 0], False), ([5, 0, 0], [0, 0, -1e3], False), ([-500, 0, 0], [0, 0, 0], False),
    ([5, math.inf, 0], [0, 0, 0], False), ([5, 0, 0], [math.nan, 0, 0], False), ([5, 0, 0], [0, 33.9, -33.9], True)])
def test_wrench(force, torque, ok):
    assert (val.check_wrench(np.array(force, float), np.array(torque, float), 10.0, 3.4) is None) == ok


def test_obstacles():
    row = [100, -10, 0, 0, 0, 0, 10, 20]
    assert val.check_obstacles(['a'], [row]) is None
    assert val.check_obstacles([], np.zeros((0, 8))) is None
    assert 'duplicate' in val.check_obstacles(['a', 'a'], [row, row])
    assert 'avoidance_radius_m' in val.check_obstacles(['a'], [[100, -10, 0, 0, 0, 0, 10, 5]])
    assert 'radius_m' in val.check_obstacles(['a'], [[100, -10, 0, 0, 0, 0, -1, 5]])
    assert 'position_ned' in val.check_obstacles(['a'], [[math.nan, -10, 0, 0, 0, 0, 10, 20]])
    assert 'exceeds' in val.check_obstacles([f'o{k}' for k in range(300)], np.tile(row, (300, 1)))
    assert 'id' in val.check_obstacles([''], [row])


def test_stamp_guard_rejects_a_single_far_future_stamp_and_accepts_a_consistent_new_clock():
    guard = val.StampGuard()
    assert guard.check(1_000_000_000)[0] == 'ok'
    assert guard.check(10**15)[0] == 'reject'            # one glitch far ahead: not trusted
    assert guard.check(1_100_000_000)[0] == 'ok'         # the real timeline goes on
    assert [guard.check(t)[0] for t in (10, 20, 30)] == ['reject', 'reject', 'reset']  # restarted clock
    assert guard.check(40)[0] == 'ok'
