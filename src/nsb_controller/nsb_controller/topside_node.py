"""nsb_topside_supervisor: the NSB supervisor on the topside of an acoustic link.

It never sees the vehicles' odometry: it hears each vehicle's state report when the link delivers
it (``/topside/<v>/report``, fleet_msgs/StateReport: the vehicle's own navigation, seconds old) and
answers the link's ``/topside/plan_request`` with one plan of mu per vehicle
(``/topside/<v>/hand_accel_plan``, fleet_msgs/HandAccelPlan), made by ``HandPlanner``
(nsb_controller.predictive): the reports rolled forward exactly as double integrators and the NSB
run ahead over the predicted fleet (``planner: predictive``), or the naive baseline.
Also /fleet/status (the update at each plan's start, on the predicted fleet), /fleet/path
(latched), /diagnostics; /obstacles in, as the central supervisor.

A request is answered once every report the link had delivered by then is in (the request says how
many), so a lockstep mission over the link repeats bit for bit.
"""
from __future__ import annotations

from typing import List, Optional

import numpy as np
from rclpy.node import Node

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Path

from auv_model.kinematics import hand_points_from_odometry
from fleet_common import conversions as cv
from fleet_common import diagnostics as diag
from fleet_common.qos import LATCHED_QOS, STATUS_PUB_QOS
from fleet_common.ros_parameters import declare
from fleet_common.spin import run_nodes
from fleet_common.units import NS_PER_S
from fleet_comms import frames
from fleet_msgs.msg import FleetStatus, HandAccelPlan, ObstacleTrackArray, PlanRequest, StateReport

from .nsb import NsbSupervisor
from .parameters import TOPSIDE_PARAMETERS, mission_config_from_parameters, \
    path_parameter_specs
from .predictive import HandPlanner, HandReport, PlanSet
from .status import fleet_status, path_message
from .tracks import TrackHistory


class NsbTopsideSupervisorNode(Node):

    def __init__(self, **node_kwargs):
        super().__init__('nsb_topside_supervisor', **node_kwargs)
        declare(self, TOPSIDE_PARAMETERS)
        self.path_specs = path_parameter_specs(self.get_parameter('path.type').value)
        declare(self, self.path_specs)
        names = [s.name for s in TOPSIDE_PARAMETERS + self.path_specs]
        values = {name: self.get_parameter(name).value for name in dict.fromkeys(names)}
        self.names, config = mission_config_from_parameters(values)
        self.n, self.h = len(self.names), values['hand_length_m']
        step_ns = int(round(NS_PER_S / values['state_rate_hz']))
        self.planner = HandPlanner(NsbSupervisor(config), step_ns,
                                   max(1, int(round(values['plan_horizon_s'] * values['state_rate_hz']))),
                                   frames.quantize_mu, int(round(values['stale_after_s'] * NS_PER_S)),
                                   naive=values['planner'] == 'naive')
        self.end_time_ns = int(round(values['end_time_s'] * NS_PER_S)) if values['exit_at_end'] else 0
        self.done = False
        self.rejections = diag.RejectionCounter(self.get_logger())
        self.tracks, self.obstacle_ids = TrackHistory(), []
        self.reports_received, self.plans_sent = 0, 0
        self.pending: Optional[PlanRequest] = None
        self.last_plans: Optional[PlanSet] = None
        self.diag_cadence = diag.Cadence()
        self._init_topics()
        self._publish_path()
        self.get_logger().info(f'topside supervisor of {self.n} vehicles over the acoustic link: '
                               f'{values["planner"]} planner, plans of {values["plan_horizon_s"]:g} s')

    def _init_topics(self):
        self.plan_pubs = [self.create_publisher(HandAccelPlan, f'/topside/{name}/hand_accel_plan', STATUS_PUB_QOS)
                          for name in self.names]
        for i, name in enumerate(self.names):
            self.create_subscription(StateReport, f'/topside/{name}/report', lambda msg, i=i: self._on_report(i, msg),
                                     STATUS_PUB_QOS)
        self.create_subscription(PlanRequest, '/topside/plan_request', self._on_request, STATUS_PUB_QOS)
        self.create_subscription(ObstacleTrackArray, '/obstacles', self._on_obstacles, LATCHED_QOS)
        self.status_pub = self.create_publisher(FleetStatus, '/fleet/status', STATUS_PUB_QOS)
        self.path_pub = self.create_publisher(Path, '/fleet/path', LATCHED_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)

    # ---------------------------------------------------------------- inputs
    def _on_report(self, i: int, msg: StateReport):
        p, o, v, w = msg.pose.position, msg.pose.orientation, msg.twist.linear, msg.twist.angular
        eta, q = np.array([[p.x, p.y, p.z]]), np.array([[o.w, o.x, o.y, o.z]])
        nu, omega = np.array([[v.x, v.y, v.z]]), np.array([[w.x, w.y, w.z]])
        if not all(np.all(np.isfinite(a)) for a in (eta, q, nu, omega)) or not np.linalg.norm(q) > 0.5:
            self.rejections.reject(f'/topside/{self.names[i]}/report', 'non-finite or invalid state')
        else:
            x1, x1_dot = hand_points_from_odometry(eta, q, nu, omega, self.h)
            self.planner.report(i, HandReport(cv.stamp_to_ns(msg.header.stamp), x1[0], x1_dot[0], int(msg.plan_id)))
        self.reports_received += 1
        self._maybe_answer()

    def _on_request(self, msg: PlanRequest):
        self.pending = msg
        self._maybe_answer()

    def _on_obstacles(self, msg: ObstacleTrackArray):
        ids, rows = cv.obstacles_to_array(msg)
        self.tracks.add(cv.stamp_to_ns(msg.header.stamp), ids, rows)

    # ---------------------------------------------------------------- plans
    def _maybe_answer(self):
        request = self.pending
        if request is None or self.reports_received < request.reports_delivered:
            return                       # a report the link delivered before asking is still on its way
        self.pending = None
        t_ns = cv.stamp_to_ns(request.stamp)
        plans = None
        if self.planner.ready():
            plans = self.planner.make_plans(cv.stamp_to_ns(request.plan_start), cv.stamp_to_ns(request.next_plan_start),
                                            self.tracks)
            self.last_plans = plans
            self.plans_sent += 1
        for i in range(self.n):
            self.plan_pubs[i].publish(self._plan_message(i, request, plans))
        if plans is not None:
            self.obstacle_ids, _ = self.tracks.at(plans.plan.start_ns)
            self.status_pub.publish(fleet_status(plans.plan.start_ns, self.names, self.planner.nsb.config,
                                                 plans.output, plans.p_ned, ~plans.active, self.obstacle_ids,
                                                 self.rejections.total))
        if self.diag_cadence.due(t_ns) or plans is not None:
            self._publish_diagnostics(t_ns)
        if self.end_time_ns and cv.stamp_to_ns(request.next_plan_start) > self.end_time_ns and not self.done:
            self.done = True             # the plans of the mission's last cycle are sent
            self.get_logger().info(f'plans up to the end time {self.end_time_ns / NS_PER_S:g} s sent; exiting')

    def _plan_message(self, i: int, request: PlanRequest, plans: Optional[PlanSet]) -> HandAccelPlan:
        msg = HandAccelPlan()
        msg.header.frame_id = cv.WORLD_FRAME
        msg.vehicle = self.names[i]
        msg.request_stamp = request.stamp
        if plans is None:
            msg.header.stamp = request.plan_start
            return msg                   # no mu: nothing to send yet
        plan = plans.plan
        msg.header.stamp = cv.ns_to_stamp(plan.start_ns)
        msg.plan_id = plan.plan_id
        msg.step = Duration(sec=plan.step_ns // NS_PER_S, nanosec=plan.step_ns % NS_PER_S)
        msg.mu_ned = [Vector3(x=float(a), y=float(b), z=float(c)) for a, b, c in plan.mu_ned[i]]
        return msg

    def _publish_path(self):
        self.path_pub.publish(path_message(self.planner.nsb.config.path))

    def _publish_diagnostics(self, t_ns: int):
        ages: List[str] = []
        for name, report in zip(self.names, self.planner.reports):
            ages.append(f'{name} {(t_ns - report.t_ns) / NS_PER_S:.1f}' if report is not None else f'{name} -')
        level = diag.WARN if self.rejections.total else diag.OK
        self.diag_pub.publish(diag.make_array(cv.ns_to_stamp(t_ns), [diag.make_status(
            'nsb_topside_supervisor', 'fleet', level, 'ok',
            [('reports received', self.reports_received), ('plans sent', self.plans_sent),
             ('report age [s]', ', '.join(ages)), *self.rejections.key_values()])]))


def main(args=None):
    run_nodes('nsb_topside_supervisor', lambda: [NsbTopsideSupervisorNode()], args)


if __name__ == '__main__':
    main()
