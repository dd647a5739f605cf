"""The simulated world without ROS: FleetWorld, LockstepBarrier, Obstacles, initial_fleet_state.

Expected values come from outside the code under test: hand-derived rotations, the current
carried into the body frame by hand, the steady surge speed of the parameter file's drag law
(T = 2.4 U + 2.4 U^2) and its fin moment limit |M_ds| u^2 delta_max, and pure drift with the
current of a neutrally buoyant vehicle at rest in the water."""
import math

import numpy as np
import pytest

from auv_fleet_sim.world import (NS_PER_S, FleetWorld, LockstepBarrier, Obstacles, RecorderGate,
                                 initial_fleet_state)

MS = 1_000_000                           # ns
FIN_GAIN_NM = 7.68 * 0.436332313         # |M_ds| = |N_dr| times fin_max_rad (lauv_nominal.yaml): at u = 1 m/s


def heading(q):
    from auv_model.lauv import rotation_matrices
    return rotation_matrices(q)[:, :, 0]     # the body x axis in world_ned


def world(model, positions=((0.0, 0.0, 10.0),), euler=None, surge=1.0, current=(0.0, 0.0, 0.0), **kw):
    n = len(positions)
    state = initial_fleet_state(positions, np.zeros((n, 3)) if euler is None else euler, surge)
    names = [f'auv{i}' for i in range(n)]
    return FleetWorld(model, names, state, current, **kw)


# ---------------------------------------------------------------------------------------------- initial state
def test_initial_state_attitude_from_euler_angles_and_surge():
    yaw, pitch = math.radians(90.0), math.radians(10.0)
    state = initial_fleet_state([[1, 2, 3], [4, 5, 6]], [[0.0, 0.0, yaw], [0.0, pitch, 0.0]], [1.2, 0.7])
    # ZYX: yaw 90 deg points the nose east; pitch up (positive) points it up, i.e. towards -z in NED.
    np.testing.assert_allclose(heading(state.q_ned_body), [[0.0, 1.0, 0.0],
                                                           [math.cos(pitch), 0.0, -math.sin(pitch)]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(state.q_ned_body, axis=1), 1.0)
    np.testing.assert_array_equal(state.eta_ned, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(state.nu_r_body, [[1.2, 0, 0], [0.7, 0, 0]])
    np.testing.assert_array_equal(state.omega_body, np.zeros((2, 3)))


def test_initial_state_shares_a_scalar_surge_and_copies_positions():
    positions = np.array([[0.0, 0.0, 0.0], [0.0, 15.0, 0.0], [0.0, -15.0, 2.0]])
    state = initial_fleet_state(positions, np.zeros((3, 3)), 0.9)
    np.testing.assert_array_equal(state.nu_r_body[:, 0], [0.9, 0.9, 0.9])
    positions[0, 0] = 99.0
    assert state.eta_ned[0, 0] == 0.0


# ---------------------------------------------------------------------------------------------- obstacles
def test_obstacles_move_at_constant_velocity():
    obstacles = Obstacles(('a', 'b'), np.array([[10.0, 0.0, 0.0], [0.0, -5.0, 1.0]]),
                          np.array([[0.5, 0.0, 0.0], [0.0, 0.25, -0.1]]), np.array([3.0, 1.0]), np.array([8.0, 4.0]))
    assert len(obstacles) == 2
    rows = obstacles.rows_at(4.0)
    np.testing.assert_allclose(rows, [[12.0, 0.0, 0.0, 0.5, 0.0, 0.0, 3.0, 8.0],
                                      [0.0, -4.0, 0.6, 0.0, 0.25, -0.1, 1.0, 4.0]])
    np.testing.assert_allclose(obstacles.rows_at(0.0)[:, :3], obstacles.position0_ned)


def test_no_obstacles_give_no_rows():
    assert len(Obstacles()) == 0 and Obstacles().rows_at(12.0).shape == (0, 8)


def test_the_world_reports_obstacles_at_its_own_time(model):
    obstacles = Obstacles(('o',), np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, -2.0, 0.0]]), np.array([1.0]),
                          np.array([2.0]))
    w = world(model, obstacles=obstacles)
    w.advance(2500 * MS)
    np.testing.assert_allclose(w.obstacle_rows()[0, :3], [2.5, -5.0, 0.0])


# ---------------------------------------------------------------------------------------------- time
def test_time_is_kept_in_whole_nanoseconds(model):
    w = world(model, physics_dt_s=0.01)
    assert w.physics_dt_ns == 10 * MS
    for _ in range(30):
        w.advance(100 * MS)
    assert w.t_ns == 3 * NS_PER_S and w.t_s == 3.0        # no float drift after many steps
    w.advance(0)
    assert w.t_ns == 3 * NS_PER_S


def test_advance_refuses_a_part_of_a_physics_step_and_changes_nothing(model):
    w = world(model, physics_dt_s=0.01)
    before = w.state.to_array()
    with pytest.raises(ValueError, match='multiple of the physics step'):
        w.advance(15 * MS)
    assert w.t_ns == 0 and np.array_equal(w.state.to_array(), before)


def test_one_long_advance_equals_its_physics_steps(model):
    a, b = world(model), world(model)
    for w in (a, b):
        w.set_command(0, [6.0, 0.4, -0.3])
    a.advance(200 * MS)
    for _ in range(20):
        b.advance(10 * MS)
    np.testing.assert_allclose(a.state.to_array(), b.state.to_array(), rtol=0, atol=1e-12)


def _same_state(a, b):
    for name in ('eta_ned', 'q_ned_body', 'nu_r_body', 'omega_body'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def _two_worlds(model):
    positions = ((0.0, 0.0, 10.0), (5.0, 15.0, 12.0))
    first, second = (world(model, positions, current=(0.2, -0.1, 0.0)) for _ in range(2))
    for w in (first, second):
        w.set_command(0, [20.0, 1.0, -2.0])
        w.set_command(1, [10.0, -0.5, 0.5])
        w.advance(100 * MS)
    return first, second


def test_a_precomputed_interval_is_the_same_integration_bit_for_bit(model):
    ahead, plain = _two_worlds(model)
    ahead.precompute(100 * MS)
    precomputed = ahead._ahead[2]
    _same_state(ahead.state, plain.state)              # nothing moves until advance
    assert ahead.t_ns == plain.t_ns
    ahead.advance(100 * MS)
    plain.advance(100 * MS)
    assert ahead.state is precomputed                  # taken, not integrated again
    _same_state(ahead.state, plain.state)
    np.testing.assert_array_equal(ahead.stats.saturated_time_s, plain.stats.saturated_time_s)


@pytest.mark.parametrize('change', ['command', 'duration', 'current'])
def test_a_precomputed_interval_is_dropped_when_an_input_changed(model, change):
    """A command that came after the precompute (or another interval, or another current) is integrated
    anew: the result is what a world that never precomputed gives, not the stale one."""
    ahead, plain = _two_worlds(model)
    ahead.precompute(100 * MS)
    stale = ahead._ahead[2]
    duration = 100 * MS
    for w in (ahead, plain):
        if change == 'command':
            w.set_command(1, [40.0, 3.0, 3.0])
        elif change == 'current':
            w.current_ned = np.array([0.0, 0.5, 0.0])
        else:
            duration = 200 * MS
        w.advance(duration)
    _same_state(ahead.state, plain.state)
    assert not np.array_equal(ahead.state.eta_ned, stale.eta_ned)


def test_a_precomputed_interval_is_used_once(model):
    ahead, plain = _two_worlds(model)
    ahead.precompute(100 * MS)
    for w in (ahead, plain):
        w.advance(100 * MS)
        w.advance(100 * MS)                            # the second interval is integrated from its own start
    _same_state(ahead.state, plain.state)


def test_construction_checks(model):
    state = initial_fleet_state([[0, 0, 0], [0, 5, 0]], np.zeros((2, 3)), 1.0)
    with pytest.raises(ValueError, match='2 vehicle states'):
        FleetWorld(model, ['auv0'], state)
    with pytest.raises(ValueError, match='physics_dt_s'):
        FleetWorld(model, ['auv0', 'auv1'], state, physics_dt_s=0.0)


def test_the_world_keeps_its_own_copy_of_the_state(model):
    state = initial_fleet_state([[0, 0, 0]], np.zeros((1, 3)), 1.0)
    w = FleetWorld(model, ['auv0'], state)
    state.eta_ned[0, 0] = 50.0
    assert w.state.eta_ned[0, 0] == 0.0


# ---------------------------------------------------------------------------------------------- physics
def test_a_vehicle_at_rest_in_the_water_drifts_with_the_current(model):
    """Neutral buoyancy, level, no command, no motion relative to the water: nothing acts on it,
    so it moves exactly with the current."""
    current = np.array([0.3, -0.2, 0.05])
    w = world(model, positions=[(5.0, 1.0, 20.0)], surge=0.0, current=current)
    w.advance(10 * NS_PER_S)
    np.testing.assert_allclose(w.state.eta_ned[0], [5.0 + 3.0, 1.0 - 2.0, 20.0 + 0.5], atol=1e-9)
    np.testing.assert_allclose(w.state.nu_r_body[0], 0.0, atol=1e-12)


def test_full_thrust_settles_at_the_speed_of_the_drag_law(model):
    """Steady surge where thrust equals drag: T = 2.4 U + 2.4 U^2 (lauv_nominal.yaml X_u, X_uu).
    A command beyond T_max (10 N) is clipped to it, so it settles at the same speed."""
    u_steady = (-2.4 + math.sqrt(2.4 ** 2 + 4 * 2.4 * 10.0)) / (2 * 2.4)       # 1.6016 m/s
    w = world(model, positions=[(0, 0, 10), (0, 20, 10)], surge=1.0)
    w.set_command(0, [10.0, 0.0, 0.0])
    w.set_command(1, [50.0, 0.0, 0.0])
    w.advance(60 * NS_PER_S)                 # ~30 surge time constants; the command is held throughout
    np.testing.assert_allclose(w.state.nu_r_body[:, 0], u_steady, atol=1e-6)
    # Straight, and nearly level (accelerating with the CG below the origin pitches it a little).
    np.testing.assert_allclose(w.state.eta_ned[:, 1], [0.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(w.state.eta_ned[:, 2], 10.0, atol=0.5)
    assert np.all(w.state.eta_ned[:, 0] > 80.0)


def test_zero_thrust_slows_the_vehicle_down(model):
    w = world(model, surge=1.0)
    w.advance(5 * NS_PER_S)
    assert 0.0 < w.state.nu_r_body[0, 0] < 0.5


def test_moments_turn_and_pitch_the_vehicle_their_way(model):
    """A positive yaw moment (FRD: about body z, down) turns to starboard, a positive pitch
    moment raises the nose; each mostly on its own axis (the couplings are small)."""
    w = world(model, positions=[(0, 0, 10), (0, 30, 10)], surge=1.2)
    w.set_command(0, [5.0, 0.0, 1.0])
    w.set_command(1, [5.0, 1.0, 0.0])
    w.advance(2 * NS_PER_S)
    nose = heading(w.state.q_ned_body)
    assert w.state.omega_body[0, 2] > 0.05 and nose[0, 1] > 0.05 and abs(nose[0, 2]) < 0.1 * nose[0, 1]
    assert w.state.omega_body[1, 1] > 0.05 and nose[1, 2] < -0.05 and abs(nose[1, 1]) < 0.1 * -nose[1, 2]


# ---------------------------------------------------------------------------------------------- sensors
def test_odometry_velocity_is_ground_referenced_in_the_body_frame(model):
    """Heading east (yaw 90 deg), the body y axis points south: a northward current of 0.5 m/s
    is -0.5 m/s along body y, and the vertical current stays along body z."""
    w = world(model, euler=[[0.0, 0.0, math.radians(90.0)]], surge=1.0, current=(0.5, 0.0, 0.1))
    eta, q, nu, omega = w.odometry_arrays()
    np.testing.assert_allclose(nu[0], [1.0, -0.5, 0.1], atol=1e-12)
    nu_r, omega_r = w.water_velocity_arrays()
    np.testing.assert_allclose(nu_r[0], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(eta, w.state.eta_ned)
    np.testing.assert_array_equal(omega, omega_r)


# ---------------------------------------------------------------------------------------------- commands
def test_commands_are_clipped_to_the_actuators_at_each_vehicles_speed(model):
    """Thrust to [0, 10] N; fin moments to |M_ds| u^2 delta_max, which grows with the square of
    the vehicle's own speed (1 and 2 m/s here)."""
    w = world(model, positions=[(0, 0, 0), (0, 20, 0)], surge=1.0)
    w.state.nu_r_body[1, 0] = 2.0
    flags0 = w.set_command(0, [12.0, 100.0, -100.0])
    flags1 = w.set_command(1, [-1.0, 100.0, 1.0])
    np.testing.assert_allclose(w.tau[0], [10.0, FIN_GAIN_NM, -FIN_GAIN_NM])
    np.testing.assert_allclose(w.tau[1], [0.0, 4.0 * FIN_GAIN_NM, 1.0])
    assert list(flags0) == [True, True, True] and list(flags1) == [True, True, False]
    stats = w.stats
    assert list(stats.updates) == [1, 1]
    np.testing.assert_array_equal(stats.saturated, [[1, 1, 1], [1, 1, 0]])
    np.testing.assert_allclose(stats.max_excess[0], [2.0, 100.0 - FIN_GAIN_NM, 100.0 - FIN_GAIN_NM])
    np.testing.assert_allclose(stats.max_excess[1], [1.0, 100.0 - 4.0 * FIN_GAIN_NM, 0.0])


def test_a_command_within_limits_is_held_unchanged(model):
    w = world(model, surge=1.0)
    assert not w.set_command(0, [4.0, 0.5, -0.5]).any()
    np.testing.assert_array_equal(w.tau[0], [4.0, 0.5, -0.5])
    assert w.stats.saturated.sum() == 0 and w.stats.max_excess.max() == 0.0


def test_held_commands_are_clipped_together_as_one_by_one(model):
    """hold_command (the simulator node's: one clip for a step's commands) gives what set_command
    gives one vehicle at a time, bit for bit: the held commands, the flags, every count; a
    vehicle's second command before a read is counted as set_command counts it; and each command
    is clipped at the speed its vehicle had when it arrived."""
    rng = np.random.default_rng(4)
    speeds = rng.uniform(0.2, 2.0, 6)
    commands = [(i, rng.uniform([-5.0, -8.0, -8.0], [15.0, 8.0, 8.0])) for i in [0, 3, 1, 3, 5, 2, 4, 0]]
    one_by_one, together = (world(model, positions=[(0, 20 * i, 0) for i in range(6)]) for _ in range(2))
    for w in (one_by_one, together):
        w.state.nu_r_body[:, 0] = speeds
    for i, tau in commands:
        one_by_one.set_command(i, tau)
        together.hold_command(i, tau)
    for name in ('tau', 'saturated'):
        np.testing.assert_array_equal(getattr(together, name), getattr(one_by_one, name), err_msg=name)
    for name in ('updates', 'saturated', 'max_excess'):
        np.testing.assert_array_equal(getattr(together.stats, name), getattr(one_by_one.stats, name), err_msg=name)
    assert list(together.stats.updates) == [2, 1, 1, 2, 1, 1]
    together.hold_command(1, [1.0, 8.0, 0.0])
    together.advance(100 * MS)                  # clipped at 1's speed before the step, not after it
    limit = speeds[1] ** 2 * FIN_GAIN_NM
    assert together.tau[1, 1] == pytest.approx(min(8.0, limit), rel=1e-12)


def test_saturated_time_counts_the_sim_time_a_clipped_command_is_held(model):
    w = world(model, positions=[(0, 0, 0), (0, 20, 0)], surge=1.0)
    w.set_command(0, [20.0, 0.0, 0.0])
    w.set_command(1, [5.0, 0.0, 0.0])
    w.advance(500 * MS)
    w.set_command(0, [5.0, 0.0, 0.0])          # back within limits: no longer counted
    w.advance(300 * MS)
    np.testing.assert_allclose(w.stats.saturated_time_s, [0.5, 0.0])
    assert list(w.stats.updates) == [2, 1]


# ---------------------------------------------------------------------------------------------- lockstep barrier
def test_barrier_waits_for_every_vehicle_of_the_open_step():
    barrier = LockstepBarrier(['auv0', 'auv1', 'auv2'])
    assert barrier.step_ns is None and not barrier.complete
    assert not barrier.arrive('auv0', 0)                       # no step open yet
    barrier.open(100 * MS)
    assert barrier.awaited == 3 and barrier.missing() == ['auv0', 'auv1', 'auv2']
    assert not barrier.arrive('auv1', 0)                       # an older step's command
    assert not barrier.arrive('auv1', 200 * MS)                # early
    assert not barrier.arrive('auv9', 100 * MS)                # not one of ours
    assert barrier.arrive('auv2', 100 * MS)
    assert not barrier.arrive('auv2', 100 * MS)                # a repeat does not count again
    assert barrier.missing() == ['auv0', 'auv1'] and not barrier.complete
    assert barrier.arrive('auv0', 100 * MS) and barrier.arrive('auv1', 100 * MS)
    assert barrier.complete and barrier.missing() == []


def test_barrier_opening_a_new_step_waits_for_everyone_again():
    barrier = LockstepBarrier(['auv0', 'auv1'])
    barrier.open(0)
    barrier.arrive('auv0', 0)
    barrier.arrive('auv1', 0)
    barrier.open(100 * MS)
    assert not barrier.complete and barrier.missing() == ['auv0', 'auv1']
    assert not barrier.arrive('auv0', 0)


def test_barrier_skips_vehicles_it_is_told_not_to_wait_for():
    barrier = LockstepBarrier(['auv0', 'auv1', 'auv2'])
    barrier.open(300 * MS, skip={'auv1'})
    assert barrier.awaited == 2 and barrier.missing() == ['auv0', 'auv2']
    assert not barrier.arrive('auv1', 300 * MS)                # not awaited: does not count
    barrier.arrive('auv0', 300 * MS)
    barrier.arrive('auv2', 300 * MS)
    assert barrier.complete
    barrier.open(400 * MS, skip=['auv0', 'auv1', 'auv2'])
    assert barrier.complete and barrier.awaited == 0           # nobody to wait for


PERIOD_NS = NS_PER_S // 10


@pytest.mark.parametrize('max_lag_steps, progress_steps, next_step, allowed', [
    (0, None, 500, True),       # no gate: never holds
    (10, None, 10, True),       # the first max_lag steps need no progress
    (10, None, 11, False),      # then they do
    (10, 0, 10, True),
    (10, 0, 11, False),         # 11 steps ahead of a recording at step 0
    (10, 5, 15, True),
    (10, 5, 16, False),
    (3, 100, 103, True),
    (3, 100, 104, False),
])
def test_the_recorder_gate_holds_a_step_that_would_be_too_far_ahead_of_the_recording(
        max_lag_steps, progress_steps, next_step, allowed):
    gate = RecorderGate(max_lag_steps, PERIOD_NS)
    if progress_steps is not None:
        gate.on_progress(progress_steps * PERIOD_NS)
    assert gate.allows(next_step * PERIOD_NS) is allowed


def test_the_recorder_gate_ignores_old_progress_and_opens_after_giving_up_until_it_moves():
    gate = RecorderGate(2, PERIOD_NS)
    gate.on_progress(5 * PERIOD_NS)
    gate.on_progress(3 * PERIOD_NS)          # a late, older report does not move it back
    assert gate.progress_ns == 5 * PERIOD_NS
    assert not gate.allows(8 * PERIOD_NS)
    gate.give_up()
    assert gate.expired == 1 and gate.allows(50 * PERIOD_NS)
    gate.on_progress(5 * PERIOD_NS)          # no news: still given up
    assert gate.allows(50 * PERIOD_NS)
    gate.on_progress(6 * PERIOD_NS)          # it moves again: the gate holds again
    assert gate.allows(8 * PERIOD_NS) and not gate.allows(9 * PERIOD_NS)
