"""3D hand-position input solve (docs/DESIGN.md section 3; paper section III-A, eqs. (16)-(17)). ROS-free.

Hand point L = [h, 0, 0] (body FRD) ahead of the body origin. With R = R_ned_body, zeta_r = [nu_r; omega]::

    x1 = eta + R L                          hand position, NED                       (16a)
    x2 = R (nu_r + omega x L)               hand velocity relative to the water      (16b)
    dx1/dt = x2 + V_c,   dx2/dt = mu                                                 (17a, 17b)

The ground-referenced hand velocity is x2 + V_c = R nu + R (omega x L), nu the ground velocity in body
axes. Differentiating x2 (R' = R S(omega)) and asking dx2/dt = mu gives the body-frame target

    a = R^T mu - omega x (nu_r + omega x L),    P dzeta_r/dt = a,   P = [I3, -S(L)]   (3 x 6)

and with the model dzeta_r/dt = M^-1 (B tau - n(zeta_r, R)) (:class:`auv_model.lauv.LauvModel`) the three
inputs tau = [thrust, pitch moment, yaw moment] come from one constant 3x3 solve

    (P M^-1 B) tau = a + P M^-1 n.

This is exact for a coupled M and for any B (pure moments, or fins that also push sideways), so no model
code is repeated here: n comes from the model. Roll is unactuated and is kept upright by the restoring
moment of the model (the paper's (17d) prints that term with the opposite sign; the model has the physics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Optional

import numpy as np

from auv_model.kinematics import hand_point_and_velocity, omega_cross_hand_matrix
from auv_model.lauv import ACTUATIONS, LauvModel, rotation_matrices

from .observer import HandAccelerationObserver

__all__ = [
    "hand_state",
    "hand_acceleration_ned",
    "hand_projection",
    "hand_solve_matrix",
    "pivot_points",
    "failsafe_tau",
    "SaturationStats",
    "HandCommand",
    "CommandDetails",
    "PreparedState",
    "HandPositionController",
    "HandAccelerationObserver",
]

HAND_LENGTH_MAX_M = 10.0        # a sane upper bound (1 m is what LAUVs use, docs/DESIGN.md section 3)
MAX_CONDITION = 50.0            # of P M^-1 B with inputs scaled by their ranges at 1 m/s


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b for (n, 3) arrays, by components (written into one array: a node calls this
    for one vehicle per message, where building it from columns cost more than the products)."""
    out = np.empty((a.shape[0], 3))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _per_vehicle(mu_ned, n: int) -> np.ndarray:
    """mu as (n, 3): one row per vehicle, or one row for all (broadcast only when it is needed)."""
    mu = np.asarray(mu_ned, dtype=float)
    return mu if mu.shape == (n, 3) else np.broadcast_to(mu, (n, 3))


def _as_inputs(R_ned_body, nu_r_body, omega_body):
    R = np.asarray(R_ned_body, dtype=float).reshape(-1, 3, 3)
    nu = np.atleast_2d(np.asarray(nu_r_body, dtype=float))
    om = np.atleast_2d(np.asarray(omega_body, dtype=float))
    if nu.shape != (R.shape[0], 3) or om.shape != (R.shape[0], 3):
        raise ValueError(f"shapes: R {R.shape}, nu_r {nu.shape}, omega {om.shape}; expected (n,3,3), (n,3), (n,3)")
    return R, nu, om


def hand_state(R_ned_body, eta_ned, nu_r_body, omega_body, h: float):
    """(x1_ned, x2_ned), each (n, 3): hand position and water-relative hand velocity, eq. (16)
    (auv_model.kinematics, the one implementation the supervisor uses too)."""
    R, nu, om = _as_inputs(R_ned_body, nu_r_body, omega_body)
    return hand_point_and_velocity(R, np.atleast_2d(np.asarray(eta_ned, dtype=float)), nu, om, h)


def hand_acceleration_ned(R_ned_body, nu_r_body, omega_body, nu_r_dot_body, omega_dot_body, h: float):
    """dx2/dt (n, 3) = R (omega x (nu_r + omega x L) + dnu_r/dt + domega/dt x L), for monitoring."""
    R, nu, om = _as_inputs(R_ned_body, nu_r_body, omega_body)
    lever = omega_cross_hand_matrix(h)                 # omega @ lever = omega x L
    s = nu + om @ lever
    body = _cross(om, s) + np.atleast_2d(nu_r_dot_body) + np.atleast_2d(omega_dot_body) @ lever
    return np.einsum("nij,nj->ni", R, body)


def hand_projection(h: float) -> np.ndarray:
    """P = [I3, -S(L)] (3, 6), L = [h, 0, 0], so that P dzeta/dt = dnu/dt + domega/dt x L."""
    P = np.zeros((3, 6))
    P[:, :3] = np.eye(3)
    P[1, 5] = h           # -S(L) = [[0, 0, 0], [0, 0, h], [0, -h, 0]]
    P[2, 4] = -h
    return P


def hand_solve_matrix(model: LauvModel, h: float, actuation: str = "moments") -> np.ndarray:
    """P M^-1 B (3, 3), P = [I3, -S(L)], L = [h, 0, 0]."""
    return hand_projection(h) @ model.M_inv @ model.input_matrix(actuation)


def pivot_points(model: LauvModel, actuation: str = "fins") -> np.ndarray:
    """Hand lengths h > 0 (m) where P M^-1 B is singular (det is a quadratic in h). Empty for pure moments."""
    hs = np.array([0.0, 1.0, 2.0])
    dets = [np.linalg.det(hand_solve_matrix(model, h, actuation)) for h in hs]
    coeffs = np.polyfit(hs, dets, 2)
    roots = np.roots(coeffs) if np.any(np.abs(coeffs) > 1e-300) else np.array([])
    roots = roots[np.abs(roots.imag) < 1e-9].real
    return np.sort(roots[roots > 0])


def failsafe_tau(thrust_n: float = 0.0, n: Optional[int] = None) -> np.ndarray:
    """Failsafe input [thrust_n, 0, 0] (fins neutral): shape (3,), or (n, 3) when n is given."""
    thrust_n = float(thrust_n)
    if not math.isfinite(thrust_n) or thrust_n < 0.0:
        raise ValueError(f"failsafe thrust must be finite and >= 0, got {thrust_n}")
    tau = np.array([thrust_n, 0.0, 0.0])
    return tau if n is None else np.tile(tau, (n, 1))


@dataclass
class SaturationStats:
    """Counts over vehicle-updates: how often each input channel [thrust, pitch, yaw] was clipped."""

    updates: int = 0
    saturated_updates: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=int))
    any_saturated_updates: int = 0
    max_excess: np.ndarray = field(default_factory=lambda: np.zeros(3))    # max |raw - clipped| (N, N m)

    def add(self, tau_raw: np.ndarray, tau: np.ndarray, saturated: np.ndarray) -> None:
        self.updates += tau.shape[0]
        if not saturated.any():         # nothing clipped: tau is tau_raw, nothing else to count
            return
        self.saturated_updates += saturated.sum(axis=0)
        self.any_saturated_updates += int(np.count_nonzero(saturated.any(axis=1)))
        self.max_excess = np.maximum(self.max_excess, np.abs(tau_raw - tau).max(axis=0))

    def fraction(self) -> np.ndarray:
        """Fraction of vehicle-updates with each channel saturated (3,)."""
        return self.saturated_updates / max(self.updates, 1)

    def reset(self) -> None:
        self.__init__()


class HandCommand(NamedTuple):
    """What :meth:`HandPositionController.command` returns (unpacks as ``tau, saturated = ...``)."""

    tau_body: np.ndarray          # (n, 3) clipped [thrust_N, pitch_moment_Nm, yaw_moment_Nm]
    saturated: np.ndarray         # (n, 3) bool, the raw value was outside its range


class CommandDetails(NamedTuple):
    """The rest of the last update, kept in :attr:`HandPositionController.last`."""

    tau_raw_body: np.ndarray      # (n, 3) before clipping
    mu_solved_ned: np.ndarray     # (n, 3) the hand acceleration the solve aimed for (mu - d_hat)
    d_hat_ned: Optional[np.ndarray]  # (n, 3) observer estimate, None without observer


class PreparedState(NamedTuple):
    """The part of the solve that does not depend on mu, for n states (:meth:`HandPositionController.prepare`).

    A node computes it as soon as a state is in, so that when mu arrives only a 3x3 product is left."""

    R_ned_body: np.ndarray        # (n, 3, 3)
    nu_r_body: np.ndarray         # (n, 3)
    omega_body: np.ndarray        # (n, 3)
    coriolis_hand_body: np.ndarray  # (n, 3) omega x (nu_r + omega x L)
    model_term_body: np.ndarray   # (n, 3) P M^-1 n(zeta_r, R)
    x2_ned: np.ndarray            # (n, 3) hand velocity relative to the water, eq. (16b)


class HandPositionController:
    """Hand-position input solve for n vehicles sharing one model (see module docstring).

    ``compute`` is the raw exact solve; ``command`` adds the observer (if any), clipping and statistics:
    it returns ``HandCommand(tau_body, saturated)``, keeps the raw tau, the solved mu and d_hat of the last
    update in ``self.last`` and the running saturation counts in ``self.stats``.
    """

    def __init__(self, model: LauvModel, h: float = 1.0, actuation: str = "moments",
                 observer: Optional[HandAccelerationObserver] = None, max_condition: float = MAX_CONDITION,
                 h_max_m: float = HAND_LENGTH_MAX_M):
        if actuation not in ACTUATIONS:
            raise ValueError(f"actuation must be one of {ACTUATIONS}, got {actuation!r}")
        if isinstance(h, bool) or not isinstance(h, (int, float, np.floating, np.integer)):
            raise ValueError(f"hand_length_m must be a number, got {h!r}")
        h = float(h)
        if not math.isfinite(h) or h <= 0.0:
            raise ValueError(f"hand_length_m must be finite and > 0, got {h}")
        if h > h_max_m:
            raise ValueError(f"hand_length_m={h:g} is above the sane maximum {h_max_m:g} m")
        self.model = model
        self.h = h
        self.actuation = actuation
        self.observer = observer

        p = model.params
        a = hand_solve_matrix(model, h, actuation)
        # unit-free conditioning: scale the inputs by their ranges at 1 m/s (thrust max, fin moment max)
        scale = np.concatenate([[p.thrust_max_n], model.fin_moment_limits(1.0)[0]])
        cond = float(np.linalg.cond(a * scale[None, :]))
        if not math.isfinite(cond) or cond > max_condition:
            piv = pivot_points(model, actuation)
            near = f" (pivot point at h = {', '.join(f'{x:.3f}' for x in piv)} m)" if piv.size else ""
            raise ValueError(
                f"hand_length_m={h:g} makes P M^-1 B singular (condition number {cond:.3g} > {max_condition:g}, "
                f"inputs scaled by their ranges at 1 m/s): the fins' side force cancels the turning moment "
                f"at the pivot point{near}; use h well above 0.15 m (1 m is typical)")
        self.condition_number = cond
        self.A = a                                   # P M^-1 B (constant: M and B are constant)
        self.A_inv = np.linalg.inv(a)
        self.P = P = hand_projection(h)
        self._P_Minv_T = (P @ model.M_inv).T.copy()  # (6, 3): n @ this = (P M^-1 n)^T
        self._A_inv_T = self.A_inv.T.copy()
        self._omega_cross_hand = omega_cross_hand_matrix(h)
        self.stats = SaturationStats()
        self.last: Optional[CommandDetails] = None

    # -- the exact solve ---------------------------------------------------------------------------
    def prepare(self, R_ned_body, nu_r_body, omega_body) -> PreparedState:
        """Everything of the solve that depends on the state only (see :meth:`solve`)."""
        R, nu, om = _as_inputs(R_ned_body, nu_r_body, omega_body)
        s = nu + om @ self._omega_cross_hand                         # nu_r + omega x L
        n_vec = self.model.coriolis_damping_restoring(R, nu, om)     # n(zeta_r, R), (n, 6)
        return PreparedState(R, nu, om, _cross(om, s), n_vec @ self._P_Minv_T, np.einsum("nij,nj->ni", R, s))

    def solve(self, prepared: PreparedState, mu_ned) -> np.ndarray:
        """Raw (unclipped) tau (n, 3) with dx2/dt = mu_ned exactly: (P M^-1 B) tau = a + P M^-1 n."""
        mu = _per_vehicle(mu_ned, prepared.R_ned_body.shape[0])
        a = np.einsum("nji,nj->ni", prepared.R_ned_body, mu) - prepared.coriolis_hand_body   # R^T mu - omega x s
        return (a + prepared.model_term_body) @ self._A_inv_T

    def compute(self, R_ned_body, nu_r_body, omega_body, mu_ned) -> np.ndarray:
        """:meth:`solve` of :meth:`prepare`, in one call."""
        return self.solve(self.prepare(R_ned_body, nu_r_body, omega_body), mu_ned)

    def hand_state(self, R_ned_body, eta_ned, nu_r_body, omega_body):
        return hand_state(R_ned_body, eta_ned, nu_r_body, omega_body, self.h)

    # -- what a node sends -------------------------------------------------------------------------
    def command(self, R_ned_body, nu_r_body, omega_body, mu_ned, t_s: Optional[float] = None) -> HandCommand:
        """Clipped tau and saturation flags; with an observer, solves for mu - d_hat (needs the time t_s)."""
        return self.command_prepared(self.prepare(R_ned_body, nu_r_body, omega_body), mu_ned, t_s)

    def command_prepared(self, prepared: PreparedState, mu_ned, t_s: Optional[float] = None) -> HandCommand:
        """:meth:`command` for a state already :meth:`prepare`d."""
        mu = _per_vehicle(mu_ned, prepared.R_ned_body.shape[0])
        d_hat = None
        if self.observer is not None:
            if t_s is None:
                raise ValueError("command(): the disturbance observer needs the time t_s (s)")
            d_hat = self.observer.update(t_s, prepared.x2_ned)
            mu = mu - d_hat
        tau_raw = self.solve(prepared, mu)
        tau, sat = self.model.clip_inputs(tau_raw, prepared.nu_r_body[:, 0])
        if self.observer is not None:
            self.observer.record(mu, sat.any(axis=1))
        self.stats.add(tau_raw, tau, sat)
        self.last = CommandDetails(tau_raw, np.array(mu), d_hat)
        return HandCommand(tau, sat)

    def failsafe(self, thrust_n: float = 0.0, n: Optional[int] = None) -> np.ndarray:
        return failsafe_tau(thrust_n, n)


def prepare_from_odometry(controller: 'HandPositionController', eta_ned, q_ned_body, nu_body, omega_body,
                          nu_r_body):
    """What the controller node does when a vehicle's full state (odometry + water velocity) is in:
    the mu-independent part of the solve, and the hand position and ground velocity x1, dx1/dt (16)
    it reports. Arrays are (n, .); x2 comes with the solve (water-relative nu_r)."""
    R = rotation_matrices(q_ned_body)           # needs no unit q: it divides by |q|^2
    x1, x1_dot = hand_state(R, eta_ned, nu_body, omega_body, controller.h)
    return controller.prepare(R, nu_r_body, omega_body), x1, x1_dot
