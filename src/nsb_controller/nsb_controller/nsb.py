"""NSB supervisor for a fleet of double integrators (paper section II, III-B..D).

mu = v1 + N1 v2 + N12 v3   (9), tasks in priority order COLAV > formation > path.

Structure used instead of generic SVDs on 3n x 3n matrices:
- J2^+ closed form (tasks.j2_pinv_apply); J3^+ = 1 (x) I3 (30);
- J1 is l x 3n with l small: J1^+ from the l x l Gram matrix (tasks.pinv_rows),
  N1 x = x - J1^+ J1 x applied to vectors;
- N12 = projector onto null([J1; J2]). null(J2) = {1 (x) a}. A COLAV row between two
  movable vehicles annihilates 1 (x) a, so N12 = N2 = (1/n) 1 1^T (x) I3 unless a
  pair involves an immovable (stale) vehicle; those rows u_k^T restrict a to the
  complement of span{u_k}: N12 x = 1 (x) P mean(x), P = I - U^+ U.

Cost at small n is the number of numpy calls, not arithmetic: barycenter and
path quantities (3-vectors) are plain floats (tasks.path_following, paths.jet,
obstacle_avoidance), per-vehicle quantities one vectorized expression over all
active rows, and what depends only on the active set is cached (_ActiveSet).

Velocities are ground-referenced (see tasks.py). State: xi and p_v, advanced
after mu is computed with a second-order Taylor step using the analytic
xi_ddot and dv_LOS/dt (local error O(dt^3) under zero-order-held mu).
xi_ddot is the exact time derivative of (39) at the measured barycenter
velocity (nothing neglected); it enters sigma_d2_ddot and the xi update.

Errors reported: formation_error over all active slots,
sqrt(sum_i ||p_i - p_b - R_p p_f,i||^2), and formation_error_task over the
n-1 task rows ||sigma2 - sigma_d2|| (24)-(25); path error p_b^p (18) and its norm.

Stale vehicles (active_mask False) get mu = 0, leave formation and path tasks
(remaining offsets re-centered to sum to zero), and stay in COLAV as immovable
points (only the movable vehicle's columns in J1; the position and velocity given
for them are used as they are, so pass the last known or a predicted state).
When the active set changes, p_v is shifted by the jump of the barycenter so
p_b - p_v stays continuous.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping, NamedTuple, Optional, Sequence

import numpy as np

from fleet_common.units import NS_PER_S

from . import tasks
from .obstacle_avoidance import CONE_PROFILES, AvoidanceConfig, ObstacleAvoidance, validate_obstacles
from .paths import closest_xi, path_frame, path_from_config


def _check_number(name: str, value: Any, allow_zero: bool) -> float:
    """``value`` as a finite float > 0 (>= 0 with allow_zero), or ValueError naming ``name``."""
    bound = '>= 0' if allow_zero else '> 0'
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number {bound} (got {value!r})") from None
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be {bound} (got {value!r})")
    return x


def _check_positive(name: str, value: Any) -> float:
    return _check_number(name, value, allow_zero=False)


def _check_nonneg(name: str, value: Any) -> float:
    return _check_number(name, value, allow_zero=True)


#: The velocity the path task (31) damps against v_LOS: the barycenter's over ground (this suite's
#: default: the integral p_v then only removes what the double-integrator model misses) or through
#: the water (the paper: p_v absorbs the current, p_b - p_v -> Lambda_i3^-1 Lambda_p3 V_c (36a)).
PATH_VELOCITIES = ("ground", "relative")


@dataclass(frozen=True)
class NsbGains:
    """Task gains, positive scalars (times identity). Defaults: docs/DESIGN.md section 5.2."""

    lambda_p1: float = 0.5     # COLAV stiffness (23)
    lambda_d1: float = 1.41    # COLAV damping (23)
    lambda_d2: float = 0.5     # formation damping (28)
    v2_max: float = 0.25       # formation saturation (28)
    lambda_p2: float = 0.25    # formation stiffness inside sat (28)
    lambda_p3: float = 0.5     # path velocity gain (31)
    lambda_i3: float = 0.0625  # path integral gain (31)

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _check_positive(f"gains.{f.name}",
                                                             getattr(self, f.name)))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "NsbGains":
        names = {f.name for f in fields(cls)}
        for key in d:
            if key not in names:
                raise ValueError(f"gains.{key} is not a known gain (allowed: {sorted(names)})")
        return cls(**dict(d))


@dataclass(frozen=True)
class MissionConfig:
    """Mission parameters. formation_offsets_path: (n,3) slots p_f,i in the formation
    frame (same axes as the path frame), summing to zero."""

    formation_offsets_path: Any
    path: Any
    gains: NsbGains = field(default_factory=NsbGains)
    d_colav: float = 10.0                      # (20) activation / desired distance [m]
    u_los: float = 1.0                         # (32) path speed [m/s]
    delta_0: float = 15.0                      # (34) look-ahead [m]
    k_xi: float = 0.5                          # (39)
    alpha_min_rad: float = math.radians(20.0)  # obstacle avoidance activation
    cone_profile: str = "c1"                   # "c1" | "paper"
    cone_blend_m: float = 2.0
    cone_recovery_slope: float = 0.1           # [rad/m]
    cone_recovery_cap_rad: float = math.pi / 6.0
    oa_exit_margin_rad: float = math.radians(5.0)   # hysteresis on the cone test
    oa_alpha_margin_rad: float = math.radians(2.0)  # hysteresis on alpha_min
    oa_switch_margin_rad: float = math.radians(5.0)  # switch obstacle only if clearly more urgent
    oa_side_reference: str = "tangent"         # "tangent" | "vrel"
    max_vertical_speed_mps: Optional[float] = None
    path_velocity: str = "ground"              # (31): "ground" | "relative" (see _path_task)
    xi0: Optional[float] = None
    xi_search_interval: Optional[tuple] = None
    pinv_rtol: float = 1e-9

    def __post_init__(self):
        off = np.array(self.formation_offsets_path, dtype=float)
        if off.ndim != 2 or off.shape[1] != 3 or off.shape[0] < 1:
            raise ValueError("formation_offsets_path must be an (n,3) array "
                             f"(got shape {off.shape})")
        if not np.all(np.isfinite(off)):
            raise ValueError("formation_offsets_path must be finite")
        if np.linalg.norm(off.sum(axis=0)) > 1e-6:
            raise ValueError("formation_offsets_path must sum to zero (tol 1e-6; got sum "
                             f"{off.sum(axis=0).tolist()})")
        n = off.shape[0]
        if n > 1:
            ii, jj = np.triu_indices(n, 1)
            dup = np.linalg.norm(off[ii] - off[jj], axis=1) < 1e-9
            if np.any(dup):
                k = int(np.flatnonzero(dup)[0])
                raise ValueError(f"formation_offsets_path has duplicate slots {int(ii[k])} "
                                 f"and {int(jj[k])}")
        off.setflags(write=False)
        object.__setattr__(self, "formation_offsets_path", off)
        object.__setattr__(self, "path", path_from_config(self.path))
        if isinstance(self.gains, Mapping):
            object.__setattr__(self, "gains", NsbGains.from_dict(self.gains))
        elif not isinstance(self.gains, NsbGains):
            raise ValueError(f"gains must be NsbGains or a mapping (got {type(self.gains)})")
        for name in ("d_colav", "u_los", "delta_0", "alpha_min_rad", "cone_blend_m",
                     "cone_recovery_cap_rad", "pinv_rtol"):
            object.__setattr__(self, name, _check_positive(name, getattr(self, name)))
        for name in ("k_xi", "cone_recovery_slope", "oa_exit_margin_rad",
                     "oa_alpha_margin_rad", "oa_switch_margin_rad"):
            object.__setattr__(self, name, _check_nonneg(name, getattr(self, name)))
        if self.alpha_min_rad >= math.pi / 2.0:
            raise ValueError(f"alpha_min_rad must be < pi/2 (got {self.alpha_min_rad!r})")
        if self.cone_profile not in CONE_PROFILES:
            raise ValueError(f"cone_profile must be one of {list(CONE_PROFILES)} (got {self.cone_profile!r})")
        if self.path_velocity not in PATH_VELOCITIES:
            raise ValueError(f"path_velocity must be one of {list(PATH_VELOCITIES)} "
                             f"(got {self.path_velocity!r})")
        if self.oa_side_reference not in ("tangent", "vrel"):
            raise ValueError("oa_side_reference must be 'tangent' or 'vrel' "
                             f"(got {self.oa_side_reference!r})")
        if self.max_vertical_speed_mps is not None:
            object.__setattr__(self, "max_vertical_speed_mps", _check_positive(
                "max_vertical_speed_mps", self.max_vertical_speed_mps))
        if self.xi0 is not None:
            x = float(self.xi0)
            if not math.isfinite(x):
                raise ValueError(f"xi0 must be finite (got {self.xi0!r})")
            object.__setattr__(self, "xi0", x)
        if self.xi_search_interval is not None:
            lo, hi = (float(v) for v in self.xi_search_interval)
            if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise ValueError("xi_search_interval must be [lo, hi] with hi > lo "
                                 f"(got {self.xi_search_interval!r})")
            object.__setattr__(self, "xi_search_interval", (lo, hi))

    @property
    def n(self) -> int:
        return int(self.formation_offsets_path.shape[0])

    def avoidance_config(self) -> AvoidanceConfig:
        return AvoidanceConfig(
            alpha_min_rad=self.alpha_min_rad, cone_profile=self.cone_profile,
            blend_m=self.cone_blend_m, recovery_slope=self.cone_recovery_slope,
            recovery_cap_rad=self.cone_recovery_cap_rad,
            exit_margin_rad=self.oa_exit_margin_rad, alpha_margin_rad=self.oa_alpha_margin_rad,
            switch_margin_rad=self.oa_switch_margin_rad, side_reference=self.oa_side_reference)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "MissionConfig":
        """Build from a plain mapping (e.g. YAML). Accepts alpha_min_deg for alpha_min_rad."""
        d = dict(d)
        if "alpha_min_deg" in d:
            d["alpha_min_rad"] = math.radians(float(d.pop("alpha_min_deg")))
        names = {f.name for f in fields(cls)}
        for key in d:
            if key not in names:
                raise ValueError(f"{key} is not a mission parameter (allowed: {sorted(names)})")
        for key in ("formation_offsets_path", "path"):
            if key not in d:
                raise ValueError(f"{key} is required")
        return cls(**d)


def supervisor_update_due(t_ns: int, last_update_ns: Optional[int], period_ns: int) -> bool:
    """Whether a state stamped t_ns is an update instant at the supervisor's rate.

    The first state is one; after that, a state at least one period (less 1 %, so that a
    period that is not a whole number of state periods does not skip one) after the last update.
    """
    return last_update_ns is None or t_ns - last_update_ns >= period_ns - period_ns // 100


def supervisor_update_intervals(t_ns: int, last_update_ns: Optional[int], period_ns: int):
    """(dt, elapsed) of the update at t_ns, for NsbSupervisor.step: dt = the nominal period (the
    advance to the next update), elapsed = the interval since the last update (None at the first),
    bounded to [1 ms, 10 s] against clock jumps. In lockstep at a period of whole state steps they
    are equal; in real time the next step redoes the advance over the elapsed time."""
    def bounded(dt_ns):
        return min(max(dt_ns / NS_PER_S, 1e-3), 10.0)
    return bounded(period_ns), (None if last_update_ns is None else bounded(t_ns - last_update_ns))


@dataclass(frozen=True)
class NsbOutput:
    """Result of one supervisor update (all arrays world_ned unless `_path`)."""

    mu_ned: np.ndarray                # (n,3) commanded hand acceleration (9); 0 for stale
    xi: float                         # path parameter used for this update
    xi_dot: float                     # (39)
    xi_ddot: float                    # d/dt of (39)
    p_v_ned: np.ndarray               # virtual integral state (33) used for this update
    barycenter_ned: np.ndarray        # p_b over the active vehicles
    formation_error: float            # sqrt(sum_i ||p_i - p_b - R_p p_f,i||^2), all active slots
    formation_error_task: float       # ||sigma2 - sigma_d2|| over the n_active - 1 task rows
    path_error_path: np.ndarray       # p_b^p (18)
    path_error: float                 # ||p_b^p||
    colav_active: bool
    formation_active: bool            # >= 2 active vehicles
    path_active: bool                 # >= 1 active vehicle
    obstacle_avoidance_active: bool
    colav_pairs: np.ndarray           # (l,2) fleet indices i < j
    oa_obstacle_index: int            # row of the obstacle array, -1 if none
    oa_obstacle_id: int               # caller's id of that obstacle, -1 if none
    oa_side: int                      # +1 / -1, 0 if inactive
    oa_alpha: float                   # cone angle [rad] of the avoided obstacle
    oa_in_disc: bool                  # barycenter inside r_o + r_f
    v_los_ned: np.ndarray             # desired barycenter velocity entering (31)
    dv_los_ned: np.ndarray            # its time derivative
    desired_positions_ned: np.ndarray  # (n,3) p_p(xi) + R_p p_f,i (active slots re-centered)
    v1_ned: np.ndarray                # (n,3) COLAV task acceleration (23)
    v2_ned: np.ndarray                # (n,3) formation task acceleration (28)
    v3_ned: np.ndarray                # (n,3) path task acceleration (38)
    n1_v2_ned: np.ndarray             # (n,3) N1 v2
    n12_v3_ned: np.ndarray            # (n,3) N12 v3
    active_mask: np.ndarray           # (n,) bool
    formation_radius: float           # r_f = max ||p_f,i|| (active slots)


class _ActiveSet(NamedTuple):
    """What depends only on which vehicles are active (cached per mask)."""

    key: bytes              # mask.tobytes()
    act: np.ndarray         # active fleet indices
    m: int
    all_active: bool
    off_a: np.ndarray       # (m,3) active slots re-centered to sum to zero
    r_f: float              # formation radius max ||p_f,i|| over off_a
    col_of: np.ndarray      # (n,) fleet index -> COLAV column block, -1 if stale


class NsbSupervisor:
    """Central NSB supervisor. step() computes mu from the current state, then
    advances (xi, p_v) by dt; given the time actually elapsed since, the next step first
    redoes that advance over it (real time: the interval is only known then)."""

    def __init__(self, config: MissionConfig):
        if not isinstance(config, MissionConfig):
            config = MissionConfig.from_dict(config)
        self.config = config
        self._avoid = ObstacleAvoidance(config.avoidance_config())
        self.xi: float = float("nan")
        self.p_v_ned = np.full(3, np.nan)
        self._advanced = None     # (xi, p_v, rates, dt) of the last advance, to redo it over the elapsed time
        self.initialized = False
        self._mask = np.ones(config.n, dtype=bool)
        self._active_sets: dict = {}
        self._all_active = np.ones(config.n, dtype=bool)
        self._all_active.setflags(write=False)

    @property
    def n(self) -> int:
        return self.config.n

    # --- state ---------------------------------------------------------------

    def initialize(self, p_ned, active_mask=None, xi0: Optional[float] = None) -> None:
        """xi <- xi0 (argument, else config.xi0, else closest path point to the
        barycenter); p_v <- barycenter. Resets obstacle avoidance."""
        p = self._check_array(p_ned, "p_ned")
        mask = self._check_mask(active_mask)
        p_b = p[mask].mean(axis=0) if np.any(mask) else p.mean(axis=0)
        if xi0 is None:
            xi0 = self.config.xi0
        if xi0 is None:
            xi0 = closest_xi(self.config.path, p_b, self.config.xi_search_interval)
        self.xi = float(xi0)
        self.p_v_ned = p_b.copy()
        self._advanced = None
        self._mask = mask.copy()
        self._avoid.reset()
        self.initialized = True

    def save_state(self) -> tuple:
        """Everything step() changes (xi, p_v, the last advance, the active set, the obstacle
        avoidance's side and track), for restore_state: a predictor rolls the supervisor ahead
        over predicted states and comes back (nsb_controller.predictive)."""
        avoid = {key: copy.copy(value) for key, value in vars(self._avoid).items() if key != "cfg"}
        return (self.xi, self.p_v_ned.copy(), self._advanced, self._mask.copy(), self.initialized, avoid)

    def restore_state(self, state: tuple) -> None:
        xi, p_v, advanced, mask, initialized, avoid = state
        self.xi, self.p_v_ned, self._advanced = xi, p_v.copy(), advanced
        self._mask, self.initialized = mask.copy(), initialized
        vars(self._avoid).update({key: copy.copy(value) for key, value in avoid.items()})

    def _check_array(self, a, name) -> np.ndarray:
        arr = np.asarray(a, dtype=float)
        if arr.shape != (self.n, 3):
            raise ValueError(f"{name} must have shape ({self.n}, 3) (got {arr.shape})")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} contains non-finite values")
        return arr

    def _check_mask(self, active_mask) -> np.ndarray:
        if active_mask is None:
            return self._all_active         # read-only, shared
        mask = np.asarray(active_mask, dtype=bool)
        if mask.shape != (self.n,):
            raise ValueError(f"active_mask must have shape ({self.n},) (got {mask.shape})")
        return mask

    def _active_set(self, mask: np.ndarray) -> _ActiveSet:
        """Per active set (cached): indices, re-centered offsets, r_f, COLAV columns."""
        key = mask.tobytes()
        s = self._active_sets.get(key)
        if s is None:
            if len(self._active_sets) >= 64:
                self._active_sets.clear()
            act = np.flatnonzero(mask)
            m = int(act.size)
            col_of = np.full(self.n, -1)
            col_of[act] = np.arange(m)
            if m:
                off = self.config.formation_offsets_path[act]
                off_a = off - off.mean(axis=0)
                r_f = float(np.max(np.linalg.norm(off_a, axis=1)))
            else:
                off_a, r_f = np.zeros((0, 3)), 0.0
            for a in (act, off_a, col_of):
                a.setflags(write=False)
            s = _ActiveSet(key, act, m, m == self.n, off_a, r_f, col_of)
            self._active_sets[key] = s
        return s

    # --- update --------------------------------------------------------------

    def step(self, p_ned, v_ground_ned, obstacles=None, dt: float = 0.1,
             active_mask=None, obstacle_ids: Optional[Sequence[int]] = None,
             elapsed_s: Optional[float] = None, v_water_ned=None) -> NsbOutput:
        """One supervisor update. p_ned, v_ground_ned: (n,3) ground-referenced hand
        positions/velocities; v_water_ned: (n,3) hand velocities through the water (x2, (17a)),
        required with path_velocity 'relative' and unused otherwise;
        obstacles: rows [x,y,z,vx,vy,vz,radius,avoidance_radius].
        dt: the interval to the next update, xi and p_v are advanced by it after mu (33);
        elapsed_s: the time since the previous update, when known: if it is not the dt that
        update advanced by, that advance is redone over elapsed_s first."""
        cfg, g = self.config, self.config.gains
        p, v, obs, ids, mask, dt = self._checked_inputs(p_ned, v_ground_ned, obstacles, dt, active_mask,
                                                        obstacle_ids)
        if elapsed_s is not None:
            self._catch_up(float(elapsed_s))
        if not self.initialized:
            self.initialize(p, mask)
        n = self.n
        aset = self._active_set(mask)
        act, m = aset.act, aset.m

        self._follow_active_set(p, mask, aset)
        frame = path_frame(cfg.path, self.xi)
        offsets = cfg.formation_offsets_path
        if m == 0:
            return self._idle_output(p, frame, mask)

        pa, va = (p, v) if aset.all_active else (p[act], v[act])
        off_a, r_f = aset.off_a, aset.r_f
        p_b, pdot_b = pa.sum(axis=0) / m, va.sum(axis=0) / m      # barycenter and its rate
        v_b31 = pdot_b if cfg.path_velocity == "ground" else self._water_barycenter_velocity(v_water_ned, act)

        pf, oa, v_los, dv_los, p_v, v3 = self._path_task(frame, p_b, pdot_b, v_b31, obs, ids, r_f, m)
        xi_dot, xi_ddot = pf.xi_dot, pf.xi_ddot

        ft, v2, sigma_d = _formation_task(pa, va, off_a, frame, xi_dot, xi_ddot, p_b, pdot_b, g, m)

        pairs, v1, n1_v2, n12_v3 = self._colav_task(p, v, mask, aset, v2, v3, m)
        mu_a = v1 + n1_v2 + n12_v3                                            # (9)

        full = _fleet_rows(aset, n)
        mu = full(mu_a)
        if not np.isfinite(mu).all():
            raise FloatingPointError("NSB produced a non-finite acceleration")
        if aset.all_active:
            desired = frame.p + sigma_d
        else:
            desired = frame.p + offsets @ frame.R.T
            desired[act] = frame.p + sigma_d
        out = self._output(mu, xi_dot, xi_ddot, p_b, pf.e, ft, pairs, oa, v_los, dv_los,
                           desired, full(v1), full(v2), full(v3), full(n1_v2), full(n12_v3),
                           mask, r_f)

        self._advance(xi_dot, xi_ddot, p_v, v_los, dv_los, dt)
        return out

    def _follow_active_set(self, p, mask, aset) -> None:
        """Keep p_b - p_v continuous when the active set changes (the barycenter jumps with it)."""
        if aset.key != self._mask.tobytes() and aset.m > 0:
            if np.any(self._mask):
                self.p_v_ned = self.p_v_ned + p[aset.act].mean(axis=0) - p[self._mask].mean(axis=0)
            else:                       # fleet back after none was active: re-seat p_v
                self.p_v_ned = p[aset.act].mean(axis=0)
        self._mask = mask.copy()

    def _idle_output(self, p, frame, mask) -> NsbOutput:
        """No vehicle active: no command, every task idle, the slots where they would be."""
        self._avoid.reset()
        zeros = np.zeros((self.n, 3))
        desired = frame.p + self.config.formation_offsets_path @ frame.R.T
        return self._output(zeros, 0.0, 0.0, p.mean(axis=0), (0.0, 0.0, 0.0), None,
                            tasks.ColavPairs(np.zeros(0, int), np.zeros(0, int),
                                             np.zeros(0), np.zeros((0, 3))),
                            None, np.zeros(3), np.zeros(3), desired, zeros, zeros, zeros,
                            zeros, zeros, mask, 0.0)

    def _checked_inputs(self, p_ned, v_ground_ned, obstacles, dt, active_mask, obstacle_ids):
        """The step's inputs checked and as arrays: (p, v, obstacles, their ids, active mask, dt)."""
        p = self._check_array(p_ned, "p_ned")
        v = self._check_array(v_ground_ned, "v_ground_ned")
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"dt must be > 0 (got {dt!r})")
        obs = validate_obstacles(obstacles)
        if obstacle_ids is None:
            ids = range(obs.shape[0])
        else:
            ids = np.asarray(obstacle_ids, dtype=int).reshape(-1)
            if ids.shape[0] != obs.shape[0]:
                raise ValueError("obstacle_ids must have one id per obstacle row")
        return p, v, obs, ids, self._check_mask(active_mask), dt

    def _water_barycenter_velocity(self, v_water_ned, act) -> np.ndarray:
        """The active vehicles' mean hand velocity through the water, J3 x2 (30)."""
        if v_water_ned is None:
            raise ValueError("path_velocity 'relative' needs v_water_ned (the hand velocities through the water)")
        return self._check_array(v_water_ned, "v_water_ned")[act].mean(axis=0)

    def _path_task(self, frame, p_b, pdot_b, v_b31, obs, ids, r_f: float, m: int):
        """The path task: path following (18), (39), (32) with analytic derivatives, obstacle
        avoidance (40)-(46) replacing the horizontal part of v_LOS, and (31), (38) for every active
        vehicle; v_b31 is the barycenter velocity (31) damps (ground or through the water,
        PATH_VELOCITIES); the rates of the LOS law use the ground one, the motion along the path.
        Returns (path following, avoidance result, v_LOS, its rate, p_v, v3)."""
        cfg, g = self.config, self.config.gains
        pf = tasks.path_following(frame, p_b, pdot_b, cfg.u_los, cfg.delta_0, cfg.k_xi)
        v_los, dv_los = list(pf.v_los), list(pf.dv_los)
        if cfg.max_vertical_speed_mps is not None:
            vz, slope = tasks.soft_limit(v_los[2], cfg.max_vertical_speed_mps)
            v_los[2], dv_los[2] = vz, slope * dv_los[2]
        p_b_f, pdot_b_f = p_b.tolist(), pdot_b.tolist()
        oa = self._avoid.step(p_b_f, pdot_b_f, v_los, dv_los, float(frame.psi), obs, ids, r_f)
        if oa.active:
            v_los[:2], dv_los[:2] = oa.v_xy.tolist(), oa.dv_xy.tolist()
        p_v = np.asarray(self.p_v_ned, dtype=float).tolist()
        v31 = pdot_b_f if v_b31 is pdot_b else v_b31.tolist()
        s3 = tasks.path_acceleration(v_los, dv_los, v31, p_v, p_b_f,
                                     g.lambda_p3, g.lambda_i3)                # (31)
        return pf, oa, v_los, dv_los, p_v, np.full((m, 3), s3)               # (38)

    def _colav_task(self, p, v, mask, aset, v2, v3, m: int):
        """COLAV (23) over the movable (active) columns, stale vehicles being fixed points, and the
        null-space projections of (9): (pairs, v1, N1 v2, N12 v3)."""
        cfg, g = self.config, self.config.gains
        pairs = tasks.find_colav_pairs(p, cfg.d_colav, mask)
        if not pairs.count:             # N1 = I: copies, so no two outputs share memory
            return pairs, np.zeros((m, 3)), v2.copy(), v3.copy()
        col_of = aset.col_of
        v1, J1, J1p = tasks.colav_acceleration(pairs, v, cfg.d_colav, g.lambda_p1,
                                               g.lambda_d1, col_of, m, cfg.pinv_rtol)
        n1_v2 = tasks.null1_apply(J1, J1p, v2)
        # N12: only rows touching an immovable vehicle constrain the barycenter
        mixed = (col_of[pairs.i] < 0) | (col_of[pairs.j] < 0)
        n12_v3 = (tasks.null12_apply(pairs.u[mixed], v3, cfg.pinv_rtol) if mixed.any()
                  else v3.copy())
        return pairs, v1, n1_v2, n12_v3

    def _advance(self, xi_dot: float, xi_ddot: float, p_v, v_los, dv_los, dt: float) -> None:
        """Advance xi and p_v after mu is computed: 2nd-order Taylor with the analytic rates."""
        self._advanced = (self.xi, p_v, xi_dot, xi_ddot, v_los, dv_los, dt)
        self.xi = float(self.xi + xi_dot * dt + 0.5 * xi_ddot * dt * dt)
        self.p_v_ned = np.array([pv + vl * dt + 0.5 * dvl * dt * dt                  # (33)
                                 for pv, vl, dvl in zip(p_v, v_los, dv_los)])

    def _catch_up(self, elapsed_s: float) -> None:
        """Redo the last advance over the time that actually elapsed (no-op when it is the dt used)."""
        if self._advanced is None or elapsed_s == self._advanced[-1]:
            return
        xi, p_v, xi_dot, xi_ddot, v_los, dv_los, _ = self._advanced
        self.xi = xi
        self._advance(xi_dot, xi_ddot, p_v, v_los, dv_los, elapsed_s)

    def _output(self, mu, xi_dot, xi_ddot, p_b, e, ft, pairs, oa, v_los, dv_los, desired,
                v1, v2, v3, n1_v2, n12_v3, mask, r_f) -> NsbOutput:
        m = int(np.count_nonzero(mask))
        return NsbOutput(
            mu_ned=mu, xi=float(self.xi), xi_dot=float(xi_dot), xi_ddot=float(xi_ddot),
            p_v_ned=np.array(self.p_v_ned, dtype=float), barycenter_ned=p_b,
            formation_error=ft.error_norm if ft is not None else 0.0,
            formation_error_task=ft.error_norm_task if ft is not None else 0.0,
            path_error_path=np.array(e, float), path_error=math.sqrt(sum(c * c for c in e)),
            colav_active=pairs.count > 0, formation_active=m >= 2, path_active=m >= 1,
            obstacle_avoidance_active=bool(oa.active) if oa is not None else False,
            colav_pairs=pairs.as_array(),
            oa_obstacle_index=oa.index if oa is not None else -1,
            oa_obstacle_id=oa.obstacle_id if oa is not None else -1,
            oa_side=oa.side if oa is not None else 0,
            oa_alpha=oa.alpha if oa is not None else 0.0,
            oa_in_disc=oa.in_disc if oa is not None else False,
            v_los_ned=np.array(v_los, float), dv_los_ned=np.array(dv_los, float),
            desired_positions_ned=desired, v1_ned=v1, v2_ned=v2, v3_ned=v3,
            n1_v2_ned=n1_v2, n12_v3_ned=n12_v3, active_mask=mask.copy(),
            formation_radius=float(r_f))


def _fleet_rows(aset: _ActiveSet, n: int):
    """Active rows -> the whole fleet's (n,3) array, zero for the inactive vehicles."""
    if aset.all_active:             # every array of the step is fresh: hand it out as it is
        return lambda x: x

    def full(x):
        out = np.zeros((n, 3))
        out[aset.act] = x
        return out
    return full


def _formation_task(pa, va, off_a, frame, xi_dot: float, xi_ddot: float, p_b, pdot_b, gains, m: int):
    """The formation task (28) for m >= 2 active vehicles: (its result, v2, desired offsets sigma_d);
    one vehicle alone has no formation (v2 = 0, its slot as the offset)."""
    if m < 2:
        return None, np.zeros((m, 3)), off_a @ frame.R.T
    ft = tasks.formation_acceleration(pa, va, off_a, frame, xi_dot, xi_ddot,
                                      gains.v2_max, gains.lambda_p2, gains.lambda_d2,
                                      p_b=p_b, pdot_b=pdot_b)
    return ft, ft.v2, ft.sigma_d
