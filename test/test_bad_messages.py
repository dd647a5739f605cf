"""Malformed messages on every topic each node subscribes, interleaved with good ones.

Each node runs as its own process (simulator with 2 vehicles, a controller in /auv0, the
supervisor with 3 vehicles). The test publishes NaN, Inf, huge values, zero and
unnormalized quaternions, wrong frame_id / child_frame_id (another vehicle's frame, an
unknown vehicle), stamps in the past and far in the future, oversized obstacle arrays and
obstacles with NaN radius, and bytes that are not a message of the type (truncated, a
string without its NUL): the nodes read state and commands as serialized CDR. Expected: the
node stays alive; what it publishes is finite and within limits, and equal to what the good
messages alone give; every rejection is counted in /diagnostics; the log warning is rate
limited.
"""
import numpy as np
import pytest

from faults_helpers import (DT_NS, Diagnostics, controller_params, sim_params, supervisor_params,
                            warning_lines)
from harness import NOMINAL, OdomLog, make_node, spin_until

pytestmark = pytest.mark.ros

NAN, INF = float('nan'), float('inf')


# ---------------------------------------------------------------------------------------------- simulator
def bad_wrenches(t_ns):
    """(kind, tau, frame_id, stamp) for /auv0/wrench_cmd: every one must be rejected."""
    good = [5.0, 0.1, -0.1]
    return [
        ('nan thrust', [NAN, 0.1, -0.1], 'auv0/base_link_frd', t_ns),
        ('inf yaw moment', [5.0, 0.1, INF], 'auv0/base_link_frd', t_ns),
        ('-inf pitch moment', [5.0, -INF, 0.0], 'auv0/base_link_frd', t_ns),
        ('huge thrust', [1e6, 0.0, 0.0], 'auv0/base_link_frd', t_ns),
        ('huge moment', [5.0, 1e5, 0.0], 'auv0/base_link_frd', t_ns),
        ("another vehicle's frame", good, 'auv1/base_link_frd', t_ns),
        ('unknown vehicle frame', good, 'auv9/base_link_frd', t_ns),
        ('world frame', good, 'world_ned', t_ns),
        ('stamp in the past', good, 'auv0/base_link_frd', t_ns - 3 * DT_NS),
        ('stamp far in the future', good, 'auv0/base_link_frd', t_ns + 10_000 * 1_000_000_000),
        ('truncated bytes', good, 'auv0/base_link_frd', t_ns),
        ('frame_id without its NUL', good, 'auv0/base_link_frd', t_ns),
    ]


def mangled(kind, msg):
    """The message, or for the byte-level kinds its serialized form broken as the kind says."""
    from rclpy.serialization import serialize_message
    if kind.startswith('truncated'):
        return serialize_message(msg)[:-5]
    if kind.endswith('without its NUL'):
        data = bytearray(serialize_message(msg))
        length = int.from_bytes(data[12:16], 'little')          # header.frame_id length
        data[16 + length - 1] = ord('X')
        return bytes(data)
    return msg


def run_sim(procs, context, tmp_path, name, steps, inject_bad):
    """Play both controllers for `steps` lockstep steps; on steps 5..14 publish 5 bad commands
    on /auv0/wrench_cmd before the good ones (50 bad in about 1 s of wall time)."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    names = ['auv0', 'auv1']
    node, executor = make_node(context, f'commander_{name}')
    diagnostics = Diagnostics(node)
    log = OdomLog()
    pubs = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in names}
    for v in names:
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: log.add(v, m), STATE_QOS)
    sim = procs.start_node(name, 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, name=f'{name}.yaml'))])
    good = {'auv0': [5.0, 0.1, -0.1], 'auv1': [4.0, -0.1, 0.1]}
    kinds = bad_wrenches(0)
    sent_bad, cycle = 0, 0
    for k in range(steps):
        t_ns = k * DT_NS
        # (the simulator starts once it sees both command publishers: up to its 30 s startup timeout)
        assert spin_until(executor, lambda: all(t_ns in log.by_vehicle.get(v, {}) for v in names), 45,
                          watch=[sim]), f'no state at {t_ns}: {sim.log_tail()}'
        if inject_bad and 5 <= k < 15:
            for _ in range(5):
                kind, tau, frame, stamp = bad_wrenches(t_ns)[cycle % len(kinds)]
                cycle += 1
                msg = cv.arrays_to_wrench('auv0', stamp, tau)
                msg.header.frame_id = frame
                pubs['auv0'].publish(mangled(kind, msg))   # before the good one: one publisher keeps the order
                sent_bad += 1
        for v in names:
            pubs[v].publish(cv.arrays_to_wrench(v, t_ns, good[v]))
    return sim, log, diagnostics, executor, sent_bad


def test_simulator_rejects_bad_commands_and_keeps_stepping(procs, ros_in_test, tmp_path):
    steps = 32
    sim, log, diagnostics, executor, sent_bad = run_sim(procs, ros_in_test, tmp_path, 'sim_bad', steps, True)
    assert sent_bad == 50
    status = 'fleet_sim: inputs'
    assert spin_until(executor, lambda: diagnostics.rejected(status, '/auv0/wrench_cmd') >= sent_bad, 10,
                      watch=[sim]), (diagnostics.latest.get(status), sim.log_tail())
    assert sim.poll() is None, sim.log_tail()
    assert diagnostics.rejected(status, '/auv0/wrench_cmd') == sent_bad   # each one counted once
    assert diagnostics.rejected(status, '/auv1/wrench_cmd') == 0
    # Nothing bad reached the actuators: no clipping ever happened (the good commands are in range).
    actuators = diagnostics.latest['fleet_sim: auv0 actuators']
    assert actuators['max excess thrust [N]'] == '0' and actuators['max excess moments [N m]'] == '0', actuators
    for v in ('auv0', 'auv1'):
        assert np.all(np.isfinite(log.series(v)))
    # The run equals one with the good commands only, bit for bit.
    procs.stop(sim)
    _, reference, _, _, _ = run_sim(procs, ros_in_test, tmp_path, 'sim_ref', steps, False)
    for v in ('auv0', 'auv1'):
        np.testing.assert_array_equal(log.series(v)[:steps], reference.series(v)[:steps])
    warnings = warning_lines(sim.log_path, 'rejected message on /auv0/wrench_cmd')
    assert 1 <= len(warnings) <= sent_bad // 5, f'{len(warnings)} warning lines for {sent_bad} bad messages'


def test_simulator_counts_malformed_recorder_progress_and_follows_the_good_one(procs, ros_in_test, tmp_path):
    """The recorder's /fleet_recorder/progress (rosgraph_msgs/Clock, read as bytes) holds the lockstep
    clock (recorder_max_lag_steps). Bytes that are not a Clock are counted and logged, and move
    nothing; a good one lets the clock go on. Here the test plays both controllers and the recorder."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, LATCHED_QOS, PROGRESS_QOS, STATE_QOS
    from geometry_msgs.msg import TwistStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    names, lag = ['auv0', 'auv1'], 2
    node, executor = make_node(ros_in_test, 'recorder_and_controllers')
    diagnostics, log = Diagnostics(node), OdomLog()
    wrench = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in names}
    progress = node.create_publisher(Clock, '/fleet_recorder/progress', PROGRESS_QOS)
    follow = {'on': False}       # once on, each state is "recorded" as soon as it is in

    def on_odom(v, msg):
        log.add(v, msg)
        t_ns = cv.stamp_to_ns(msg.header.stamp)
        wrench[v].publish(cv.arrays_to_wrench(v, t_ns, [4.0, 0.0, 0.0]))
        if follow['on'] and v == names[-1]:
            progress.publish(cv.clock_cdr(t_ns))

    for v in names:         # the controllers' readers, and the recorder's
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: on_odom(v, m), STATE_QOS)
        for topic, kind in ((f'/{v}/odom', Odometry), (f'/{v}/water_velocity', TwistStamped),
                            (f'/{v}/ground_truth/odom', Odometry)):
            node.create_subscription(kind, topic, lambda data: None, STATE_QOS, raw=True)
    node.create_subscription(Clock, '/clock', lambda data: None, 10, raw=True)
    ready = node.create_publisher(String, '/fleet_recorder/ready', LATCHED_QOS)
    ready.publish(String(data='test recorder'))
    sim = procs.start_node('sim_progress', 'auv_fleet_sim', 'fleet_sim', ['--params-file', str(sim_params(
        tmp_path, name='sim_progress.yaml', wait_for_recorder=True, recorder_records_tf=False,
        recorder_max_lag_steps=lag, lockstep_timeout_s=30.0))])
    last_free_ns = lag * DT_NS                  # the gate lets the first steps out without progress
    assert spin_until(executor, lambda: all(last_free_ns in log.by_vehicle.get(v, {}) for v in names), 45,
                      watch=[sim]), sim.log_tail()
    bad = [b'\x00\x01\x00\x00\x05', b'\x00\x03\x00\x00' + bytes(8)]   # truncated; an XCDR2 header
    for data in bad:        # one at a time: the progress QoS keeps only the newest message
        progress.publish(data)
        spin_until(executor, lambda: False, 0.5)
    assert max(log.by_vehicle['auv0']) == last_free_ns, 'a malformed progress message moved the clock'
    follow['on'] = True
    progress.publish(cv.clock_cdr(last_free_ns))
    status = 'fleet_sim: inputs'
    assert spin_until(executor, lambda: diagnostics.rejected(status, '/fleet_recorder/progress') == len(bad)
                      and max(log.by_vehicle['auv0']) >= 15 * DT_NS, 30, watch=[sim]), \
        (diagnostics.latest.get(status), sim.log_tail())
    assert sim.poll() is None, sim.log_tail()
    assert warning_lines(sim.log_path, 'rejected message on /fleet_recorder/progress')
    node.destroy_node()


# ---------------------------------------------------------------------------------------------- controller
class ControllerFeeder:
    def __init__(self, context):
        from fleet_common.qos import COMMAND_QOS, STATE_QOS
        from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from fleet_msgs.msg import HandState
        self.node, self.executor = make_node(context, 'bad_feeder')
        self.diagnostics = Diagnostics(self.node)
        self.odom = self.node.create_publisher(Odometry, '/auv0/odom', STATE_QOS)
        self.water = self.node.create_publisher(TwistStamped, '/auv0/water_velocity', STATE_QOS)
        self.mu = self.node.create_publisher(AccelStamped, '/auv0/hand_accel_cmd', COMMAND_QOS)
        self.wrenches, self.hand = {}, {}
        self.subs = [self.node.create_subscription(WrenchStamped, '/auv0/wrench_cmd', self._on_wrench, COMMAND_QOS),
                     self.node.create_subscription(HandState, '/auv0/hand_state', self._on_hand, STATE_QOS)]

    def matched(self) -> bool:
        """DDS matching with the controller on every topic (a message sent before it is lost)."""
        return (all(p.get_subscription_count() > 0 for p in (self.odom, self.water, self.mu)) and
                all(s.get_publisher_count() > 0 for s in self.subs))

    def _on_wrench(self, msg):
        from fleet_common import conversions as cv
        force, torque = cv.wrench_to_arrays(msg)
        self.wrenches.setdefault(cv.stamp_to_ns(msg.header.stamp), []).append(
            (cv.tau_from_wrench(force, torque), force, torque, msg.header.frame_id))

    def _on_hand(self, msg):
        from fleet_common import conversions as cv
        self.hand.setdefault(cv.stamp_to_ns(msg.header.stamp), []).append(msg)

    def send(self, t_ns, eta, q, nu, nu_r, omega, mu, odom_frame=None, child=None, water_frame=None,
             mu_frame=None, parts=('odom', 'water', 'mu'), bytes_kind=''):
        from fleet_common import conversions as cv
        if 'odom' in parts:
            msg = cv.arrays_to_odometry('auv0', t_ns, eta, q, nu, omega)
            msg.header.frame_id = odom_frame or msg.header.frame_id
            msg.child_frame_id = child or msg.child_frame_id
            self.odom.publish(mangled(bytes_kind, msg))
        if 'water' in parts:
            msg = cv.arrays_to_twist('auv0', t_ns, nu_r, omega)
            msg.header.frame_id = water_frame or msg.header.frame_id
            self.water.publish(mangled(bytes_kind, msg))
        if 'mu' in parts:
            msg = cv.array_to_accel(t_ns, mu)
            msg.header.frame_id = mu_frame or msg.header.frame_id
            self.mu.publish(mangled(bytes_kind, msg))


def good_state(rng):
    from auv_model.lauv import quat_from_euler
    q = np.asarray(quat_from_euler(*rng.uniform([-0.2, -0.4, -3], [0.2, 0.4, 3]))).reshape(4)
    nu_r = np.array([rng.uniform(0.8, 1.5), *rng.normal(scale=0.05, size=2)])
    omega = rng.normal(scale=0.05, size=3)
    eta = rng.normal(scale=50, size=3)
    return eta, q, nu_r + rng.normal(scale=0.2, size=3), nu_r, omega, rng.normal(scale=0.05, size=3)


def bad_controller_inputs(t_ns, state):
    """(topic, kwargs for ControllerFeeder.send): every one must be rejected (20 kinds)."""
    eta, q, nu, nu_r, omega, mu = state
    past = t_ns - 3 * DT_NS
    o = dict(parts=('odom',))
    w = dict(parts=('water',))
    m = dict(parts=('mu',))
    return [
        ('odom', dict(o, t_ns=t_ns, eta=[NAN, 0, 0], q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('water_velocity', dict(w, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=[NAN, 0, 0], omega=omega, mu=mu)),
        ('hand_accel_cmd', dict(m, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=[INF, 0, 0])),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=q, nu=[0, -INF, 0], nu_r=nu_r, omega=omega, mu=mu)),
        ('odom', dict(o, t_ns=t_ns, eta=[1e7, 0, 0], q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('water_velocity', dict(w, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=[1e3, 0, 0], omega=omega, mu=mu)),
        ('hand_accel_cmd', dict(m, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=[0, 50.0, 0])),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=[0, 0, 0, 0], nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=1.5 * q, nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu, odom_frame='map')),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu,
                      child='auv1/base_link_frd')),
        ('water_velocity', dict(w, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu,
                                water_frame='auv1/base_link_frd')),
        ('hand_accel_cmd', dict(m, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu,
                                mu_frame='map')),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=[0, 0, 1e3], mu=mu,
                      child='auv9/base_link_frd')),
        ('odom', dict(o, t_ns=past, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('water_velocity', dict(w, t_ns=past, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('hand_accel_cmd', dict(m, t_ns=past, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu)),
        ('odom', dict(o, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu, bytes_kind='truncated')),
        ('water_velocity', dict(w, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu,
                                bytes_kind='frame_id without its NUL')),
        ('hand_accel_cmd', dict(m, t_ns=t_ns, eta=eta, q=q, nu=nu, nu_r=nu_r, omega=omega, mu=mu,
                                bytes_kind='truncated')),
    ]


def check_wrench(model, stamp, entries, nu_r):
    limit = model.fin_moment_limits(np.array([nu_r[0]]))[0]
    for tau, force, torque, frame in entries:
        assert np.all(np.isfinite(force)) and np.all(np.isfinite(torque)), (stamp, force, torque)
        assert 0.0 <= tau[0] <= model.params.thrust_max_n, (stamp, tau)
        assert np.all(np.abs(tau[1:]) <= limit + 1e-12), (stamp, tau, limit)
        assert torque[0] == 0.0 and frame == 'auv0/base_link_frd'


def check_hand_state(model, stamp, messages, nu_r):
    limit = model.fin_moment_limits(np.array([nu_r[0]]))[0]
    for msg in messages:
        values = [getattr(getattr(msg, f), c) for f in ('position_ned', 'velocity_ned', 'velocity_water_ned',
                                                        'accel_cmd_ned') for c in 'xyz']
        values += [msg.thrust_n, msg.pitch_moment_nm, msg.yaw_moment_nm]
        assert np.all(np.isfinite(values)), (stamp, values)
        assert 0.0 <= msg.thrust_n <= model.params.thrust_max_n
        assert abs(msg.pitch_moment_nm) <= limit[0] + 1e-12 and abs(msg.yaw_moment_nm) <= limit[1] + 1e-12


def test_controller_rejects_bad_inputs_and_answers_the_good_ones(procs, ros_in_test, tmp_path):
    from auv_model.lauv import LauvModel, rotation_matrices
    from auv_model.params import load_params
    from hand_position_ctrl.core import HandPositionController

    proc = procs.start_node('ctrl', 'hand_position_ctrl', 'hand_position_controller',
                            ['--params-file', str(controller_params(tmp_path)), '-r', '__ns:=/auv0'])
    feeder = ControllerFeeder(ros_in_test)
    assert spin_until(feeder.executor, feeder.matched, 30, watch=[proc]), proc.log_tail()
    model = LauvModel(load_params(NOMINAL))
    core = HandPositionController(model, h=1.0)
    rng = np.random.default_rng(7)
    sent = {'odom': 0, 'water_velocity': 0, 'hand_accel_cmd': 0}
    states = {}
    cycle = 0
    kinds = len(bad_controller_inputs(0, good_state(rng)))

    def step(k, state):
        nonlocal cycle
        t_ns = k * DT_NS
        states[t_ns] = state
        if 5 <= k < 15:                # bad ones first, some with the stamp of the good state to come
            for _ in range(5):
                topic, kwargs = bad_controller_inputs(t_ns, state)[cycle % kinds]
                cycle += 1
                feeder.send(**kwargs)
                sent[topic] += 1
        eta, q, nu, nu_r, omega, mu = state
        feeder.send(t_ns, eta, q, nu, nu_r, omega, mu)
        return t_ns

    for k in range(32):
        state = good_state(rng)
        t_ns = step(k, state)
        assert spin_until(feeder.executor, lambda: t_ns in feeder.wrenches and t_ns in feeder.hand, 10,
                          watch=[proc]), f'no answer for {t_ns}: {proc.log_tail()}'
        eta, q, nu, nu_r, omega, mu = state
        want = core.command(rotation_matrices(q[None, :]), nu_r[None, :], omega[None, :], mu[None, :])[0][0]
        for tau, *_ in feeder.wrenches[t_ns]:
            np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-12)
    assert sum(sent.values()) == 50
    status = 'hand_position_controller: auv0'
    d = feeder.diagnostics
    assert spin_until(feeder.executor, lambda: all(d.rejected(status, t) >= n for t, n in sent.items()), 10,
                      watch=[proc]), ({t: d.rejected(status, t) for t in sent}, sent)
    assert {t: d.rejected(status, t) for t in sent} == sent        # each one counted once
    assert int(d.value(status, 'rejected_total')) == sum(sent.values())
    assert d.value(status, 'failsafe') == 'False'

    # A valid-looking odometry stamped far in the future (a clock glitch upstream): the controller
    # may lose a few states, but it recovers on the good timeline without sending anything bad.
    eta, q, nu, nu_r, omega, mu = good_state(rng)
    feeder.send(32 * DT_NS + 10**15, eta, q, nu, nu_r, omega, mu, parts=('odom',))
    for k in range(33, 40):     # states the controller drops are not answered: a bounded wait each
        t_ns = step(k, good_state(rng))
        spin_until(feeder.executor, lambda: t_ns in feeder.wrenches, 1.0, watch=[proc])
    assert spin_until(feeder.executor, lambda: 39 * DT_NS in feeder.wrenches, 10, watch=[proc]), proc.log_tail()
    answered = [k for k in range(33, 40) if k * DT_NS in feeder.wrenches]
    assert answered and answered[-1] == 39 and answered == list(range(answered[0], 40)), answered
    assert answered[0] <= 36, f'still not answering 3 states after the glitch: {answered}'
    for k in answered:
        eta, q, nu, nu_r, omega, mu = states[k * DT_NS]
        want = core.command(rotation_matrices(q[None, :]), nu_r[None, :], omega[None, :], mu[None, :])[0][0]
        np.testing.assert_allclose(feeder.wrenches[k * DT_NS][-1][0], want, rtol=1e-12, atol=1e-12)

    for stamp, entries in feeder.wrenches.items():
        assert stamp in states, f'a wrench stamped {stamp} that no good state had'
        check_wrench(model, stamp, entries, states[stamp][3])
    for stamp, messages in feeder.hand.items():
        check_hand_state(model, stamp, messages, states[stamp][3])
    assert proc.poll() is None, proc.log_tail()
    warnings = warning_lines(proc.log_path, 'rejected message on')
    assert 1 <= len(warnings) <= sum(sent.values()) // 5, f'{len(warnings)} warning lines'


# ---------------------------------------------------------------------------------------------- supervisor
NAMES = ['auv0', 'auv1', 'auv2']
OBSTACLE = [100.0, -10.0, 0.0, 0.0, 0.0, 0.0, 10.0, 20.0]
H = 1.0


class SupervisorFeeder:
    def __init__(self, context):
        from fleet_common.qos import COMMAND_QOS, LATCHED_QOS, STATE_QOS, STATUS_QOS
        from geometry_msgs.msg import AccelStamped
        from nav_msgs.msg import Odometry
        from fleet_msgs.msg import FleetStatus, ObstacleTrackArray
        self.node, self.executor = make_node(context, 'bad_fleet')
        self.diagnostics = Diagnostics(self.node)
        self.odom = {v: self.node.create_publisher(Odometry, f'/{v}/odom', STATE_QOS) for v in NAMES}
        self.obstacles = self.node.create_publisher(ObstacleTrackArray, '/obstacles', LATCHED_QOS)
        self.mu = {v: {} for v in NAMES}
        self.status = {}
        for v in NAMES:
            self.node.create_subscription(AccelStamped, f'/{v}/hand_accel_cmd',
                                          lambda m, v=v: self._on_mu(v, m), COMMAND_QOS)
        self.node.create_subscription(FleetStatus, '/fleet/status', self._on_status, STATUS_QOS)
        hands = np.array([-5.0, -100.0, 18.0]) + np.array([[0, -15, -7], [0, 15, -7], [0, 0, 14.0]])
        self.eta0 = hands - np.array([H, 0, 0])
        self.nu = np.array([1.0, 0.25, 0.05])

    def matched(self) -> bool:
        """DDS matching with the supervisor's odometry and obstacle subscriptions."""
        return all(p.get_subscription_count() > 0 for p in [*self.odom.values(), self.obstacles])

    def obstacles_acknowledged(self, timeout_s: float = 10.0):
        """The supervisor's reader has the obstacle list (it arrives before what is sent next)."""
        from rclpy.duration import Duration
        assert self.obstacles.wait_for_all_acked(Duration(seconds=timeout_s)), 'obstacles not acknowledged'

    def _on_mu(self, v, msg):
        from fleet_common import conversions as cv
        self.mu[v].setdefault(cv.stamp_to_ns(msg.header.stamp), []).append(cv.accel_to_array(msg))

    def _on_status(self, msg):
        from fleet_common import conversions as cv
        self.status.setdefault(cv.stamp_to_ns(msg.header.stamp), []).append(msg)

    def state(self, k):
        return self.eta0 + self.nu * (k * DT_NS * 1e-9)

    def publish_odom(self, vehicle, t_ns, eta, q=(1.0, 0, 0, 0), nu=None, frame=None, child=None, bytes_kind=''):
        from fleet_common import conversions as cv
        msg = cv.arrays_to_odometry(vehicle, t_ns, eta, q, self.nu if nu is None else nu, np.zeros(3))
        msg.header.frame_id = frame or msg.header.frame_id
        msg.child_frame_id = child or msg.child_frame_id
        self.odom[vehicle].publish(mangled(bytes_kind, msg))

    def publish_good(self, k):
        eta = self.state(k)
        for i, v in enumerate(NAMES):
            self.publish_odom(v, k * DT_NS, eta[i])

    def publish_obstacles(self, ids, rows, frame=None, track_frame=None):
        from fleet_common import conversions as cv
        msg = cv.array_to_obstacles(0, ids, rows)
        msg.header.frame_id = frame or msg.header.frame_id
        for track in msg.obstacles:
            track.header.frame_id = track_frame or track.header.frame_id
        self.obstacles.publish(msg)


def bad_supervisor_inputs(feeder, k):
    """(odometry kinds, obstacle kinds): callables publishing one message each that must be
    rejected, with their topic (11 + 9 kinds)."""
    t_ns = k * DT_NS
    eta = feeder.state(k)
    past = t_ns - 3 * DT_NS
    row = np.array(OBSTACLE)
    odometry = [
        ('/auv0/odom', lambda: feeder.publish_odom('auv0', t_ns, [NAN, 0, 0])),
        ('/auv1/odom', lambda: feeder.publish_odom('auv1', t_ns, eta[1], nu=[INF, 0, 0])),
        ('/auv2/odom', lambda: feeder.publish_odom('auv2', t_ns, [2e6, 0, 0])),
        ('/auv0/odom', lambda: feeder.publish_odom('auv0', t_ns, eta[0], q=(0.0, 0, 0, 0))),
        ('/auv1/odom', lambda: feeder.publish_odom('auv1', t_ns, eta[1], q=(2.0, 0, 0, 0))),
        ('/auv2/odom', lambda: feeder.publish_odom('auv2', t_ns, eta[2], frame='map')),
        ('/auv0/odom', lambda: feeder.publish_odom('auv0', t_ns, eta[0], child='auv1/base_link_frd')),
        ('/auv1/odom', lambda: feeder.publish_odom('auv1', t_ns, eta[1], child='auv9/base_link_frd')),
        ('/auv2/odom', lambda: feeder.publish_odom('auv2', past, feeder.state(k - 3)[2])),
        ('/auv0/odom', lambda: feeder.publish_odom('auv0', t_ns, eta[0], bytes_kind='truncated')),
        ('/auv1/odom', lambda: feeder.publish_odom('auv1', t_ns, eta[1], bytes_kind='frame_id without its NUL')),
    ]
    obstacles = [
        ('/obstacles', lambda: feeder.publish_obstacles([f'o{j}' for j in range(300)], np.tile(row, (300, 1)))),
        ('/obstacles', lambda: feeder.publish_obstacles(['cylinder'], [[*row[:6], NAN, 20.0]])),
        ('/obstacles', lambda: feeder.publish_obstacles(['cylinder'], [[NAN, *row[1:]]])),
        ('/obstacles', lambda: feeder.publish_obstacles(['cylinder'], [[*row[:3], 0.0, INF, 0.0, *row[6:]]])),
        ('/obstacles', lambda: feeder.publish_obstacles(['a', 'a'], [row, row + [50, 0, 0, 0, 0, 0, 0, 0]])),
        ('/obstacles', lambda: feeder.publish_obstacles(['cylinder'], [row], frame='map')),
        ('/obstacles', lambda: feeder.publish_obstacles(['cylinder'], [[*row[:6], 10.0, 5.0]])),
        ('/obstacles', lambda: feeder.publish_obstacles(['cylinder'], [row], track_frame='auv0/base_link_frd')),
        ('/obstacles', lambda: feeder.publish_obstacles([''], [row])),
    ]
    return odometry, obstacles


def check_status(messages):
    for msg in messages:
        scalars = [msg.xi, msg.xi_rate, msg.path_error_m, msg.formation_error_m, msg.barycenter_ned.x,
                   msg.barycenter_ned.y, msg.barycenter_ned.z, msg.los_velocity_ned.x, msg.los_velocity_ned.y,
                   msg.los_velocity_ned.z, msg.path_point_ned.x, msg.path_point_ned.y, msg.path_point_ned.z]
        assert np.all(np.isfinite(scalars)), scalars
        active = [v not in msg.stale_vehicles for v in msg.vehicle_names]
        per_vehicle = np.array(msg.formation_error_per_vehicle_m)
        assert np.all(np.isfinite(per_vehicle[active])), per_vehicle
        assert list(msg.vehicle_names) == NAMES


def test_supervisor_rejects_bad_inputs_and_commands_from_the_good_ones(procs, ros_in_test, tmp_path):
    from nsb_controller.nsb import NsbSupervisor
    from nsb_controller.parameters import mission_config_from_parameters
    from fleet_common import validation as val
    from fleet_scenario import scenario as scn
    from faults_helpers import PAPER

    proc = procs.start_node('sup', 'nsb_controller', 'nsb_supervisor',
                            ['--params-file', str(supervisor_params(tmp_path))])
    feeder = SupervisorFeeder(ros_in_test)
    assert spin_until(feeder.executor, feeder.matched, 30, watch=[proc]), proc.log_tail()
    feeder.publish_obstacles(['cylinder'], [OBSTACLE])
    feeder.obstacles_acknowledged()      # taken before the first odometry comes
    _, config = mission_config_from_parameters(scn.supervisor_parameters(scn.load(PAPER)))
    core = NsbSupervisor(config)
    sent = {}
    cycle = 0
    for k in range(30):
        t_ns = k * DT_NS
        if 5 <= k < 15:
            # 4 bad odometry messages and 1 bad obstacle list per step: /obstacles is latched with
            # depth 1 (only the newest list matters), so a burst on it would be coalesced.
            odometry, obstacles = bad_supervisor_inputs(feeder, k)
            for topic, publish in [odometry[(cycle + j) % len(odometry)] for j in range(4)] + \
                    [obstacles[(k - 5) % len(obstacles)]]:
                publish()
                sent[topic] = sent.get(topic, 0) + 1
            cycle += 4
        feeder.publish_good(k)
        assert spin_until(feeder.executor, lambda: all(t_ns in feeder.mu[v] for v in NAMES) and
                          t_ns in feeder.status, 10, watch=[proc]), proc.log_tail()
        eta = feeder.state(k)
        out = core.step(eta + np.array([H, 0, 0]), np.tile(feeder.nu, (3, 1)), np.array([OBSTACLE]), dt=0.1)
        for i, v in enumerate(NAMES):
            for mu in feeder.mu[v][t_ns]:
                np.testing.assert_allclose(mu, out.mu_ned[i], rtol=1e-9, atol=1e-12)
        assert not feeder.status[t_ns][-1].stale_vehicles
    assert sum(sent.values()) == 50
    d = feeder.diagnostics
    assert spin_until(feeder.executor, lambda: all(d.rejected('nsb_supervisor', t) >= n for t, n in sent.items()),
                      10, watch=[proc]), ({t: d.rejected('nsb_supervisor', t) for t in sent}, sent)
    assert {t: d.rejected('nsb_supervisor', t) for t in sent} == sent
    assert feeder.status[29 * DT_NS][-1].rejected_messages == 50

    # An empty obstacle list is valid (no obstacles): accepted, not counted.
    feeder.publish_obstacles([], np.zeros((0, 8)))
    feeder.obstacles_acknowledged()
    diag_before = d.messages
    # One odometry stamped far in the future: the supervisor recovers on the good timeline.
    feeder.publish_odom('auv0', 30 * DT_NS + 10**15, feeder.state(30)[0])
    for k in range(31, 40):
        t_ns = k * DT_NS
        feeder.publish_good(k)
        spin_until(feeder.executor, lambda: all(t_ns in feeder.mu[v] for v in NAMES), 1.0, watch=[proc])
    assert all(39 * DT_NS in feeder.mu[v] for v in NAMES), proc.log_tail()
    assert spin_until(feeder.executor, lambda: 39 * DT_NS in feeder.status, 5)
    assert not feeder.status[39 * DT_NS][-1].stale_vehicles
    # The empty list was not counted as a rejection (diagnostics published after it).
    assert spin_until(feeder.executor, lambda: d.messages > diag_before, 5)
    assert d.rejected('nsb_supervisor', '/obstacles') == sent['/obstacles']
    assert proc.poll() is None, proc.log_tail()
    for v in NAMES:
        for stamp, values in feeder.mu[v].items():
            for mu in values:
                assert np.all(np.isfinite(mu)) and np.linalg.norm(mu) <= val.MAX_HAND_ACCEL_MPS2, (v, stamp, mu)
    for messages in feeder.status.values():
        check_status(messages)
    warnings = warning_lines(proc.log_path, 'rejected message on')
    assert 1 <= len(warnings) <= sum(sent.values()) // 5, f'{len(warnings)} warning lines'
