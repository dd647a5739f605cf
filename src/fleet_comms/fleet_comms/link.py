"""The acoustic link of a fleet as one object (ROS-free): TDMA, channel, frames, the vehicles' players.

One call per control step, in two halves, so the topside can be asked for plans in between:

1. ``begin_step(t)``: every frame due by t arrives (state reports for the topside; plans for the
   vehicles' players); each vehicle whose slot has started sends its report (its own navigation
   estimate at t and the plan it is playing); if the topside's slot has started, the request for
   plans is returned (the plans start when that slot ends, rounded up to a control step);
2. ``finish_step(t, plans)``: the topside's plan frames go out one after the other in its slot, and
   every vehicle plays its plan at t (``PlanPlayer``).

TDMA cycle: one slot per vehicle in fleet order, then the topside's. Each frame takes its length at the
bit rate plus range / c to arrive (the range to the topside modem when it is sent), and is lost with
the channel's probability for that range; every draw comes from the channel's seeded generator in a
fixed order, so a lockstep mission repeats. The graph (fleet_comms.link_node) and the ROS-free loop
(fleet_mission.closed_loop) both drive this class.
"""
from __future__ import annotations

import dataclasses
from typing import List, Optional, Sequence, Tuple

import numpy as np

from auv_model.lauv import euler_from_quat, quat_from_euler

from . import frames
from .channel import TOPSIDE, AcousticChannel, ChannelConfig, TdmaSchedule
from .plan_player import PlanPlayer


@dataclasses.dataclass(frozen=True)
class LinkConfig:
    vehicle_slot_s: float
    topside_slot_s: float
    channel: ChannelConfig
    topside_position_ned: Tuple[float, float, float]
    step_ns: int                       # the control step (state period)
    fallback_after_s: float            # a vehicle without a plan holds its course this long, then failsafe


@dataclasses.dataclass(frozen=True)
class PlanRequest:
    t_ns: int                          # the step the topside slot started at
    start_ns: int                      # the plans start here (the slot's end, on a control step)
    next_start_ns: int                 # and the next ones there


@dataclasses.dataclass(frozen=True)
class ReceivedReport:
    vehicle_index: int
    t_delivered_ns: int
    report: frames.StateReport         # as decoded from the frame

    def odometry(self):
        """(eta (3,), q (4,) w x y z, nu (3,), omega (3,)) as the report gives them."""
        r = self.report
        q = np.asarray(quat_from_euler(*r.euler_rad), float).reshape(4)
        return np.asarray(r.position_ned, float), q, np.asarray(r.nu_body, float), np.asarray(r.omega_body, float)


def ceil_to_step(t_ns: int, step_ns: int) -> int:
    return -(-t_ns // step_ns) * step_ns


class AcousticLink:
    """The whole fleet's link; vehicles are indexed as in ``names``."""

    def __init__(self, names: Sequence[str], config: LinkConfig):
        self.names, self.config, self.n = list(names), config, len(names)
        self.schedule = TdmaSchedule(self.names + [TOPSIDE], [config.vehicle_slot_s] * self.n + [config.topside_slot_s])
        self.channel = AcousticChannel(config.channel)
        self.players = [PlanPlayer(int(round(config.fallback_after_s * 1e9))) for _ in self.names]
        self.topside_ned = np.asarray(config.topside_position_ned, float)
        self.topside_slot_ns = self.schedule.slot_of(TOPSIDE).length_ns
        self.last_t_ns: Optional[int] = None
        self.reports_delivered = 0

    def ranges_m(self, positions_ned: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.asarray(positions_ned, float) - self.topside_ned, axis=1)

    def begin_step(self, t_ns: int, true_positions_ned: np.ndarray, eta_ned, q_ned_body, nu_body, omega_body
                   ) -> Tuple[List[ReceivedReport], Optional[PlanRequest]]:
        """Arrivals due by t, the reports sent at t; the topside's request if its slot started."""
        reports = []
        for delivery in self.channel.pop_due(t_ns):
            if delivery.receiver == TOPSIDE:
                report = frames.decode_report(delivery.payload)
                reports.append(ReceivedReport(report.vehicle_index, delivery.t_ns, report))
            else:
                plan = frames.decode_plan(delivery.payload)
                self.players[plan.vehicle_index].receive(plan.plan_id, plan.start_ns, plan.step_ns, plan.mu_ned)
        self.reports_delivered += len(reports)
        ranges = self.ranges_m(true_positions_ned)
        request = None
        for slot_start_ns, slot in self.schedule.starts_in(self.last_t_ns, t_ns):
            if slot.owner == TOPSIDE:
                start = ceil_to_step(slot_start_ns + slot.length_ns, self.config.step_ns)
                following = ceil_to_step(slot_start_ns + self.schedule.cycle_ns + slot.length_ns, self.config.step_ns)
                request = PlanRequest(t_ns, start, following)
            else:
                i = self.names.index(slot.owner)
                self._send_report(t_ns, i, ranges[i], eta_ned[i], q_ned_body[i], nu_body[i], omega_body[i])
        self.last_t_ns = t_ns
        return reports, request

    def _send_report(self, t_ns, i, range_m, eta, q, nu, omega):
        current = self.players[i].current(t_ns)
        euler = np.array(euler_from_quat(np.asarray(q, float)[None, :]), float).reshape(3)
        report = frames.StateReport(i, t_ns, np.asarray(eta, float), euler, np.asarray(nu, float),
                                    np.asarray(omega, float), current[1] if current is not None else 0)
        self.channel.send(t_ns, self.names[i], TOPSIDE, frames.encode_report(report), float(range_m))

    def finish_step(self, t_ns: int, true_positions_ned: np.ndarray, plans: Optional[List[frames.PlanFrame]]):
        """Send the topside's plan frames (if any, back to back from t); mu (n,3) each vehicle plays at t and
        (n,) whether it sends one at all."""
        if plans:
            ranges = self.ranges_m(true_positions_ned)
            send_ns = t_ns
            for plan in plans:
                payload = frames.encode_plan(plan)
                self.channel.send(send_ns, TOPSIDE, self.names[plan.vehicle_index], payload,
                                  float(ranges[plan.vehicle_index]))
                send_ns += self.channel.frame_duration_ns(len(payload))
        mu, sends = np.zeros((self.n, 3)), np.zeros(self.n, bool)
        for i, player in enumerate(self.players):
            played, _ = player.play(t_ns)
            if played is not None:
                mu[i], sends[i] = played, True
        return mu, sends
