"""The vehicle side of the acoustic link: the plans of mu a vehicle holds and plays (ROS-free).

A plan is the topside's mu for every control step from its start time. The vehicle plays, at each
control step t, the newest plan it holds whose start has come, at the step of the plan t is in
(``played_mu``): on its own clock, so a plan that arrives late is joined where it stands, and a plan
that arrives early waits for its start. The topside predicts the fleet with the same rule.

Without a plan to play (none yet, or the last one ran out) the vehicle holds its course (mu = 0,
which the topside predicts too) for ``fallback_after_ns``; after that it sends no mu at all and the
hand-position controller's failsafe takes over (mu stale for its mu_timeout_s), as it does when the
supervisor is gone.
"""
from __future__ import annotations

from typing import List, Optional, Tuple

import numpy as np


def played_mu(mu_plan: np.ndarray, start_ns: int, step_ns: int, t_ns: int) -> Optional[np.ndarray]:
    """The mu a plan gives at control step t (zero-order hold per step), None outside the plan."""
    k = (t_ns - start_ns) // step_ns
    return mu_plan[k] if 0 <= k < len(mu_plan) else None


class PlanPlayer:
    """One vehicle's received plans and what it plays."""

    def __init__(self, fallback_after_ns: int, kept: int = 3):
        self.fallback_after_ns, self.kept = fallback_after_ns, kept
        self.plans: List[Tuple[int, int, int, np.ndarray]] = []    # (start_ns, plan_id, step_ns, mu), by start
        self.last_played_ns: Optional[int] = None
        self.first_ns: Optional[int] = None

    def receive(self, plan_id: int, start_ns: int, step_ns: int, mu_ned: np.ndarray) -> None:
        """Hold a plan (a repeated id is ignored); only the newest few are kept."""
        if any(held_id == plan_id for _, held_id, _, _ in self.plans):
            return
        self.plans.append((start_ns, plan_id, step_ns, np.asarray(mu_ned, float)))
        self.plans.sort(key=lambda plan: plan[0])
        del self.plans[:-self.kept]

    def current(self, t_ns: int):
        """The plan playing at t (the newest whose start has come), or None."""
        for plan in reversed(self.plans):
            if plan[0] <= t_ns:
                return plan
        return None

    def play(self, t_ns: int) -> Tuple[Optional[np.ndarray], int]:
        """(mu at t or None: send nothing, the controller's failsafe decides; id of the plan playing, 0: none)."""
        if self.first_ns is None:
            self.first_ns = t_ns
        plan = self.current(t_ns)
        plan_id = plan[1] if plan is not None else 0
        mu = played_mu(plan[3], plan[0], plan[2], t_ns) if plan is not None else None
        if mu is not None:
            self.last_played_ns = t_ns
            return mu, plan_id
        since = self.last_played_ns if self.last_played_ns is not None else self.first_ns
        if t_ns - since <= self.fallback_after_ns:
            return np.zeros(3), plan_id
        return None, plan_id
