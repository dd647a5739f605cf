"""The topside supervisor over an acoustic link: predicted hand points and plans of mu (ROS-free).

Over an acoustic link the supervisor hears each vehicle once per TDMA cycle, seconds late, and its
commands reach the vehicles once per cycle, late or not at all. The hand-position controller makes
this tractable: its exact linearization turns every hand point into a double integrator driven by
the mu it plays (x1_ddot = mu: the linearized vehicle (17)); a constant current is already in the ground velocity a
vehicle reports. So the topside

- rolls each report (hand position and ground velocity when the vehicle measured them, and the plan
  it was playing) forward to the present exactly, through the mu that plan gave at each control step
  (``double_integrator_step``, zero-order hold as the controller applies it);
- at each of its slots runs the NSB (9) ahead over the predicted fleet, every vehicle a double
  integrator driven by the NSB's own mu, quantized exactly as the frame carries it, from the instant
  the new plans start, and sends each vehicle its mu for every control step of the horizon;
- assumes the rule the vehicle plays by (``fleet_comms.plan_player.played_mu``): the newest plan
  it holds whose start has come, the step of the plan the clock is in, zero after the plan's end.

A plan sent after a vehicle's last report is assumed received; a report says which plan the vehicle
was actually playing, so the prediction is exact again as soon as one arrives. With exact states and
no disturbance the plans are what the centralized supervisor would command.

``naive=True`` is the baseline that ignores all of this: the last report of each vehicle as it is
(stale by its age), one NSB update per cycle, and its mu held for the whole plan.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np

from fleet_common.units import NS_PER_S
from fleet_comms.plan_player import played_mu

from .nsb import NsbOutput, NsbSupervisor
from .tracks import TrackHistory

#: Plan ids are 16-bit on the wire; 0 means "no plan".
MAX_PLAN_ID = 65535
#: Plans remembered to roll reports forward through (a report older than this many cycles is stale anyway).
SENT_PLANS_KEPT = 8


def double_integrator_step(p_ned: np.ndarray, v_ned: np.ndarray, mu_ned: np.ndarray, dt_s: float):
    """Exact step of x1_ddot = mu with mu held over dt_s: (p + v dt + mu dt^2 / 2, v + mu dt)."""
    return p_ned + v_ned * dt_s + (0.5 * dt_s * dt_s) * mu_ned, v_ned + mu_ned * dt_s


@dataclasses.dataclass(frozen=True)
class HandReport:
    """What the topside knows of one vehicle from its last report."""
    t_ns: int              # when the vehicle measured it
    p_ned: np.ndarray      # (3,) hand position [m]
    v_ned: np.ndarray      # (3,) hand velocity over ground [m/s]
    plan_id: int           # the plan it was playing (0: none)


@dataclasses.dataclass(frozen=True)
class Plan:
    """One plan per vehicle, sent in one topside slot: mu for every control step from start_ns."""
    plan_id: int
    start_ns: int
    step_ns: int
    mu_ned: np.ndarray     # (n, steps, 3)


@dataclasses.dataclass(frozen=True)
class PlanSet:
    plan: Plan
    output: NsbOutput      # the NSB update at the plan's start, on the predicted fleet
    p_ned: np.ndarray      # (n,3) predicted hand positions at the start
    v_ned: np.ndarray      # (n,3)
    active: np.ndarray     # (n,) vehicles heard from within stale_after_ns


class HandPlanner:
    """Topside: the latest report per vehicle, the plans sent, the NSB run ahead to make new plans."""

    def __init__(self, nsb: NsbSupervisor, step_ns: int, horizon_steps: int,
                 quantize: Callable[[np.ndarray], np.ndarray], stale_after_ns: int, naive: bool = False):
        if horizon_steps < 1 or step_ns <= 0:
            raise ValueError('a plan needs at least one step of positive length')
        self.nsb, self.n = nsb, nsb.n
        self.step_ns, self.horizon_steps, self.quantize = step_ns, horizon_steps, quantize
        self.stale_after_ns, self.naive = stale_after_ns, naive
        self.reports: List[Optional[HandReport]] = [None] * self.n
        self.sent: Dict[int, Plan] = {}
        self.last_id = 0
        self.nsb_state_at: Optional[Tuple[int, tuple]] = None   # (t_ns, NSB state) for the next plan's start

    def report(self, i: int, report: HandReport) -> None:
        """Keep the newest report of vehicle i (a late duplicate or an older one changes nothing)."""
        last = self.reports[i]
        if last is None or report.t_ns > last.t_ns:
            self.reports[i] = report

    def ready(self) -> bool:
        """Every vehicle has reported at least once (until then the topside knows no fleet to plan for)."""
        return all(r is not None for r in self.reports)

    def make_plans(self, start_ns: int, next_start_ns: int, tracks: TrackHistory) -> PlanSet:
        """The plans that start at start_ns (the next ones will start at next_start_ns)."""
        if not self.ready():
            raise RuntimeError('make_plans before every vehicle reported')
        active = np.array([start_ns - r.t_ns <= self.stale_after_ns for r in self.reports])
        if self.naive:
            p = np.array([r.p_ned for r in self.reports])
            v = np.array([r.v_ned for r in self.reports])
            mu, out = self._held_plan(p, v, active, start_ns, next_start_ns, tracks)
        else:
            p, v = self.predict(start_ns)
            mu, out = self._rollout(p, v, active, start_ns, next_start_ns, tracks)
        self.last_id = self.last_id % MAX_PLAN_ID + 1
        plan = Plan(self.last_id, start_ns, self.step_ns, mu)
        self.sent[plan.plan_id] = plan
        for old in sorted(self.sent, key=lambda k: self.sent[k].start_ns)[:-SENT_PLANS_KEPT]:
            del self.sent[old]
        return PlanSet(plan, out, p, v, active)

    # ---------------------------------------------------------------- prediction
    def _plans_held(self, i: int, report: HandReport) -> List[Tuple[int, np.ndarray]]:
        """(start, mu (steps,3)) of the plans vehicle i plays from its report on, oldest first: the one it
        reported, then every plan sent since its report (assumed received)."""
        held = []
        reported = self.sent.get(report.plan_id)
        if reported is not None:
            held.append((reported.start_ns, reported.mu_ned[i]))
        for plan in sorted(self.sent.values(), key=lambda plan: plan.start_ns):
            if plan.start_ns > report.t_ns and plan.plan_id != report.plan_id:
                held.append((plan.start_ns, plan.mu_ned[i]))
        return held

    def predict(self, t_ns: int) -> Tuple[np.ndarray, np.ndarray]:
        """Every vehicle's hand position and velocity at t_ns: its report rolled forward through the mu it
        played at each control step since (``played_mu`` on the plans it holds)."""
        p = np.array([r.p_ned for r in self.reports], float)
        v = np.array([r.v_ned for r in self.reports], float)
        dt_s = self.step_ns / NS_PER_S
        for i, report in enumerate(self.reports):
            held = self._plans_held(i, report)
            for t in range(report.t_ns, t_ns, self.step_ns):
                mu = np.zeros(3)
                for start_ns, mu_plan in reversed(held):
                    if start_ns <= t:
                        played = played_mu(mu_plan, start_ns, self.step_ns, t)
                        mu = played if played is not None else mu
                        break
                p[i], v[i] = double_integrator_step(p[i], v[i], mu, dt_s)
        return p, v

    def _rollout(self, p, v, active, start_ns: int, next_start_ns: int, tracks: TrackHistory):
        """The NSB run ahead over the predicted fleet for the horizon: mu (n, steps, 3), quantized as sent,
        and the update at the start. The NSB's own state (xi, p_v, avoidance) is carried from the
        previous rollout's step at this start, and saved at next_start_ns for the next one."""
        if self.nsb_state_at is not None:
            self.nsb.restore_state(self.nsb_state_at[1])
        dt_s = self.step_ns / NS_PER_S
        mu_plan = np.zeros((self.n, self.horizon_steps, 3))
        first, saved = None, None
        for k in range(self.horizon_steps):
            t_ns = start_ns + k * self.step_ns
            if t_ns >= next_start_ns and saved is None:
                saved = (t_ns, self.nsb.save_state())
            _, obstacles = tracks.at(t_ns)
            out = self.nsb.step(p, v, obstacles, dt=dt_s, active_mask=active)
            first = out if k == 0 else first
            mu = self.quantize(np.where(active[:, None], out.mu_ned, 0.0))
            mu_plan[:, k] = mu
            p, v = double_integrator_step(p, v, mu, dt_s)
        self.nsb_state_at = saved or (start_ns + self.horizon_steps * self.step_ns, self.nsb.save_state())
        return mu_plan, first

    def _held_plan(self, p, v, active, start_ns: int, next_start_ns: int, tracks: TrackHistory):
        """The naive baseline: one update on the reports as they are, its mu held for the plan."""
        _, obstacles = tracks.at(start_ns)
        out = self.nsb.step(p, v, obstacles, dt=(next_start_ns - start_ns) / NS_PER_S, active_mask=active)
        mu = self.quantize(np.where(active[:, None], out.mu_ned, 0.0))
        return np.repeat(mu[:, None, :], self.horizon_steps, axis=1), out
