"""acoustic_link: the modelled acoustic link between the vehicles and the topside supervisor.

One node for the whole fleet (as the simulator is), standing for every vehicle's modem, the topside
modem and the water between them (``fleet_comms.link.AcousticLink``).

Vehicle side, per vehicle (namespace /<v>): reads ``odom`` (what the vehicle's navigation knows:
its report) and ``ground_truth/odom`` (where it really is: the range sound travels); publishes
``hand_accel_cmd`` (AccelStamped, world_ned): the mu of the plan the vehicle plays at each state step.
Topside: publishes ``/topside/<v>/report`` (fleet_msgs/StateReport, as the frame decoded) when a
report arrives and ``/topside/plan_request`` (fleet_msgs/PlanRequest) when the topside's slot starts;
reads ``/topside/<v>/hand_accel_plan`` (fleet_msgs/HandAccelPlan), the answer, and sends it.
``/diagnostics``: frames sent, delivered, lost and their latency per vehicle and direction.

Each state step t waits for every vehicle's odom and ground truth of t, and, when it asked for plans,
for the n plans answering that request (``lockstep_wait_s`` of wall time at most each): so a lockstep
mission over the link repeats bit for bit, and equals the ROS-free loop (fleet_mission.acoustic_loop).
"""
from __future__ import annotations

import time
from functools import partial
from typing import Dict, List, Optional

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry

from fleet_common import conversions as cv
from fleet_common import diagnostics as diag
from fleet_common import validation as val
from fleet_common.ros_parameters import declare
from fleet_common.qos import COMMAND_PUB_QOS, STATE_QOS, STATUS_PUB_QOS
from fleet_common.spin import run_nodes
from fleet_common.units import NS_PER_S
from fleet_msgs.msg import HandAccelPlan, PlanRequest, StateReport

from . import frames
from .channel import TOPSIDE
from .link import AcousticLink, PlanRequest as CorePlanRequest, ReceivedReport
from .parameters import LINK_PARAMETERS, link_config_from_parameters


class AcousticLinkNode(Node):

    def __init__(self, **node_kwargs):
        super().__init__('acoustic_link', **node_kwargs)
        values = declare(self, LINK_PARAMETERS)
        self.names = [str(v) for v in values['vehicles']]
        self.n = len(self.names)
        self.link = AcousticLink(self.names, link_config_from_parameters(values))
        self.lockstep_wait_s = values['lockstep_wait_s']
        self.end_time_ns = int(round(values['end_time_s'] * NS_PER_S)) if values['exit_at_end'] else 0
        self.done = False
        self.rejections = diag.RejectionCounter(self.get_logger())
        self.checks = [partial(val.odometry_problem, cv.body_frame(name)) for name in self.names]
        self.nav: Dict[int, tuple] = {}      # vehicle -> (t_ns, eta, q, nu, omega) of its latest odom
        self.truth: Dict[int, tuple] = {}    # vehicle -> (t_ns, eta) of its latest ground truth
        self.answered_ns: Optional[int] = None
        self._truth_ned = np.zeros((self.n, 3))   # the true positions of the step being answered
        self.pending: Optional[tuple] = None  # (t_ns, CorePlanRequest, wall time asked): plans awaited
        self.plans: Dict[int, frames.PlanFrame] = {}
        self.plan_waits_expired = 0
        self.diag_cadence = diag.Cadence()
        self.mu_encoders = [cv.VectorPairEncoder(cv.WORLD_FRAME) for _ in self.names]
        self._init_topics()
        cfg = self.link.config
        self.get_logger().info(
            f'acoustic link for {self.n} vehicles: TDMA cycle {self.link.schedule.cycle_ns / NS_PER_S:g} s '
            f'({cfg.vehicle_slot_s:g} s per vehicle, {cfg.topside_slot_s:g} s topside), '
            f'{cfg.channel.bit_rate_bps:g} bit/s, loss {cfg.channel.loss_probability:g}')

    def _init_topics(self):
        self.mu_pubs, self.report_pubs = [], []
        for i, name in enumerate(self.names):
            self.mu_pubs.append(self.create_publisher(AccelStamped, f'/{name}/hand_accel_cmd', COMMAND_PUB_QOS))
            self.report_pubs.append(self.create_publisher(StateReport, f'/topside/{name}/report', STATUS_PUB_QOS))
            self.create_subscription(Odometry, f'/{name}/odom', lambda data, i=i: self._on_odom(i, data),
                                     STATE_QOS, raw=True)
            self.create_subscription(Odometry, f'/{name}/ground_truth/odom', lambda data, i=i: self._on_truth(i, data),
                                     STATE_QOS, raw=True)
            self.create_subscription(HandAccelPlan, f'/topside/{name}/hand_accel_plan',
                                     lambda msg, i=i: self._on_plan(i, msg), STATUS_PUB_QOS)
        self.request_pub = self.create_publisher(PlanRequest, '/topside/plan_request', STATUS_PUB_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(0.02, self._on_wall_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ---------------------------------------------------------------- inputs
    def _on_odom(self, i: int, data: bytes):
        fields = self.rejections.checked(f'/{self.names[i]}/odom', cv.odometry_from_cdr, data, self.checks[i])
        if fields:
            t_ns, _, _, eta, q, nu, omega = fields
            self.nav[i] = (t_ns, eta, q, nu, omega)
            self._maybe_step()

    def _on_truth(self, i: int, data: bytes):
        fields = self.rejections.checked(f'/{self.names[i]}/ground_truth/odom', cv.odometry_from_cdr, data,
                                         self.checks[i])
        if fields:
            self.truth[i] = (fields[0], fields[3])
            self._maybe_step()

    def _on_plan(self, i: int, msg: HandAccelPlan):
        if self.pending is None or cv.stamp_to_ns(msg.request_stamp) != self.pending[0]:
            return                       # an answer to no open request (late, or another run's)
        if msg.mu_ned:
            mu = np.array([(v.x, v.y, v.z) for v in msg.mu_ned], float)
            if not np.all(np.isfinite(mu)):
                self.rejections.reject(f'/topside/{self.names[i]}/hand_accel_plan', 'non-finite mu')
                mu = None
            step_ns = msg.step.sec * NS_PER_S + msg.step.nanosec
            self.plans[i] = None if mu is None else frames.PlanFrame(
                i, msg.plan_id, cv.stamp_to_ns(msg.header.stamp), step_ns, mu)
        else:
            self.plans[i] = None         # no plan for this vehicle (the topside has no fleet to plan for yet)
        if len(self.plans) == self.n:
            self._finish(self.pending[0], [p for p in (self.plans[k] for k in range(self.n)) if p is not None])

    def _on_wall_timer(self):
        if self.pending is not None and time.monotonic() - self.pending[2] >= self.lockstep_wait_s:
            self.plan_waits_expired += 1
            self.get_logger().warning(f'no complete answer to the plan request of {self.pending[0] / NS_PER_S:g} s '
                                      f'after {self.lockstep_wait_s:g} s; sending the {len(self.plans)} received')
            self._finish(self.pending[0], [p for p in self.plans.values() if p is not None])

    # ---------------------------------------------------------------- a step
    def _maybe_step(self):
        if self.pending is not None or len(self.nav) < self.n or len(self.truth) < self.n:
            return
        t_ns = self.nav[0][0]
        if t_ns == self.answered_ns or any(self.nav[i][0] != t_ns or self.truth[i][0] != t_ns for i in range(self.n)):
            return
        eta, q, nu, omega = (np.array([self.nav[i][k] for i in range(self.n)]) for k in range(1, 5))
        truth = np.array([self.truth[i][1] for i in range(self.n)])
        self._truth_ned = truth
        received, request = self.link.begin_step(t_ns, truth, eta, q, nu, omega)
        for report in received:
            self.report_pubs[report.vehicle_index].publish(self._report_message(report))
        if request is None:
            self._finish(t_ns, None)
            return
        self.pending, self.plans = (t_ns, request, time.monotonic()), {}
        self.request_pub.publish(self._request_message(request))

    def _finish(self, t_ns: int, plans: Optional[List[frames.PlanFrame]]):
        self.pending = None
        mu, sends = self.link.finish_step(t_ns, self._truth_ned, plans)
        self.answered_ns = t_ns
        for i in np.flatnonzero(sends):
            self.mu_pubs[i].publish(self.mu_encoders[i].encode(t_ns, mu[i]))
        if self.diag_cadence.due(t_ns):
            self._publish_diagnostics(t_ns)
        if self.end_time_ns and t_ns >= self.end_time_ns and not self.done:
            self.done = True
            self.get_logger().info(f'end time {t_ns / NS_PER_S:g} s answered; exiting')

    # ---------------------------------------------------------------- output
    def _report_message(self, received: ReceivedReport) -> StateReport:
        eta, q, nu, omega = received.odometry()
        msg = StateReport()
        msg.header.stamp = cv.ns_to_stamp(received.report.t_ns)
        msg.header.frame_id = cv.WORLD_FRAME
        msg.vehicle = self.names[received.vehicle_index]
        msg.delivered = cv.ns_to_stamp(received.t_delivered_ns)
        cv.set_point(msg.pose.position, eta)
        o = msg.pose.orientation
        o.w, o.x, o.y, o.z = (float(c) for c in q)
        cv.set_vector3(msg.twist.linear, nu)
        cv.set_vector3(msg.twist.angular, omega)
        msg.plan_id = int(received.report.plan_id)
        return msg

    def _request_message(self, request: CorePlanRequest) -> PlanRequest:
        msg = PlanRequest()
        msg.stamp = cv.ns_to_stamp(request.t_ns)
        msg.plan_start = cv.ns_to_stamp(request.start_ns)
        msg.next_plan_start = cv.ns_to_stamp(request.next_start_ns)
        msg.reports_delivered = int(self.link.reports_delivered)
        return msg

    def _publish_diagnostics(self, t_ns: int):
        statuses = []
        for (sender, receiver), stats in sorted(self.link.channel.stats.items()):
            vehicle = receiver if sender == TOPSIDE else sender
            latency = stats.mean_latency_ns
            statuses.append(diag.make_status(
                f'acoustic_link: {sender} -> {receiver}', vehicle, diag.OK, 'ok',
                [('sent', stats.sent), ('delivered', stats.delivered), ('lost', stats.lost),
                 ('latency mean [s]', f'{latency / NS_PER_S:.3f}' if latency is not None else '-'),
                 ('latency max [s]', f'{stats.latency_max_ns / NS_PER_S:.3f}')]))
        statuses.append(diag.make_status('acoustic_link', 'fleet', diag.WARN if self.rejections.total else diag.OK,
                                         'ok', [('plan waits expired', self.plan_waits_expired),
                                                *self.rejections.key_values()]))
        self.diag_pub.publish(diag.make_array(cv.ns_to_stamp(t_ns), statuses))


def main(args=None):
    run_nodes('acoustic_link', lambda: [AcousticLinkNode()], args)


if __name__ == '__main__':
    main()
