"""auv_fleet_sim as its own process: lockstep stepping, odometry against the model,
obstacle tracks, rejection of bad commands, bit-identical repeat runs."""
import time

import numpy as np
import pytest

from harness import NOMINAL, OdomLog, make_node, params_file, spin_until

pytestmark = pytest.mark.ros

NAMES = ['auv0', 'auv1']
INITIAL = [0.0, 0.0, 10.0, 0.0, 30.0, 12.0]
OBSTACLE = dict(ids=['drifter'], position_ned=[50.0, 10.0, 0.0], velocity_ned=[0.5, -0.25, 0.0],
                radius_m=[5.0], avoidance_radius_m=[12.0])


def sim_params(tmp_path, **overrides):
    params = {
        'vehicles': NAMES, 'vehicle_model_file': str(NOMINAL), 'physics_rate_hz': 100.0,
        'state_rate_hz': 10.0, 'time_mode': 'lockstep', 'current_ned': [0.0, 0.25, 0.05],
        'initial.position_ned': INITIAL, 'initial.euler_rad': [0.0, 0.0, 0.0, 0.0, 0.0, 0.3],
        'initial.surge_mps': [1.0, 1.2], 'startup_delay_s': 0.2, 'lockstep_timeout_s': 1.0,
        'startup_state_readers': 1, 'startup_water_readers': 0,   # the test's node reads odometry only
        'exit_at_end': False,
        **{f'obstacles.{k}': v for k, v in OBSTACLE.items()}}
    params.update(overrides)
    return params_file(tmp_path / 'sim.yaml', 'fleet_sim', params)


def run_lockstep(procs, context, tmp_path, steps, command, name='sim', **overrides):
    """Start the simulator, answer each state with command(vehicle_index, odom arrays), log odometry."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, LATCHED_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from fleet_msgs.msg import ObstacleTrackArray

    node, executor = make_node(context, f'responder_{name}')
    log, obstacles = OdomLog(), []
    pubs = [node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in NAMES]

    def on_odom(i, msg):
        log.add(NAMES[i], msg)
        t_ns = cv.stamp_to_ns(msg.header.stamp)
        pubs[i].publish(cv.arrays_to_wrench(NAMES[i], t_ns, command(i, cv.odometry_to_arrays(msg))))

    for i, v in enumerate(NAMES):
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, i=i: on_odom(i, m), STATE_QOS)
    node.create_subscription(ObstacleTrackArray, '/obstacles', obstacles.append, LATCHED_QOS)
    sim = procs.start_node(name, 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, **overrides))])
    ok = spin_until(executor, lambda: min(log.count(v) for v in NAMES) >= steps, timeout_s=60, watch=[sim])
    assert sim.poll() is None, sim.log_tail()
    assert ok, f'only {[log.count(v) for v in NAMES]} states in 60 s: {sim.log_tail()}'
    procs.stop(sim)
    node.destroy_node()
    return log, obstacles, sim


def test_odometry_matches_the_model_and_obstacles_move(procs, ros_in_test, tmp_path):
    from auv_model.lauv import LauvModel, rotation_matrices
    from auv_model.params import load_params
    from auv_fleet_sim.world import initial_fleet_state

    tau = np.array([[6.0, 0.3, -0.2], [3.0, -0.1, 0.15]])
    log, obstacles, _ = run_lockstep(procs, ros_in_test, tmp_path, 31, lambda i, odom: tau[i])
    model = LauvModel(load_params(NOMINAL))
    state = initial_fleet_state(np.reshape(INITIAL, (2, 3)), [[0, 0, 0], [0, 0, 0.3]], [1.0, 1.2])
    current = np.array([0.0, 0.25, 0.05])
    for k in range(30):  # state k published at t = 0.1 k; the command for k acts on [t_k, t_k+1]
        for i, v in enumerate(NAMES):
            t_ns = k * 100_000_000
            eta, q, nu, omega = log.by_vehicle[v][t_ns]
            np.testing.assert_allclose(eta, state.eta_ned[i], atol=1e-9)
            np.testing.assert_allclose(q, state.q_ned_body[i], atol=1e-9)
            R = rotation_matrices(state.q_ned_body[i:i + 1])[0]
            np.testing.assert_allclose(nu, state.nu_r_body[i] + R.T @ current, atol=1e-9)  # ground-referenced
            np.testing.assert_allclose(omega, state.omega_body[i], atol=1e-9)
        state = model.rk4_substeps(state, model.clip_inputs(tau, state.nu_r_body[:, 0])[0], 0.01, 10, current,
                                   'moments')
    assert obstacles, 'no obstacle tracks received'
    from fleet_common import conversions as cv
    last = obstacles[-1]
    ids, rows = cv.obstacles_to_array(last)
    t = cv.stamp_to_ns(last.header.stamp) * 1e-9
    assert ids == ['drifter'] and last.header.frame_id == 'world_ned'
    np.testing.assert_allclose(rows[0, :3], np.array([50.0, 10.0, 0.0]) + np.array([0.5, -0.25, 0.0]) * t)
    np.testing.assert_allclose(rows[0, 3:], [0.5, -0.25, 0.0, 5.0, 12.0])


def test_two_lockstep_runs_are_bit_identical(procs, ros_in_test, tmp_path):
    def steer(i, odom):  # a state-dependent command, so any timing dependence would show
        eta, q, nu, omega = odom
        yaw = np.arctan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        return np.array([4.0 + 2.0 * np.sin(eta[1] * 0.1), -0.5 * omega[1], -2.0 * (yaw - 0.5 * i) - omega[2]])

    first, _, _ = run_lockstep(procs, ros_in_test, tmp_path, 40, steer, name='sim_a')
    second, _, _ = run_lockstep(procs, ros_in_test, tmp_path, 40, steer, name='sim_b')
    for v in NAMES:
        a, b = first.series(v)[:40], second.series(v)[:40]
        assert a.shape == b.shape == (40, 14)
        assert np.array_equal(a, b), f'{v}: runs differ by {np.max(np.abs(a - b))}'
        assert np.ptp(a[:, 1]) > 1.0  # the vehicles did move


def test_bad_commands_are_rejected_and_the_last_good_one_kept(procs, ros_in_test, tmp_path):
    """NaN and absurd wrenches never reach the physics: the run equals one with the good command."""
    good = np.array([5.0, 0.1, 0.0])
    calls = {'n': 0}

    def sometimes_bad(i, odom):
        calls['n'] += 1
        if calls['n'] % 3 == 0:
            return np.array([np.nan, 0.0, 0.0])
        return good

    # A bad command for the awaited stamp is rejected: the sim waits, times out, holds the last good one.
    bad_log, _, sim = run_lockstep(procs, ros_in_test, tmp_path, 8, sometimes_bad, name='sim_bad',
                                   lockstep_timeout_s=0.2)
    ref_log, _, _ = run_lockstep(procs, ros_in_test, tmp_path, 8, lambda i, o: good, name='sim_ref')
    for v in NAMES:
        np.testing.assert_array_equal(bad_log.series(v)[:8], ref_log.series(v)[:8])
        assert np.all(np.isfinite(bad_log.series(v)))
    assert 'rejected message on /auv' in sim.log_path.read_text()


def test_missing_commands_time_out_instead_of_hanging(procs, ros_in_test, tmp_path):
    """Only auv0 answers; the simulator reports auv1 and keeps stepping."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    node, executor = make_node(ros_in_test, 'half_responder')
    log = OdomLog()
    pub = node.create_publisher(WrenchStamped, '/auv0/wrench_cmd', COMMAND_QOS)
    node.create_publisher(WrenchStamped, '/auv1/wrench_cmd', COMMAND_QOS)  # present but silent

    def on_odom(msg):
        log.add('auv0', msg)
        pub.publish(cv.arrays_to_wrench('auv0', cv.stamp_to_ns(msg.header.stamp), [5.0, 0.0, 0.0]))

    node.create_subscription(Odometry, '/auv0/odom', on_odom, STATE_QOS)
    node.create_subscription(Odometry, '/auv1/odom', lambda m: log.add('auv1', m), STATE_QOS)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, lockstep_timeout_s=0.3))])
    assert spin_until(executor, lambda: log.count('auv0') >= 20, timeout_s=30, watch=[sim]), sim.log_tail()
    assert sim.poll() is None
    assert 'no command stamped' in sim.log_path.read_text()


def test_invalid_parameters_exit_2_with_the_parameter_named(procs, tmp_path):
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, actuation='jets'))])
    assert sim.popen.wait(30) == 2
    assert 'parameter actuation' in sim.log_path.read_text()


def test_realtime_mode_paces_by_wall_clock_and_uses_the_latest_command(procs, ros_in_test, tmp_path):
    """Real time: states keep coming whether or not commands arrive, stamps advance by whole
    state periods, and the latest command (not one per stamp) drives the vehicles."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    node, executor = make_node(ros_in_test, 'rt_commander')
    log = OdomLog()
    pubs = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in NAMES}
    for v in NAMES:
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: log.add(v, m), STATE_QOS)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, time_mode='realtime'))])
    assert spin_until(executor, lambda: log.count('auv0') >= 5, 30, watch=[sim]), sim.log_tail()
    # Full thrust for auv0 only, sent once with an arbitrary stamp: it is held from then on.
    pubs['auv0'].publish(cv.arrays_to_wrench('auv0', max(log.by_vehicle['auv0']), [10.0, 0.0, 0.0]))
    start = log.count('auv0')
    assert spin_until(executor, lambda: log.count('auv0') >= start + 30, 30, watch=[sim]), sim.log_tail()
    series = {v: log.series(v) for v in NAMES}
    stamps = series['auv0'][:, 0]
    assert np.all(np.diff(stamps) > 0) and np.all(np.diff(stamps) % 100_000_000 == 0)
    # auv0 (10 N) speeds up from 1 m/s towards 1.6 m/s; auv1 (no command: zero thrust) slows down.
    assert series['auv0'][-1, 8] > 1.1 > series['auv1'][-1, 8]


def test_realtime_diagnostics_wait_for_the_answers_and_come_without_them(procs, ros_in_test, tmp_path):
    """Real time: the diagnostics due at a state go out once every vehicle has answered it (not
    between the state and its answers); when a vehicle stops answering they come at the next tick."""
    from diagnostic_msgs.msg import DiagnosticArray
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    node, executor = make_node(ros_in_test, 'rt_slow_answerer')
    pubs = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in NAMES}
    answered = {v: set() for v in NAMES}
    late, seen = [], []         # auv1's answers, sent 50 ms after its state; (stamp, auv1 answered it)
    phase = {'auv1_answers': True}

    def answer(v, stamp):
        pubs[v].publish(cv.arrays_to_wrench(v, stamp, [5.0, 0.0, 0.0]))
        answered[v].add(stamp)

    def on_odom(v, msg):
        stamp = cv.stamp_to_ns(msg.header.stamp)
        if v == 'auv0':
            answer(v, stamp)
        elif phase['auv1_answers']:
            late.append((time.monotonic() + 0.05, stamp))

    def send_late():
        while late and late[0][0] <= time.monotonic():
            answer('auv1', late.pop(0)[1])

    def on_diagnostics(msg):
        if any(status.name.startswith('fleet_sim') for status in msg.status):
            stamp = cv.stamp_to_ns(msg.header.stamp)
            seen.append((stamp, stamp in answered['auv1']))

    for v in NAMES:
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: on_odom(v, m), STATE_QOS)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 50)
    node.create_timer(0.005, send_late)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, time_mode='realtime'))])
    assert spin_until(executor, lambda: len(seen) >= 3, 30, watch=[sim]), sim.log_tail()
    # Every one after the first (sent before any state) waited for auv1's answer, 50 ms late.
    assert all(done for _, done in seen[1:]), seen
    phase['auv1_answers'] = False
    since = len(seen)
    assert spin_until(executor, lambda: len(seen) >= since + 2, 30, watch=[sim]), sim.log_tail()
    assert not any(done for _, done in seen[since + 1:]), seen


def test_realtime_mode_reports_the_state_stamp_to_command_latency(procs, ros_in_test, tmp_path):
    """Each command answering a published state counts once: its receipt time minus the state's
    due wall time. The figure is in /diagnostics and in the log at the end time."""
    from faults_helpers import Diagnostics
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    node, executor = make_node(ros_in_test, 'rt_answerer')
    diagnostics = Diagnostics(node)
    pubs = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in NAMES}
    answered = []

    def answer(v, msg):
        stamp = cv.stamp_to_ns(msg.header.stamp)
        pubs[v].publish(cv.arrays_to_wrench(v, stamp, [5.0, 0.0, 0.0]))
        pubs[v].publish(cv.arrays_to_wrench(v, stamp, [5.0, 0.0, 0.0]))   # a repeat: not counted again
        answered.append(stamp)

    for v in NAMES:
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: answer(v, m), STATE_QOS)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, time_mode='realtime', end_time_s=3.0))])
    status = 'fleet_sim: inputs'
    summary = 'state stamp -> command received'      # logged after the end time is reached
    assert spin_until(executor, lambda: summary in sim.log_path.read_text() and
                      diagnostics.value(status, 'command latency p99 [ms]') is not None, 30,
                      watch=[sim]), sim.log_tail()
    p50 = float(diagnostics.value(status, 'command latency p50 [ms]'))
    p99 = float(diagnostics.value(status, 'command latency p99 [ms]'))
    # A receipt after the state went out, and not absurdly late (a wrong time origin gives years).
    assert 0.0 < p50 <= p99 < 5000.0, (p50, p99)
    line = [t for t in sim.log_path.read_text().splitlines() if summary in t][-1]
    count = int(line.rsplit('over ', 1)[1].split()[0])
    # One per answered state and vehicle (the repeats are not counted): 31 states x 2 vehicles.
    assert 2 * 20 <= count <= len(answered), (count, len(answered))
