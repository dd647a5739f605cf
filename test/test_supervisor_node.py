"""nsb_supervisor as its own process: fed odometry and obstacles from another process, it
publishes mu for every vehicle and a status that matches the core, flags a vehicle whose
odometry stops, never publishes NaN, and refuses invalid parameters naming them."""
import numpy as np
import pytest

from harness import make_node, params_file, spin_until

pytestmark = pytest.mark.ros

NAMES = ['auv0', 'auv1', 'auv2']
DT_NS = 100_000_000
H = 1.0


def supervisor_params(tmp_path, **extra):
    from fleet_scenario import scenario as scn
    sc = scn.load(__import__('harness').REPO / 'config' / 'scenarios' / 'paper_spiral.yaml')
    params = scn.supervisor_parameters(sc)
    params.update({'lockstep_wait_s': 0.2, 'state_timeout_s': 0.5, **extra})
    params = {k: ('.nan' if isinstance(v, float) and np.isnan(v) else v) for k, v in params.items()}
    path = params_file(tmp_path / 'sup.yaml', 'nsb_supervisor', params)
    path.write_text(path.read_text().replace("'.nan'", '.nan'))
    return path


class Fleet:
    """Feeds straight-line odometry for the paper's start; collects mu and status."""

    def __init__(self, context):
        from fleet_common.qos import COMMAND_QOS, LATCHED_QOS, STATE_QOS, STATUS_QOS
        from geometry_msgs.msg import AccelStamped
        from nav_msgs.msg import Odometry
        from fleet_msgs.msg import FleetStatus, ObstacleTrackArray
        self.node, self.executor = make_node(context, 'fleet_feeder')
        self.odom_pub = {v: self.node.create_publisher(Odometry, f'/{v}/odom', STATE_QOS) for v in NAMES}
        self.obstacle_pub = self.node.create_publisher(ObstacleTrackArray, '/obstacles', LATCHED_QOS)
        self.mu = {v: {} for v in NAMES}
        self.status = {}
        for v in NAMES:
            self.node.create_subscription(AccelStamped, f'/{v}/hand_accel_cmd',
                                          lambda m, v=v: self._on_mu(v, m), COMMAND_QOS)
        self.node.create_subscription(FleetStatus, '/fleet/status', self._on_status, STATUS_QOS)
        from visualization_msgs.msg import MarkerArray
        self.markers = []
        self.node.create_subscription(MarkerArray, '/fleet/markers', self.markers.append, 10)
        hands = np.array([-5.0, -100.0, 18.0]) + np.array([[0, -15, -7], [0, 15, -7], [0, 0, 14.0]])
        self.eta0 = hands - np.array([H, 0, 0])
        self.current = np.array([0.0, 0.25, 0.05])

    def matched(self, obstacles=True) -> bool:
        """DDS matching with the supervisor's subscriptions (a message sent before it is lost)."""
        pubs = [*self.odom_pub.values(), *([self.obstacle_pub] if obstacles else [])]
        return all(p.get_subscription_count() > 0 for p in pubs)

    def obstacle_acknowledged(self, timeout_s: float = 10.0):
        """The supervisor's reader has the obstacle list, so it is taken before later odometry."""
        from rclpy.duration import Duration
        assert self.obstacle_pub.wait_for_all_acked(Duration(seconds=timeout_s)), 'obstacles not acknowledged'

    def _on_mu(self, v, msg):
        from fleet_common import conversions as cv
        self.mu[v][cv.stamp_to_ns(msg.header.stamp)] = cv.accel_to_array(msg)

    def _on_status(self, msg):
        from fleet_common import conversions as cv
        self.status[cv.stamp_to_ns(msg.header.stamp)] = msg

    def state(self, k):
        t = k * DT_NS * 1e-9
        nu = np.array([1.0, 0.0, 0.0]) + self.current       # heading +x: body = world axes
        eta = self.eta0 + nu * t
        return eta, nu

    def publish(self, k, vehicles=NAMES):
        from fleet_common import conversions as cv
        eta, nu = self.state(k)
        for i, v in enumerate(NAMES):
            if v in vehicles:
                self.odom_pub[v].publish(cv.arrays_to_odometry(v, k * DT_NS, eta[i], [1.0, 0, 0, 0], nu, np.zeros(3)))

    def publish_obstacle(self):
        from fleet_common import conversions as cv
        self.obstacle_pub.publish(cv.array_to_obstacles(0, ['cylinder'], [[100, -10, 0, 0, 0, 0, 10, 20]]))


def test_mu_for_every_vehicle_and_status_match_the_core(procs, ros_in_test, tmp_path):
    from nsb_controller.nsb import NsbSupervisor
    from nsb_controller.parameters import mission_config_from_parameters
    from fleet_scenario import scenario as scn

    proc = procs.start_node('sup', 'nsb_controller', 'nsb_supervisor',
                            ['--params-file', str(supervisor_params(tmp_path))])
    fleet = Fleet(ros_in_test)
    assert spin_until(fleet.executor, fleet.matched, 30, watch=[proc]), proc.log_tail()
    fleet.publish_obstacle()
    fleet.obstacle_acknowledged()
    sc = scn.load(__import__('harness').REPO / 'config' / 'scenarios' / 'paper_spiral.yaml')
    _, config = mission_config_from_parameters(scn.supervisor_parameters(sc))
    core = NsbSupervisor(config)
    obstacles = np.array([[100, -10, 0, 0, 0, 0, 10, 20.0]])
    for k in range(15):
        fleet.publish(k)
        t_ns = k * DT_NS
        assert spin_until(fleet.executor, lambda: all(t_ns in fleet.mu[v] for v in NAMES) and t_ns in fleet.status,
                          10, watch=[proc]), proc.log_tail()
        eta, nu = fleet.state(k)
        out = core.step(eta + np.array([H, 0, 0]), np.tile(nu, (3, 1)), obstacles, dt=0.1)
        got = np.array([fleet.mu[v][t_ns] for v in NAMES])
        np.testing.assert_allclose(got, out.mu_ned, rtol=1e-9, atol=1e-12)
        status = fleet.status[t_ns]
        assert status.xi == pytest.approx(out.xi, abs=1e-12)
        assert status.formation_error_m == pytest.approx(out.formation_error, abs=1e-9)
        assert status.path_error_m == pytest.approx(out.path_error, abs=1e-9)
        assert status.colav_active == out.colav_active
        assert status.obstacle_avoidance_active == out.obstacle_avoidance_active
        assert list(status.vehicle_names) == NAMES and not status.stale_vehicles
        assert np.all(np.isfinite(got))
    assert spin_until(fleet.executor, lambda: len(fleet.markers) >= 2, 5)
    from fleet_common import conversions as cv
    last = fleet.markers[-1]
    t_ns = cv.stamp_to_ns(last.markers[0].header.stamp)
    by_ns = {}
    for m in last.markers:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == 'world_ned'
    kinds = ('vehicle_hull', 'vehicle_nose', 'vehicle_rudders', 'vehicle_stern_planes', 'vehicle_name',
             'hand_point', 'hand_velocity', 'formation_slot')
    assert all(len(by_ns[ns]) == 3 for ns in kinds), {ns: len(v) for ns, v in by_ns.items()}
    from auv_model.geometry import LAUV, Q_Z_TO_X
    eta, nu = fleet.state(t_ns // DT_NS)
    xyz = lambda p: [p.x, p.y, p.z]                                    # noqa: E731
    for i in range(3):
        hull, nose, name, hand, velocity = (by_ns[ns][i] for ns in ('vehicle_hull', 'vehicle_nose', 'vehicle_name',
                                                                    'hand_point', 'hand_velocity'))
        # Heading +x (identity attitude): the hull's axis (a cylinder's z) lies along north, the nose
        # ahead of the body origin, the hull 1.1 m long overall.
        o = hull.pose.orientation
        np.testing.assert_allclose([o.w, o.x, o.y, o.z], Q_Z_TO_X, atol=1e-12)
        np.testing.assert_allclose(xyz(nose.pose.position), eta[i] + [0.5 * (LAUV.length_m - LAUV.diameter_m), 0, 0])
        assert hull.scale.z + 0.5 * nose.scale.x == pytest.approx(1.1)
        assert name.text == NAMES[i]
        np.testing.assert_allclose(xyz(hand.pose.position), eta[i] + [H, 0, 0], atol=1e-9)
        np.testing.assert_allclose([xyz(p) for p in velocity.points], [eta[i] + [H, 0, 0], eta[i] + [H, 0, 0] + 5 * nu],
                                   atol=1e-9)
    assert len(by_ns['path'][0].points) == 200 and len(by_ns['colav_pairs'][0].points) == 6
    (body,), (ring,) = by_ns['obstacles'], by_ns['avoidance_radius']
    assert (body.scale.x, ring.scale.x) == (20.0, 40.0)
    assert (body.pose.position.x, body.pose.position.y) == (100.0, -10.0)


def test_realtime_update_waits_its_delay_and_computes_the_same_mu(procs, ros_in_test, tmp_path):
    """time_mode realtime: mu for a step comes realtime_update_delay_s (wall) after its last odometry,
    not before, and is the mu of those states."""
    import time
    from geometry_msgs.msg import AccelStamped
    delay_s = 0.05
    proc = procs.start_node('sup', 'nsb_controller', 'nsb_supervisor', ['--params-file', str(supervisor_params(
        tmp_path, time_mode='realtime', realtime_update_delay_s=delay_s, markers_rate_hz=0.0))])
    fleet = Fleet(ros_in_test)
    received = {}
    for v in NAMES:
        fleet.node.create_subscription(AccelStamped, f'/{v}/hand_accel_cmd', lambda m, v=v: received.setdefault(
            (v, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), time.monotonic()), 10)
    assert spin_until(fleet.executor, fleet.matched, 30, watch=[proc]), proc.log_tail()
    fleet.publish_obstacle()
    fleet.obstacle_acknowledged()
    waits = []
    for k in range(6):
        sent = time.monotonic()
        fleet.publish(k)
        t_ns = k * DT_NS
        assert spin_until(fleet.executor, lambda: all((v, t_ns) in received and t_ns in fleet.mu[v] for v in NAMES),
                          10, watch=[proc]), proc.log_tail()
        waits.append(min(received[(v, t_ns)] for v in NAMES) - sent)
    assert min(waits) >= delay_s, waits
    # What is computed is the lockstep supervisor's: the core's mu for those states.
    from nsb_controller.nsb import NsbSupervisor
    from nsb_controller.parameters import mission_config_from_parameters
    from fleet_scenario import scenario as scn
    sc = scn.load(__import__('harness').REPO / 'config' / 'scenarios' / 'paper_spiral.yaml')
    core = NsbSupervisor(mission_config_from_parameters(scn.supervisor_parameters(sc))[1])
    obstacles = np.array([[100, -10, 0, 0, 0, 0, 10, 20.0]])
    for k in range(6):
        eta, nu = fleet.state(k)
        out = core.step(eta + np.array([H, 0, 0]), np.tile(nu, (3, 1)), obstacles, dt=0.1)
        got = np.array([fleet.mu[v][k * DT_NS] for v in NAMES])
        np.testing.assert_allclose(got, out.mu_ned, rtol=1e-9, atol=1e-12)


def test_vehicle_whose_odometry_stops_is_flagged_and_others_commanded(procs, ros_in_test, tmp_path):
    proc = procs.start_node('sup', 'nsb_controller', 'nsb_supervisor',
                            ['--params-file', str(supervisor_params(tmp_path))])
    fleet = Fleet(ros_in_test)
    assert spin_until(fleet.executor, lambda: fleet.matched(obstacles=False), 30, watch=[proc])
    for k in range(5):
        fleet.publish(k)
        assert spin_until(fleet.executor, lambda: k * DT_NS in fleet.status, 10, watch=[proc])
    for k in range(5, 25):                       # auv1 falls silent
        fleet.publish(k, vehicles=['auv0', 'auv2'])
        assert spin_until(fleet.executor, lambda: all(k * DT_NS in fleet.mu[v] for v in NAMES), 10,
                          watch=[proc]), proc.log_tail()
    last = fleet.status[max(fleet.status)]
    assert list(last.stale_vehicles) == ['auv1']
    assert np.array_equal(fleet.mu['auv1'][24 * DT_NS], np.zeros(3))
    for v in ('auv0', 'auv2'):
        mu = fleet.mu[v][24 * DT_NS]
        assert np.all(np.isfinite(mu)) and np.linalg.norm(mu) > 0
    for k in range(25, 30):                      # auv1 is back: it rejoins
        fleet.publish(k)
        assert spin_until(fleet.executor, lambda: k * DT_NS in fleet.status, 10, watch=[proc])
    assert not fleet.status[29 * DT_NS].stale_vehicles
    log = proc.log_path.read_text()
    assert 'auv1: no odometry' in log and 'rejoining' in log


def test_a_silent_vehicle_is_waited_for_once_per_outage(procs, ros_in_test, tmp_path):
    """lockstep_wait_s is spent once when a vehicle falls silent, not at every step until it is stale;
    once its odometry is back it is waited for again: two outages, two expired waits (the
    supervisor's own count in /diagnostics; the old behaviour counted one per silent step, 6)."""
    from faults_helpers import Diagnostics
    proc = procs.start_node('sup', 'nsb_controller', 'nsb_supervisor', ['--params-file', str(
        supervisor_params(tmp_path, lockstep_wait_s=3.0, state_timeout_s=5.0))])
    fleet = Fleet(ros_in_test)
    diagnostics = Diagnostics(fleet.node)

    def waits_expired():
        return int(diagnostics.value('nsb_supervisor', 'lockstep state waits expired', -1))

    assert spin_until(fleet.executor, lambda: fleet.matched(obstacles=False), 30, watch=[proc])

    def step(k, vehicles=NAMES):
        fleet.publish(k, vehicles)
        assert spin_until(fleet.executor, lambda: all(k * DT_NS in fleet.mu[v] for v in NAMES), 30,
                          watch=[proc]), proc.log_tail()

    for k in range(3):
        step(k)
    for k in range(3, 8):                    # auv1 falls silent (not stale yet): one outage
        step(k, ['auv0', 'auv2'])
    step(8)                                  # auv1 is heard from again
    step(9, ['auv0', 'auv2'])                # a new outage
    assert spin_until(fleet.executor, lambda: waits_expired() >= 2, 10, watch=[proc])
    spin_until(fleet.executor, lambda: False, 1.0)       # what else is on its way
    assert waits_expired() == 2
    assert not any(fleet.status[k * DT_NS].stale_vehicles for k in range(10) if k * DT_NS in fleet.status)


@pytest.mark.parametrize('name,value,expect', [
    ('gains.lambda_p2', -0.25, 'gains.lambda_p2'),
    ('formation.offsets_path', [0.0, 10.0, 5.0, 0.0, -10.0, 5.0, 0.0, 0.0, 0.0], 'sum to zero'),
    ('formation.offsets_path', [0.0, 5.0, 0.0, 0.0, 5.0, 0.0, 0.0, -10.0, 0.0], 'duplicate'),
    ('obstacle_avoidance.cone_profile', 'round', 'cone_profile'),
])
def test_invalid_parameters_are_refused_naming_them(procs, tmp_path, name, value, expect):
    proc = procs.start_node('sup', 'nsb_controller', 'nsb_supervisor',
                            ['--params-file', str(supervisor_params(tmp_path, **{name: value}))])
    assert proc.popen.wait(30) == 2, proc.log_tail()
    assert expect in proc.log_path.read_text()
