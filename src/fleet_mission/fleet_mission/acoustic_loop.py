"""The mission over the acoustic link in ONE process, with the nodes' own core code and no ROS.

``AcousticClosedLoop.step()`` does, for one state period, what the graph does in lockstep with
``comms.mode: acoustic`` (acoustic_link, nsb_topside_supervisor), through the same functions:

1. the simulator's state at t (truth, and what each vehicle's navigation says);
2. the link's first half (``AcousticLink.begin_step``): frames due by t arrive, the vehicles whose
   slot starts send their reports; the topside's reports become hand points (eq. (16)) and go to
   the planner (``HandPlanner.report``);
3. when the topside's slot starts: the plans (``HandPlanner.make_plans``), sent in the link's second
   half (``finish_step``), which also gives the mu each vehicle plays at t;
4. each controller: the mu it got at t, else the one it holds while fresher than mu_timeout_s (the
   node's rule), else its failsafe output; then the plant to t + T.
"""
from __future__ import annotations

from typing import List, Optional

import numpy as np

from auv_model.kinematics import hand_points_from_odometry
from fleet_common.units import NS_PER_S
from fleet_comms import frames
from fleet_comms.link import AcousticLink, ReceivedReport
from fleet_comms.parameters import link_config_from_parameters
from nsb_controller.predictive import HandPlanner, HandReport, PlanSet

from fleet_scenario import scenario as scn

from .closed_loop import ClosedLoop, Odometry, StepRecord


def planner_for(scenario: scn.Scenario, nsb, step_ns: int) -> HandPlanner:
    """The topside's planner as nsb_topside_supervisor makes it from its parameters."""
    top = scn.topside_parameters(scenario)
    return HandPlanner(nsb, step_ns, scn.plan_steps(scenario.data), frames.quantize_mu,
                       int(round(top['stale_after_s'] * NS_PER_S)), naive=top['planner'] == 'naive')


def report_to_planner(planner: HandPlanner, received: ReceivedReport, h: float) -> None:
    """A delivered report as the planner takes it: the hand point (16) of the odometry it carries."""
    eta, q, nu, omega = received.odometry()
    p, v = hand_points_from_odometry(eta[None, :], q[None, :], nu[None, :], omega[None, :], h)
    planner.report(received.vehicle_index, HandReport(received.report.t_ns, p[0], v[0], received.report.plan_id))


def plan_frames(plans: PlanSet) -> List[frames.PlanFrame]:
    plan = plans.plan
    return [frames.PlanFrame(i, plan.plan_id, plan.start_ns, plan.step_ns, plan.mu_ned[i])
            for i in range(plan.mu_ned.shape[0])]


class AcousticClosedLoop(ClosedLoop):
    """ClosedLoop with the acoustic link and the topside planner in place of the central supervisor."""

    def __init__(self, scenario: scn.Scenario):
        super().__init__(scenario)
        self.link = AcousticLink(self.names, link_config_from_parameters(scn.link_parameters(scenario)))
        self.planner = planner_for(scenario, self.supervisor, self.period_ns)
        self.mu_timeout_ns = int(scn.controller_parameters(scenario)['mu_timeout_s'] * NS_PER_S)
        self.held_mu_ns = np.full(self.n, -1, dtype=np.int64)    # stamp of the mu each controller holds
        self.last_plans: Optional[PlanSet] = None

    def step(self) -> StepRecord:
        t_ns = self.world.t_ns
        truth = Odometry(*(a.copy() for a in self.world.odometry_arrays()))
        eta, q, nu, omega = self.navigation.step(t_ns, *truth)    # what the vehicles know: odom
        nu_r, _ = (a.copy() for a in self.world.water_velocity_arrays())
        truth_ned = truth[0]
        received, request = self.link.begin_step(t_ns, truth_ned, eta, q, nu, omega)
        for report in received:
            report_to_planner(self.planner, report, self.h)
        status, plans = None, None
        if request is not None and self.planner.ready():
            self.last_plans = self.planner.make_plans(request.start_ns, request.next_start_ns, self.tracks)
            status, plans = self.last_plans.output, plan_frames(self.last_plans)
        tracks = self._publish_tracks(t_ns)
        mu, sent = self.link.finish_step(t_ns, truth_ned, plans)
        self.mu_ned[sent] = mu[sent]
        self.held_mu_ns[sent] = t_ns
        fresh = (self.held_mu_ns >= 0) & (t_ns - self.held_mu_ns <= self.mu_timeout_ns)
        tau, x1, saturated, failsafe = self._control_fresh(t_ns, eta, q, nu, omega, nu_r, fresh)
        for i in range(self.n):
            self.world.hold_command(i, tau[i])
        self.world.advance(self.period_ns)
        mu_record = np.where(fresh[:, None], self.mu_ned, 0.0)
        return StepRecord(t_ns, eta, q, nu, omega, mu_record, tau, status, x1, saturated, failsafe, tracks, truth)

    def _control_fresh(self, t_ns, eta, q, nu, omega, nu_r, fresh):
        """The controllers' answers; one without fresh mu commands its failsafe output (the node's rule)."""
        tau, x1, saturated, failsafe = self._control(t_ns, eta, q, nu, omega, nu_r, only=fresh)
        tau[~fresh] = (min(self.failsafe_thrust_n, self.thrust_max_n), 0.0, 0.0)
        saturated[~fresh] = False
        failsafe[~fresh] = True
        return tau, x1, saturated, failsafe


def closed_loop_for(scenario: scn.Scenario) -> ClosedLoop:
    """The scenario's ROS-free loop: over the acoustic link when ``comms.mode`` is acoustic, else the
    centralized one."""
    if scenario.data['comms']['mode'] == 'acoustic':
        return AcousticClosedLoop(scenario)
    return ClosedLoop(scenario)
