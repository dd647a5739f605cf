"""hand_position_controller as its own process: answers each state with the wrench the core
computes, goes to the failsafe output when mu stops and comes back when it resumes, rejects
malformed input, and hosts several vehicles in one process."""
import numpy as np
import pytest

from harness import NOMINAL, make_node, params_file, spin_until

pytestmark = pytest.mark.ros

DT_NS = 100_000_000
WARM_UP_START_NS = -20 * 1_000_000_000      # stamps before the tests' first (0)


class Feeder:
    """Plays simulator and supervisor for one or more vehicles; collects the wrenches."""

    def __init__(self, context, vehicles):
        from fleet_common.qos import COMMAND_QOS, STATE_QOS
        from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
        from nav_msgs.msg import Odometry
        from fleet_msgs.msg import HandState
        self.node, self.executor = make_node(context, 'feeder')
        self.vehicles = vehicles
        self.wrenches = {v: {} for v in vehicles}
        self.hand = {v: [] for v in vehicles}
        self.odom_pub = {v: self.node.create_publisher(Odometry, f'/{v}/odom', STATE_QOS) for v in vehicles}
        self.water_pub = {v: self.node.create_publisher(TwistStamped, f'/{v}/water_velocity', STATE_QOS)
                          for v in vehicles}
        self.mu_pub = {v: self.node.create_publisher(AccelStamped, f'/{v}/hand_accel_cmd', COMMAND_QOS)
                       for v in vehicles}
        self.subs = []
        for v in vehicles:
            self.subs.append(self.node.create_subscription(WrenchStamped, f'/{v}/wrench_cmd',
                                                           lambda m, v=v: self._on_wrench(v, m), COMMAND_QOS))
            self.subs.append(self.node.create_subscription(HandState, f'/{v}/hand_state', self.hand[v].append,
                                                           STATE_QOS))

    def _on_wrench(self, v, msg):
        from fleet_common import conversions as cv
        force, torque = cv.wrench_to_arrays(msg)
        self.wrenches[v][cv.stamp_to_ns(msg.header.stamp)] = (cv.tau_from_wrench(force, torque), msg)

    def wait_for_match(self, proc, timeout_s=30):
        """Every publisher and subscription of the test matched with the controller's (DDS matching,
        not only the graph: a message sent before it would be lost), then one warm-up answer per
        vehicle (_warm_up)."""
        pubs = [*self.odom_pub.values(), *self.water_pub.values(), *self.mu_pub.values()]
        ok = spin_until(self.executor, lambda: all(p.get_subscription_count() > 0 for p in pubs) and
                        all(s.get_publisher_count() > 0 for s in self.subs), timeout_s, watch=[proc])
        assert ok, proc.log_tail()
        for v in self.vehicles:
            self._warm_up(v, proc)

    def _warm_up(self, v, proc, tries=150):
        """One answered state before the test's first stamp (0). From here we see our readers match
        the controller's writers, not its writers match our readers: until they do, its answer is
        lost (a volatile writer keeps nothing for a reader it has not matched yet). So a state with
        its mu goes out at new stamps, before 0, until one is answered."""
        from auv_model.lauv import quat_from_euler
        state = (np.zeros(3), np.asarray(quat_from_euler(0.0, 0.0, 0.0)).reshape(4), np.array([1.0, 0, 0]),
                 np.array([1.0, 0, 0]), np.zeros(3))
        for k in range(tries):
            t_ns = WARM_UP_START_NS + k * DT_NS
            self.send_state(v, t_ns, state, mu=np.zeros(3))
            if spin_until(self.executor, lambda: self.wrenches[v], 1.0, watch=[proc]):
                break
        else:
            raise AssertionError(f'{v}: no warm-up state answered: {proc.log_tail()}')
        # The answers come in order: once the last state's is in, no warm-up answer is on its way.
        assert spin_until(self.executor, lambda: t_ns in self.wrenches[v], 10, watch=[proc]), proc.log_tail()
        self.wrenches[v].clear()
        self.hand[v].clear()

    def set_parameter(self, vehicle, name, value):
        from faults_helpers import set_parameter
        return set_parameter(self.executor, self.node, f'/{vehicle}/hand_position_controller/set_parameters',
                             name, value)

    def send_state(self, v, t_ns, state, child=None, mu=None):
        from fleet_common import conversions as cv
        eta, q, nu, nu_r, omega = state
        odom = cv.arrays_to_odometry(v, t_ns, eta, q, nu, omega)
        if child is not None:
            odom.child_frame_id = child
        self.odom_pub[v].publish(odom)
        self.water_pub[v].publish(cv.arrays_to_twist(v, t_ns, nu_r, omega))
        if mu is not None:
            self.mu_pub[v].publish(cv.array_to_accel(t_ns, mu))

    def answer(self, v, t_ns, proc, timeout_s=10):
        assert spin_until(self.executor, lambda: t_ns in self.wrenches[v], timeout_s, watch=[proc]), \
            f'no wrench for {v} at {t_ns}: {proc.log_tail()}'
        return self.wrenches[v][t_ns][0]


def random_state(rng):
    from auv_model.lauv import quat_from_euler
    q = np.asarray(quat_from_euler(*rng.uniform([-0.2, -0.4, -3], [0.2, 0.4, 3]))).reshape(4)
    nu_r = np.array([rng.uniform(0.8, 1.5), *rng.normal(scale=0.05, size=2)])
    omega = rng.normal(scale=0.05, size=3)
    eta = rng.normal(scale=50, size=3)
    return eta, q, nu_r + rng.normal(scale=0.2, size=3), nu_r, omega


def controller_params(tmp_path, **extra):
    # mu_wait_s: mu sent with a state is always waited for, however loaded the machine; tests
    # of what happens without mu shorten it at run time.
    params = {'vehicle_model_file': str(NOMINAL), 'hand_length_m': 1.0, 'mu_timeout_s': 0.5,
              'mu_wait_s': 10.0, 'failsafe_thrust_n': 1.5, **extra}
    return params_file(tmp_path / 'ctrl.yaml', '/**', params)


def test_answers_with_the_core_wrench_then_failsafe_and_back(procs, ros_in_test, tmp_path):
    from auv_model.lauv import LauvModel, rotation_matrices
    from auv_model.params import load_params
    from hand_position_ctrl.core import HandPositionController

    proc = procs.start_node('ctrl', 'hand_position_ctrl', 'hand_position_controller',
                            ['--params-file', str(controller_params(tmp_path)), '-r', '__ns:=/auv0'])
    feeder = Feeder(ros_in_test, ['auv0'])
    feeder.wait_for_match(proc)
    core = HandPositionController(LauvModel(load_params(NOMINAL)), h=1.0)
    rng = np.random.default_rng(3)
    t_ns = 0
    for k in range(10):           # mu for every state: the wrench is exactly the core's
        state = random_state(rng)
        mu = rng.normal(scale=0.05, size=3)
        feeder.send_state('auv0', t_ns, state, mu=mu)
        got = feeder.answer('auv0', t_ns, proc)
        R = rotation_matrices(state[1][None, :])
        want = core.command(R, state[3][None, :], state[4][None, :], mu[None, :])[0][0]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        t_ns += DT_NS
    last_mu_ns = t_ns - DT_NS
    assert feeder.set_parameter('auv0', 'mu_wait_s', 0.05).successful   # no mu is coming now
    answers = []
    for k in range(10):           # mu stops: held mu for 0.5 s of stamps, then the failsafe output
        feeder.send_state('auv0', t_ns, random_state(rng))
        answers.append((t_ns, feeder.answer('auv0', t_ns, proc)))
        t_ns += DT_NS
    for stamp, tau in answers:
        if stamp - last_mu_ns > 500_000_000:
            np.testing.assert_array_equal(tau, [1.5, 0.0, 0.0])
        else:
            assert tau[1] != 0.0 or tau[2] != 0.0
    assert any(np.array_equal(tau, [1.5, 0.0, 0.0]) for _, tau in answers)
    assert feeder.hand['auv0'][-1].failsafe
    state = random_state(rng)     # mu resumes: back to the core's wrench at once
    mu = np.array([0.02, -0.01, 0.0])
    feeder.send_state('auv0', t_ns, state, mu=mu)
    want = core.command(rotation_matrices(state[1][None, :]), state[3][None, :], state[4][None, :],
                        mu[None, :])[0][0]
    # The state may be answered with the failsafe first; mu for the same stamp then re-answers it.
    assert spin_until(feeder.executor, lambda: t_ns in feeder.wrenches['auv0'] and
                      not np.array_equal(feeder.wrenches['auv0'][t_ns][0], [1.5, 0, 0]), 10, watch=[proc])
    got = feeder.wrenches['auv0'][t_ns][0]
    R = rotation_matrices(state[1][None, :])
    np.testing.assert_allclose(got, core.command(R, state[3][None, :], state[4][None, :], mu[None, :])[0][0],
                               rtol=1e-12, atol=1e-12)
    spin_until(feeder.executor, lambda: feeder.hand['auv0'] and not feeder.hand['auv0'][-1].failsafe, 5)
    assert not feeder.hand['auv0'][-1].failsafe
    log = proc.log_path.read_text()
    assert 'failsafe output' in log and 'leaving failsafe' in log


def test_malformed_input_is_rejected_never_passed_on(procs, ros_in_test, tmp_path):
    proc = procs.start_node('ctrl', 'hand_position_ctrl', 'hand_position_controller',
                            ['--params-file', str(controller_params(tmp_path)), '-r', '__ns:=/auv0'])
    feeder = Feeder(ros_in_test, ['auv0'])
    feeder.wait_for_match(proc)
    rng = np.random.default_rng(5)
    good = random_state(rng)
    feeder.send_state('auv0', 0, good, mu=np.zeros(3))
    feeder.answer('auv0', 0, proc)
    bad_states = [
        (good[0], np.zeros(4), *good[2:]),                       # zero quaternion
        (np.array([np.nan, 0, 0]), *good[1:]),                   # NaN position
        (good[0], good[1], good[2], np.array([1e3, 0, 0]), good[4]),  # absurd water speed
    ]
    for k, bad in enumerate(bad_states, start=1):
        feeder.send_state('auv0', k * DT_NS, bad, mu=np.zeros(3))
    feeder.send_state('auv0', 9 * DT_NS, good, child='auv9/base_link_frd', mu=np.zeros(3))   # wrong frame
    from fleet_common import conversions as cv
    feeder.mu_pub['auv0'].publish(cv.array_to_accel(10 * DT_NS, [np.inf, 0, 0]))
    # Handshake: a good state with its mu, answered with that mu, comes after every bad message
    # on each topic (one publisher per topic keeps the order), so all of them were handled.
    mu = np.array([0.01, -0.02, 0.0])
    feeder.send_state('auv0', 11 * DT_NS, good, mu=mu)
    from auv_model.lauv import LauvModel, rotation_matrices
    from auv_model.params import load_params
    from hand_position_ctrl.core import HandPositionController
    core = HandPositionController(LauvModel(load_params(NOMINAL)), h=1.0)
    want = core.command(rotation_matrices(good[1][None, :]), good[3][None, :], good[4][None, :], mu[None, :])[0][0]
    np.testing.assert_allclose(feeder.answer('auv0', 11 * DT_NS, proc), want, rtol=1e-12, atol=1e-12)
    for stamp, (tau, _) in feeder.wrenches['auv0'].items():
        assert np.all(np.isfinite(tau)), (stamp, tau)
    assert set(feeder.wrenches['auv0']) <= {0, 1 * DT_NS, 3 * DT_NS, 9 * DT_NS, 11 * DT_NS}
    assert 1 * DT_NS not in feeder.wrenches['auv0'] and 9 * DT_NS not in feeder.wrenches['auv0']
    log = proc.log_path.read_text()
    assert 'rejected message on odom' in log and 'quaternion norm' in log


def test_one_process_hosts_several_vehicles(procs, ros_in_test, tmp_path):
    """Each answers its own states; a state whose mu does not come is answered after mu_wait_s by
    every one of them (the process's one wall timer checks the waits of all its nodes)."""
    proc = procs.start_node('ctrl_group', 'hand_position_ctrl', 'hand_position_controller',
                            ['--params-file', str(controller_params(tmp_path, mu_wait_s=1.0))],
                            args=['--vehicles', 'auv0', 'auv1', 'auv2'])
    vehicles = ['auv0', 'auv1', 'auv2']
    feeder = Feeder(ros_in_test, vehicles)
    feeder.wait_for_match(proc)
    rng = np.random.default_rng(11)
    for v in vehicles:
        feeder.send_state(v, 0, random_state(rng), mu=np.array([0.01, 0.0, 0.0]))
    for v in vehicles:
        tau = feeder.answer(v, 0, proc)
        assert np.all(np.isfinite(tau)) and tau[0] > 0
        assert feeder.wrenches[v][0][1].header.frame_id == f'{v}/base_link_frd'
    for v in vehicles:
        feeder.send_state(v, DT_NS, random_state(rng))               # no mu for this stamp
    for v in vehicles:
        assert np.all(np.isfinite(feeder.answer(v, DT_NS, proc)))


def test_a_missing_mu_is_waited_for_once_per_outage(procs, ros_in_test, tmp_path):
    """mu_wait_s is spent once when mu stops, not at every state while the held mu is still fresh;
    once a mu comes the next state is waited for again: two outages, two expired waits (the
    controller's own count in /diagnostics; the old behaviour counted one per silent state, 5)."""
    from faults_helpers import Diagnostics
    proc = procs.start_node('ctrl', 'hand_position_ctrl', 'hand_position_controller', ['--params-file', str(
        controller_params(tmp_path, mu_wait_s=3.0, mu_timeout_s=5.0)), '-r', '__ns:=/auv0'])
    feeder = Feeder(ros_in_test, ['auv0'])
    diagnostics = Diagnostics(feeder.node)
    feeder.wait_for_match(proc)
    rng = np.random.default_rng(5)

    def waits_expired():
        return int(diagnostics.value('hand_position_controller: auv0', 'lockstep mu waits expired', -1))

    def step(k, with_mu):
        feeder.send_state('auv0', k * DT_NS, random_state(rng), mu=np.array([0.01, 0.0, 0.0]) if with_mu else None)
        feeder.answer('auv0', k * DT_NS, proc, timeout_s=30)

    step(0, True)
    for k in range(1, 5):                    # mu stops (the held one stays fresh): one outage
        step(k, False)
    step(5, True)                            # mu is back
    step(6, False)                           # a new outage
    assert spin_until(feeder.executor, lambda: waits_expired() >= 2, 10, watch=[proc])
    spin_until(feeder.executor, lambda: False, 1.0)      # what else is on its way
    assert waits_expired() == 2
    assert not any(m.failsafe for m in feeder.hand['auv0'])


def test_singular_hand_length_is_refused_with_the_reason(procs, tmp_path):
    proc = procs.start_node('ctrl', 'hand_position_ctrl', 'hand_position_controller',
                            ['--params-file', str(controller_params(tmp_path, hand_length_m=0.155,
                                                                    actuation='fins')), '-r', '__ns:=/auv0'])
    code = proc.popen.wait(30)
    log = proc.log_path.read_text()
    assert code == 2, log
    assert 'hand_length_m' in log
