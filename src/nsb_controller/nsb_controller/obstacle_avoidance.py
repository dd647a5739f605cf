"""Collision-cone obstacle avoidance of the barycenter (paper (40)-(46)).

Horizontal plane only; obstacles move with constant velocity. Each obstacle row
is [x, y, z, vx, vy, vz, radius, avoidance_radius] in world_ned.

Obstacles are vertical cylinders: z and vz of a row are ignored.

Design choices:
- conflict (41): |angle(-p_rel, v_rel)| <= alpha and alpha > alpha_min, with
  v_rel built from the unmodified LOS velocity; while an avoidance is active, any
  other obstacle is also in conflict if the commanded avoidance velocity heads
  into its cone;
- hysteresis: the active obstacle stays active while the angle is within
  alpha + exit_margin and alpha > alpha_min - alpha_margin;
- most urgent obstacle: the conflicting one with the largest alpha (closest
  relative to its avoidance radius); the active one is only replaced when
  another's alpha exceeds it by switch_margin;
- side: chosen once per activation and kept while that obstacle is active. Prefer
  the +-alpha edge whose velocity does not head into another obstacle's cone, then
  the one deviating least from the reference heading: the path tangent (or v_rel)
  on a fresh activation, the current avoidance heading when switching obstacles;
- cone profile "paper": alpha = asin(R/d), pi/2 inside the disc d < R;
  "c1": asin for d >= R + blend, pi/2 + cap tanh(k (R - d)/cap) inside, and a
  cubic Hermite blend in between matching value and slope at both ends.
  d alpha/dt = alpha'(d) p_rel.pdot_rel/d for either, which for asin is the
  corrected (46) (with the minus sign).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

OBSTACLE_COLUMNS = ("x", "y", "z", "vx", "vy", "vz", "radius", "avoidance_radius")
_EPS = 1e-9


@dataclass(frozen=True)
class AvoidanceConfig:
    alpha_min_rad: float = math.radians(20.0)
    cone_profile: str = "c1"            # "c1" | "paper"
    blend_m: float = 2.0                # c1: blend width outside the disc
    recovery_slope: float = 0.1         # c1: d alpha / d(R - d) inside the disc [rad/m]
    recovery_cap_rad: float = math.pi / 6.0
    exit_margin_rad: float = math.radians(5.0)
    alpha_margin_rad: float = math.radians(2.0)
    switch_margin_rad: float = math.radians(5.0)
    side_reference: str = "tangent"     # "tangent" | "vrel"


def validate_obstacles(obstacles) -> np.ndarray:
    """Return obstacles as a (k, 8) float array; ValueError on bad rows."""
    if obstacles is None:
        return np.zeros((0, 8))
    obs = np.asarray(obstacles, dtype=float)
    if obs.size == 0:
        return np.zeros((0, 8))
    if obs.ndim == 1:
        obs = obs[None, :]
    if obs.ndim != 2 or obs.shape[1] != 8:
        raise ValueError("obstacles must have rows [x, y, z, vx, vy, vz, radius, "
                         f"avoidance_radius] (got shape {obs.shape})")
    if not np.all(np.isfinite(obs)):
        raise ValueError("obstacles contain non-finite values")
    if np.any(obs[:, 6] < 0.0):
        raise ValueError("obstacles radius must be >= 0")
    if np.any(obs[:, 7] < obs[:, 6]):
        raise ValueError("obstacles avoidance_radius must be >= radius")
    return obs


def cone_angle(d, R, cfg: AvoidanceConfig):
    """Cone half-angle alpha(d) (41) and d alpha / d d, vectorized over d and R = r_o + r_f."""
    d = np.asarray(d, dtype=float)
    R = np.broadcast_to(np.asarray(R, dtype=float), d.shape)
    alpha = np.empty_like(d)
    slope = np.empty_like(d)
    inside = d < R
    out = ~inside

    def asin_branch(dd, RR):
        dd = np.maximum(dd, RR * (1.0 + 1e-12))
        a = np.arcsin(np.clip(RR / dd, 0.0, 1.0))
        s = -RR / (dd * np.sqrt(dd * dd - RR * RR))
        return a, s

    if cfg.cone_profile == "paper":
        alpha[inside], slope[inside] = math.pi / 2.0, 0.0
        alpha[out], slope[out] = asin_branch(d[out], R[out])
        return alpha, slope
    k, cap, b = cfg.recovery_slope, cfg.recovery_cap_rad, cfg.blend_m
    # inside the disc: pi/2 + cap tanh(k (R - d)/cap)
    t = np.tanh(k * (R[inside] - d[inside]) / cap)
    alpha[inside] = math.pi / 2.0 + cap * t
    slope[inside] = -k * (1.0 - t * t)
    far = out & (d >= R + b)
    alpha[far], slope[far] = asin_branch(d[far], R[far])
    mid = out & ~far
    if np.any(mid):
        Rm = R[mid]
        f0, m0 = math.pi / 2.0, -k
        f1, m1 = asin_branch(Rm + b, Rm)
        tt = (d[mid] - Rm) / b
        t2, t3 = tt * tt, tt * tt * tt
        h00, h10, h01, h11 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + tt, -2 * t3 + 3 * t2, t3 - t2
        alpha[mid] = h00 * f0 + h10 * b * m0 + h01 * f1 + h11 * b * m1
        g00, g10, g01, g11 = 6 * t2 - 6 * tt, 3 * t2 - 4 * tt + 1, -6 * t2 + 6 * tt, 3 * t2 - 2 * tt
        slope[mid] = (g00 * f0 + g10 * b * m0 + g01 * f1 + g11 * b * m1) / b
    return alpha, slope


def _cone_offset(p_rel: np.ndarray, v_rel: np.ndarray) -> np.ndarray:
    """|angle(-p_rel, v_rel)| row-wise (41)."""
    crs = -p_rel[:, 0] * v_rel[:, 1] + p_rel[:, 1] * v_rel[:, 0]
    dot = -(p_rel[:, 0] * v_rel[:, 0] + p_rel[:, 1] * v_rel[:, 1])
    return np.abs(np.arctan2(crs, dot))


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class AvoidanceResult:
    active: bool
    index: int             # row in the obstacle array, -1 if inactive
    obstacle_id: int       # caller's id for that row, -1 if inactive
    side: int              # +1 / -1 (psi_OA = atan2(-p_rel) + side alpha), 0 if inactive
    alpha: float           # cone angle of the active obstacle (0 if inactive)
    in_disc: bool          # barycenter within r_o + r_f of the active obstacle
    v_xy: np.ndarray       # horizontal desired velocity (42) (or LOS if inactive)
    dv_xy: np.ndarray      # its time derivative (43)


class ObstacleAvoidance:
    """Stateful selector + (42)-(46) for the barycenter; call step() once per update."""

    def __init__(self, cfg: AvoidanceConfig):
        if cfg.cone_profile not in ("c1", "paper"):
            raise ValueError(f"cone_profile must be 'c1' or 'paper' (got {cfg.cone_profile!r})")
        if cfg.side_reference not in ("tangent", "vrel"):
            raise ValueError(f"oa_side_reference must be 'tangent' or 'vrel' "
                             f"(got {cfg.side_reference!r})")
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self.active_id: int | None = None
        self.side: int = 0
        self.last_v_xy = np.zeros(2)

    def step(self, p_b: np.ndarray, pdot_b: np.ndarray, v_los: np.ndarray,
             dv_los: np.ndarray, tangent_heading: float, obstacles: np.ndarray,
             ids: np.ndarray, r_f: float) -> AvoidanceResult:
        cfg = self.cfg
        inactive = AvoidanceResult(False, -1, -1, 0, 0.0, False, v_los[:2].copy(),
                                   dv_los[:2].copy())
        if obstacles.shape[0] == 0:
            self.reset()
            return inactive
        p_rel = p_b[:2] - obstacles[:, 0:2]                       # (k,2)
        pdot_rel = pdot_b[:2] - obstacles[:, 3:5]                 # ground barycenter rate
        v_rel = v_los[:2] - obstacles[:, 3:5]                     # LOS relative velocity
        R = obstacles[:, 7] + r_f
        d = np.hypot(p_rel[:, 0], p_rel[:, 1])
        alpha, dalpha_dd = cone_angle(np.maximum(d, _EPS), R, cfg)
        speed = np.hypot(v_rel[:, 0], v_rel[:, 1])
        valid = (speed > _EPS) & (d > _EPS)
        ang = _cone_offset(p_rel, v_rel)                          # |angle(-p_rel, v_rel)|
        enter = valid & (ang <= alpha) & (alpha > cfg.alpha_min_rad)
        stay = valid & (ang <= alpha + cfg.exit_margin_rad) & (alpha > cfg.alpha_min_rad
                                                                 - cfg.alpha_margin_rad)
        prev = None
        if self.active_id is not None:
            hit = np.flatnonzero(ids == self.active_id)
            prev = int(hit[0]) if hit.size else None
            # while avoiding, an obstacle is also in conflict if the velocity being
            # commanded (last avoidance velocity) heads into its cone
            ang_cmd = _cone_offset(p_rel, self.last_v_xy[None, :] - obstacles[:, 3:5])
            also = valid & (ang_cmd <= alpha) & (alpha > cfg.alpha_min_rad)
            if prev is not None:
                also[prev] = False
            enter = enter | also
        cur = prev if (prev is not None and stay[prev]) else None
        chosen = cur
        if cur is not None:
            better = enter & (alpha > alpha[cur] + cfg.switch_margin_rad)
            if np.any(better):
                chosen = int(np.flatnonzero(better)[np.argmax(alpha[better])])
        elif np.any(enter):
            chosen = int(np.flatnonzero(enter)[np.argmax(alpha[enter])])
        if chosen is None:
            self.reset()
            return inactive
        base = math.atan2(-p_rel[chosen, 1], -p_rel[chosen, 0])
        if chosen != cur:                       # (re)activation: pick the side once
            if self.active_id is not None:      # switching while avoiding: keep turning
                ref = math.atan2(self.last_v_xy[1], self.last_v_xy[0])
            elif cfg.side_reference == "tangent":
                ref = tangent_heading
            else:
                ref = math.atan2(v_rel[chosen, 1], v_rel[chosen, 0])
            # prefer an edge whose velocity does not head into another obstacle's cone,
            # then the one deviating least from the reference heading
            score = []
            for side in (1, -1):
                psi_c = base + side * alpha[chosen]
                v_c = speed[chosen] * np.array([math.cos(psi_c), math.sin(psi_c)]) \
                    + obstacles[chosen, 3:5]
                hits = valid & (alpha > cfg.alpha_min_rad) & (
                    _cone_offset(p_rel, v_c[None, :] - obstacles[:, 3:5]) <= alpha)
                hits[chosen] = False
                score.append((int(np.count_nonzero(hits)), abs(float(_wrap(psi_c - ref)))))
            self.side = 1 if score[0] <= score[1] else -1
            self.active_id = int(ids[chosen])
        c = chosen
        s = self.side
        a = float(alpha[c])
        pr, pd = p_rel[c], pdot_rel[c]
        dd = max(float(d[c]), _EPS)
        # (46) corrected: alpha_dot = alpha'(d) d_dot (= -R p.pdot/(d^2 sqrt(d^2-R^2)) for asin)
        alpha_dot = float(dalpha_dd[c]) * float(pr @ pd) / dd
        psi = base + s * a                                        # (44)
        psi_dot = (pr[0] * pd[1] - pr[1] * pd[0]) / dd**2 + s * alpha_dot   # (45)
        vr = v_rel[c]
        sp = float(speed[c])
        sp_dot = float(vr @ dv_los[:2]) / sp                      # d||v_rel||/dt, v_o const
        cpsi, spsi = math.cos(psi), math.sin(psi)
        v_xy = sp * np.array([cpsi, spsi]) + obstacles[c, 3:5]    # (42)
        dv_xy = sp_dot * np.array([cpsi, spsi]) + sp * psi_dot * np.array([-spsi, cpsi])  # (43)
        self.last_v_xy = v_xy
        return AvoidanceResult(True, c, int(ids[c]), s, a, bool(d[c] < R[c]), v_xy, dv_xy)
