"""hand_position_controller: commanded hand acceleration mu -> thrust and moments, per vehicle.

One node per vehicle, in the vehicle's namespace (``-r __ns:=/auv0``), or several such
nodes in one process (``--vehicles auv0 auv1 ...``) for large fleets.

Subscribes (relative names): odom (nav_msgs/Odometry), water_velocity (TwistStamped,
body, relative to water), hand_accel_cmd (AccelStamped, mu in world_ned).
Publishes: wrench_cmd (WrenchStamped, body FRD), hand_state (fleet_msgs/HandState),
/diagnostics.

In lockstep (default) it answers each state stamped t with the command for t: it waits for
mu stamped t, and after ``mu_wait_s`` of wall time answers with the held mu; until a mu comes
again it answers the next states at once (one wait per outage, not per step). In realtime it
answers each state at once with the latest mu. If mu is older than ``mu_timeout_s`` (by
stamps) it commands the failsafe output (zero moments, ``failsafe_thrust_n``) and reports it;
it resumes as soon as fresh mu arrives.

Sources (fleet_common.sources): the state is expected from ``expected_publishers.state`` (the
simulator), mu from ``expected_publishers.hand_accel_cmd`` (the supervisor); another publisher on
an input is an ERROR in /diagnostics and one log line. With ``strict_sources`` it also sends the
controller to its failsafe output for good (until the node is restarted): what it computed from
that input may already be the foreign node's.
"""
from __future__ import annotations

import argparse
import sys
import time
from functools import partial
from typing import Optional

import numpy as np
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry

from auv_model.lauv import LauvModel
from auv_model.params import load_params
from fleet_common import conversions as cv
from fleet_common import diagnostics as diag
from fleet_common import sources as src
from fleet_common import validation as val
from fleet_common.ros_parameters import declare, set_verdict
from fleet_common.spin import run_nodes
from fleet_common.qos import COMMAND_PUB_QOS, COMMAND_QOS, STATE_PUB_QOS, STATE_QOS
from fleet_common.units import NS_PER_S
from fleet_msgs.msg import HandState

from .core import HandPositionController, prepare_from_odometry
from .observer import HandAccelerationObserver
from .parameters import CONTROLLER_PARAMETERS

SPECS = {spec.name: spec for spec in CONTROLLER_PARAMETERS}
#: The wall-clock check of the waits and timeouts (lockstep mu wait, real-time state timeout).
WALL_TIMER_PERIOD_S = 0.02


class HandPositionControllerNode(Node):

    def __init__(self, vehicle: Optional[str] = None, wall_timer: bool = True, **node_kwargs):
        super().__init__('hand_position_controller', **({'namespace': f'/{vehicle}'} if vehicle else {}),
                         **node_kwargs)
        self.vehicle = self.get_namespace().strip('/').split('/')[-1] or 'auv0'
        self.body_frame = cv.body_frame(self.vehicle)
        g = declare(self, CONTROLLER_PARAMETERS).__getitem__      # actuation, time_mode, ranges: checked
        if not g('vehicle_model_file'):
            raise ValueError('parameter vehicle_model_file: path to a config/vehicles/*.yaml is required')
        self.model = LauvModel(load_params(g('vehicle_model_file')))
        observer = None
        if g('observer.enabled'):
            observer = HandAccelerationObserver(time_constant_s=g('observer.time_constant_s'),
                                                max_norm_mps2=g('observer.max_accel_mps2'))
        try:
            self.controller = HandPositionController(self.model, h=g('hand_length_m'),
                                                     actuation=g('actuation'), observer=observer)
        except ValueError as err:
            raise ValueError(f'parameter hand_length_m: {err}') from None
        self.h = g('hand_length_m')
        self.lockstep = g('time_mode') == 'lockstep'
        self.mu_timeout_ns = int(g('mu_timeout_s') * NS_PER_S)
        self.mu_wait_s = g('mu_wait_s')
        self.state_timeout_s = g('state_timeout_s')
        self.failsafe_thrust_n = g('failsafe_thrust_n')
        self.end_time_ns = int(round(g('end_time_s') * NS_PER_S)) if g('exit_at_end') else 0
        self.done = False              # the last state is answered: fleet_common.spin lets the process exit
        self.B = self.model.input_matrix(g('actuation'))
        self._init_state()
        state_sources = src.for_vehicle(g('expected_publishers.state'), self.vehicle)
        self.sources = src.SourceWatch({
            f'/{self.vehicle}/odom': state_sources, f'/{self.vehicle}/water_velocity': state_sources,
            f'/{self.vehicle}/hand_accel_cmd': src.for_vehicle(g('expected_publishers.hand_accel_cmd'), self.vehicle)})
        self.strict_sources = g('strict_sources')
        self.source_trip: Optional[str] = None   # strict_sources: why the output is the failsafe for good
        self._init_topics(g('source_check_period_s'), wall_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.get_logger().info(
            f'{self.vehicle}: hand length {self.h:g} m, actuation {g("actuation")}, '
            f'{g("time_mode")}, model {self.model.params.name}, observer {"on" if observer else "off"}')

    def _init_state(self):
        """What the controller keeps between messages: the latest inputs, counters, encoders."""
        self.rejections = diag.RejectionCounter(self.get_logger())
        self._odometry_problem = partial(val.odometry_problem, self.body_frame)     # the input checks
        self._water_velocity_problem = partial(val.water_velocity_problem, self.body_frame)
        self.stamp_guards = {topic: val.StampGuard() for topic in ('odom', 'water_velocity', 'hand_accel_cmd')}
        self.odom = None           # (t_ns, eta, q, nu, omega)
        self.water = None          # (t_ns, nu_r, omega)
        self.mu = None             # (t_ns, mu)
        self.prepared = None       # (t_ns, PreparedState, x1_ned, x1_dot_ned) of the complete state
        self.answered_ns = None
        # Wall times of the last state: the staleness timeout starts with the first state.
        self.state_arrival_wall = self.last_state_wall = time.monotonic()
        self.in_failsafe = False
        self.mu_absent = False
        self.failsafe_count = 0
        self.mu_waits_expired = 0  # lockstep waits for mu that expired (then answers lack their mu: not deterministic)
        self.updates = 0
        self.diag_cadence = diag.Cadence()
        self.held_diagnostics_ns = None   # real time: due at this answer, sent by the wall timer
        self.wrench_encoder = cv.VectorPairEncoder(self.body_frame)
        self.hand_encoder = cv.HandStateEncoder()

    def _init_topics(self, source_check_period_s: float, wall_timer: bool):
        """Publishers, subscriptions (in the vehicle's namespace), the wall timer (unless the process
        has one for all its controllers: hosted_nodes), the source watch."""
        # State, mu and the wrench travel serialized (raw): see fleet_common.cdr.
        self.wrench_pub = self.create_publisher(WrenchStamped, 'wrench_cmd', COMMAND_PUB_QOS)
        self.hand_pub = self.create_publisher(HandState, 'hand_state', STATE_PUB_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(Odometry, 'odom', self._on_odom, STATE_QOS, raw=True)
        self.create_subscription(TwistStamped, 'water_velocity', self._on_water, STATE_QOS, raw=True)
        self.create_subscription(AccelStamped, 'hand_accel_cmd', self._on_mu, COMMAND_QOS, raw=True)
        # Wall-clock timeouts must fire even while sim time stands still (lockstep).
        if wall_timer:
            self.create_timer(WALL_TIMER_PERIOD_S, self._on_wall_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        src.watch_publishers(self, self.sources, source_check_period_s, self._on_unexpected_publishers)

    def _on_set_parameters(self, params):
        """Validate only (the values apply in _after_set_parameters, once the whole set is accepted)."""
        return set_verdict(SPECS, params, 'the node', self._thrust_beyond_the_model)

    def _thrust_beyond_the_model(self, param) -> Optional[str]:
        if param.name == 'failsafe_thrust_n' and param.value > self.model.params.thrust_max_n:
            return f'failsafe_thrust_n must be in [0, {self.model.params.thrust_max_n}] N'
        return None

    def _after_set_parameters(self, params):
        for param in params:
            if param.name == 'failsafe_thrust_n':
                self.failsafe_thrust_n = param.value
            elif param.name == 'mu_timeout_s':
                self.mu_timeout_ns = int(param.value * NS_PER_S)
            elif param.name == 'mu_wait_s':
                self.mu_wait_s = param.value
            elif param.name == 'state_timeout_s':
                self.state_timeout_s = param.value

    # ---------------------------------------------------------------- inputs
    def _state_input(self, topic: str, decode, data: bytes, problem_of):
        """The decoded fields of an input that passed its checks and whose stamp does not go back, else
        None (a counted rejection); a new state part makes the prepared solve stale."""
        fields = self.rejections.checked(topic, decode, data, problem_of)
        if fields is None or not self._stamp_ok(topic, fields[0]):
            return None
        self.prepared = None
        return fields

    def _on_odom(self, data: bytes):
        fields = self._state_input('odom', cv.odometry_from_cdr, data, self._odometry_problem)
        if fields:
            t_ns, _, _, eta, q, nu, omega = fields
            self.odom = (t_ns, eta, q, nu, omega)
            self._on_state_part()

    def _on_water(self, data: bytes):
        fields = self._state_input('water_velocity', cv.twist_from_cdr, data, self._water_velocity_problem)
        if fields:
            t_ns, _, nu_r, omega = fields
            self.water = (t_ns, nu_r, omega)
            self._on_state_part()

    def _on_mu(self, data: bytes):
        fields = self.rejections.checked('hand_accel_cmd', cv.accel_from_cdr, data, val.hand_accel_problem)
        if fields is None or not self._stamp_ok('hand_accel_cmd', fields[0]):
            return
        t_ns, _, mu, _ = fields
        self.mu = (t_ns, mu)
        self.mu_absent = False
        # Answer now if the state for this stamp is waiting, or was already answered with the
        # failsafe output (mu came back): the simulator takes the newer command for an open step.
        if self.lockstep and self._state_ns() == t_ns and (self.answered_ns != t_ns or self.in_failsafe):
            self._answer(t_ns)

    def _on_unexpected_publishers(self, topic: str, nodes):
        expected = ', '.join(sorted(self.sources.expected[topic]))
        tripped = self.strict_sources and self.source_trip is None
        if tripped:
            self.source_trip = f'unexpected publisher {src.describe(topic, nodes)}'
        self.get_logger().error(
            f'{self.vehicle}: unexpected publisher {src.describe(topic, nodes)} (expected {expected})'
            + ('; strict_sources: failsafe output until this node is restarted' if tripped else ''))

    def _stamp_ok(self, topic: str, t_ns: int) -> bool:
        """Stamps must not go backwards; a clock reset (restarted simulator) clears our state."""
        status, reason = self.stamp_guards[topic].check(t_ns)
        if status == 'reject':
            self.rejections.reject(topic, reason)
            return False
        if status == 'reset':
            self.get_logger().warning(f'{self.vehicle}: {topic} {reason}; starting over on the new clock')
            self.odom = self.water = self.mu = self.prepared = None
            self.answered_ns = None
            for guard in self.stamp_guards.values():
                guard.last_ns = None if guard is not self.stamp_guards[topic] else guard.last_ns
        return True

    def _state_ns(self) -> Optional[int]:
        if self.odom is None or self.water is None or self.odom[0] != self.water[0]:
            return None
        return self.odom[0]

    def _on_state_part(self):
        t_ns = self._state_ns()
        if t_ns is None or t_ns == self.answered_ns:
            return
        self.state_arrival_wall = self.last_state_wall = time.monotonic()
        # Do the mu-independent part of the solve now: when mu comes, little is left to do.
        self._prepared_state(t_ns)
        if not self.lockstep or (self.mu is not None and self.mu[0] == t_ns) or self.mu_absent or self.source_trip:
            # realtime; or mu for this stamp is here; or a wait for mu expired and no mu came since
            # (or mu is not trusted any more): waiting again would only slow the simulator down.
            self._answer(t_ns)

    def _on_wall_timer(self):
        now = time.monotonic()
        if self.held_diagnostics_ns is not None:
            t_ns, self.held_diagnostics_ns = self.held_diagnostics_ns, None
            self._publish_diagnostics(t_ns)
        t_ns = self._state_ns()
        if (self.lockstep and t_ns is not None and t_ns != self.answered_ns
                and now - self.state_arrival_wall >= self.mu_wait_s):
            # mu for this stamp did not come: held mu, or failsafe if stale. In lockstep the
            # first state is waited for (deterministic start); after a wait, later states are
            # answered at once until a mu comes (one wait per outage).
            self.mu_absent = True
            self.mu_waits_expired += 1
            self.diag_cadence.extra = True     # this answer's diagnostics carry the count (and so the bag)
            self._answer(t_ns)
        if not self.lockstep and self.odom is not None and now - self.last_state_wall > self.state_timeout_s:
            if not self.in_failsafe:
                self.get_logger().warning(f'{self.vehicle}: no vehicle state for {self.state_timeout_s:g} s; '
                                          'commanding the failsafe output')
            self.last_state_wall = now
            self._publish_wrench(self.odom[0] + int((now - self.state_arrival_wall) * NS_PER_S),
                                 self._failsafe_tau(), np.zeros(3, bool), failsafe=True)

    # ---------------------------------------------------------------- output
    def _failsafe_tau(self) -> np.ndarray:
        return np.array([min(self.failsafe_thrust_n, self.model.params.thrust_max_n), 0.0, 0.0])

    def _prepared_state(self, t_ns: int):
        """The state's part of the answer (solve terms, hand position and velocity), once per state."""
        if self.prepared is None or self.prepared[0] != t_ns:
            _, eta, q, nu, omega = self.odom
            _, nu_r, _ = self.water
            solve, x1, x1_dot = prepare_from_odometry(self.controller, eta[None, :], q[None, :], nu[None, :],
                                                      omega[None, :], nu_r[None, :])
            self.prepared = (t_ns, solve, x1[0], x1_dot[0])
        return self.prepared

    def _answer(self, t_ns: int):
        self.answered_ns = t_ns
        _, solve, x1, x1_dot = self._prepared_state(t_ns)
        mu_fresh = self.mu is not None and t_ns - self.mu[0] <= self.mu_timeout_ns
        if mu_fresh and not self.source_trip:
            mu = self.mu[1]
            tau, saturated = self.controller.command_prepared(solve, mu[None, :], t_s=t_ns / NS_PER_S)
            tau, saturated = tau[0], saturated[0]
            failsafe = False
        else:
            mu = np.zeros(3)
            tau, saturated, failsafe = self._failsafe_tau(), np.zeros(3, bool), True
        if not np.all(np.isfinite(tau)):  # cannot happen with validated inputs; never send it on
            self.rejections.reject('odom', 'controller produced a non-finite command; failsafe')
            tau, saturated, failsafe = self._failsafe_tau(), np.zeros(3, bool), True
        self._publish_wrench(t_ns, tau, saturated, failsafe)
        if self.diag_cadence.due(t_ns):
            if self.lockstep:
                self._publish_diagnostics(t_ns)
            else:       # real time: from the wall timer, not between this answer and the next vehicle's
                self.held_diagnostics_ns = t_ns
        # hand_state last: everything else of this answer is already published when it goes out.
        self.hand_pub.publish(self.hand_encoder.encode(t_ns, x1, x1_dot, solve.x2_ned[0], mu, tau, saturated,
                                                       failsafe))
        if self.end_time_ns and t_ns >= self.end_time_ns and not self.done:
            self.done = True
            self.get_logger().info(f'{self.vehicle}: end time {t_ns / NS_PER_S:g} s answered; exiting')

    def _publish_wrench(self, t_ns, tau, saturated, failsafe):
        if failsafe and not self.in_failsafe:
            self.failsafe_count += 1
            why = f'strict_sources ({self.source_trip})' if self.source_trip else \
                'hand acceleration command stale or missing'
            self.get_logger().warning(f'{self.vehicle}: {why}; failsafe output (thrust {tau[0]:g} N, zero moments)')
        elif not failsafe and self.in_failsafe:
            self.get_logger().info(f'{self.vehicle}: fresh hand acceleration command; leaving failsafe')
        self.in_failsafe = failsafe
        self.updates += 1
        side_force = (self.B[1, 2] * tau[2], self.B[2, 1] * tau[1])
        self.wrench_pub.publish(self.wrench_encoder.encode(t_ns, *cv.tau_to_wrench_vectors(tau, side_force)))

    def _publish_diagnostics(self, t_ns):
        rejected = self.rejections.total
        saturated = self.controller.stats.saturated_updates
        level = diag.WARN if (self.in_failsafe or rejected) else diag.OK
        message = 'failsafe' if self.in_failsafe else (f'{rejected} rejected messages' if rejected else 'ok')
        status = diag.make_status(
            f'hand_position_controller: {self.vehicle}', self.vehicle, level, message, [
                ('updates', self.updates), ('failsafe', self.in_failsafe),
                ('failsafe entries', self.failsafe_count),
                ('lockstep mu waits expired', self.mu_waits_expired),
                # the core's counts: a failsafe answer is never saturated
                ('thrust saturated', saturated[0]), ('pitch moment saturated', saturated[1]),
                ('yaw moment saturated', saturated[2]),
                *self.rejections.key_values()])
        trip = [(src.STRICT_TRIP_KEY, f'{self.vehicle} controller in failsafe: {self.source_trip}')] \
            if self.source_trip else []
        sources = diag.sources_status(f'hand_position_controller: {self.vehicle} sources', self.vehicle,
                                      self.sources, [('strict_sources', self.strict_sources), *trip])
        self.diag_pub.publish(diag.make_array(cv.ns_to_stamp(t_ns), [status, sources]))


def share_wall_timer(nodes) -> None:
    """One wall timer for controller nodes created with ``wall_timer=False`` in one process, on the
    first of them (50 nodes with a 50 Hz timer each spent a third of their process's CPU in the
    executor waking them; 200 in one container made a third of its events)."""
    nodes = list(nodes)
    if not nodes:
        return

    def on_wall_timer():
        for node in nodes:
            node._on_wall_timer()
    nodes[0].create_timer(WALL_TIMER_PERIOD_S, on_wall_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))


def hosted_nodes(vehicles: Optional[list]):
    """The controller nodes of one process: one (its namespace from the command line), or one per
    vehicle sharing one wall timer (share_wall_timer)."""
    if not vehicles or len(vehicles) == 1:
        yield HandPositionControllerNode(vehicles[0] if vehicles else None)
        return
    nodes = []
    for vehicle in vehicles:
        nodes.append(HandPositionControllerNode(vehicle, wall_timer=False))
        yield nodes[-1]
    share_wall_timer(nodes)


def main(args=None):
    argv = sys.argv if args is None else args
    ros_argv = rclpy.utilities.remove_ros_args(argv)
    parser = argparse.ArgumentParser(
        prog='hand_position_controller',
        description='3D hand-position controller. One vehicle per node; the namespace names the '
                    'vehicle (-r __ns:=/auv0), or --vehicles hosts several nodes in one process.')
    parser.add_argument('--vehicles', nargs='+', default=None,
                        help='host one controller node per named vehicle in this process')
    options = parser.parse_args(ros_argv[1:])
    run_nodes('hand_position_controller', lambda: hosted_nodes(options.vehicles), argv)


if __name__ == '__main__':
    main()
