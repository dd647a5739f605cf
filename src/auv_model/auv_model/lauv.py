"""Vectorized 6-DOF LAUV model: the one model shared by the simulator and the hand-position controller.

Frames and units (docs/DESIGN.md sections 1.3 and 2, Fossen 2011): world ``world_ned`` (NED), body FRD at the body
origin, SI units, angles in rad. Per vehicle the state is

* ``eta_ned``     (n, 3)  position of the body origin in NED,
* ``q_ned_body``  (n, 4)  unit quaternion [w, x, y, z] rotating body vectors into NED (R_ned_body),
* ``nu_r_body``   (n, 3)  linear velocity relative to the water, body axes,
* ``omega_body``  (n, 3)  angular rate of the body w.r.t. NED, body axes,

and the dynamics under a constant irrotational current ``V_c`` (NED) are (docs/DESIGN.md section 2.1)::

    d eta/dt  = R nu_r + V_c
    d q/dt    = 0.5 q (x) [0, omega]                                   (R' = R S(omega))
    M d zeta_r/dt + C_RB(omega) zeta_r + C_A(zeta_r) zeta_r + D(zeta_r) zeta_r + g(R) = B tau

with ``zeta_r = [nu_r; omega]`` and ``tau = [thrust_N, pitch_moment_Nm, yaw_moment_Nm]``.
C_RB is in its linear-velocity-independent form (Fossen 2011, Property 8.1), which makes the
relative-velocity model exact for a constant irrotational current.

Everything is vectorized over the fleet: arrays are (n, ...), there are no Python loops over vehicles.
Speed: every term of n(zeta) other than the |.| damping and g(R) is a constant linear or quadratic form in
zeta, so n(zeta) is evaluated as ONE matrix product of the feature row
``[zeta, zeta*|zeta|, zeta (x) zeta, R^T e3]`` with a constant (51, 6) matrix that is built once, readably,
from Fossen's matrices (``_coriolis_rb_matrix``, ``_coriolis_added_matrix``, ``damping_matrices``...).
Likewise R(q) and q (x) [0, omega] are constant quadratic / bilinear forms. The integrator goes one step
further (see ``LauvModel._build_flow``): the whole packed derivative is a constant matrix times the distinct
monomials of [q, zeta, |zeta|, tau, V_c], and each RK4 stage (state update included) is one gather, two
products and one matrix product on a state-major work buffer, because at small fleets numpy's per-call
overhead, not arithmetic, is the cost.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

from .params import LauvParams, added_mass_matrix, mass_matrix, rigid_body_mass_matrix
from .so3 import skew

__all__ = [
    "ACTUATIONS",
    "FleetState",
    "StateDerivative",
    "LauvModel",
    "normalize",
    "quat_multiply",
    "rotation_matrices",
    "quat_from_euler",
    "euler_from_quat",
    "skew",
]

#: "moments": tau enters as pure surge force / pitch moment / yaw moment, B = [e1 e5 e6].
#: "fins": the fins make their moment together with a side force in a fixed ratio (docs/DESIGN.md section 2.3).
ACTUATIONS = ("moments", "fins")


# ---------------------------------------------------------------------------------------------------
# quaternion helpers, q = [w, x, y, z] body -> ned
# ---------------------------------------------------------------------------------------------------

def normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) q / |q|, shape preserved ((4,) or (n, 4))."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p (x) q for (n, 4) arrays: [pw qw - pv.qv, pw qv + qw pv + pv x qv]."""
    p = np.atleast_2d(p)
    q = np.atleast_2d(q)
    pw, px, py, pz = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
    qw, qx, qy, qz = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + qw * px + py * qz - pz * qy,
                     pw * qy + qw * py + pz * qx - px * qz,
                     pw * qz + qw * pz + px * qy - py * qx], axis=1)


def _rotation_tensor() -> np.ndarray:
    """G (16, 9): R_ned_body.flat = (q (x) q).flat @ G / |q|^2 (homogeneous form of R(q), Fossen 2011 sec. 2.2.2)."""
    w, x, y, z = range(4)
    # entries of R(q) |q|^2 as sums of coefficient * q_a * q_b
    table = {
        (0, 0): [(1, w, w), (1, x, x), (-1, y, y), (-1, z, z)],
        (0, 1): [(2, x, y), (-2, w, z)],
        (0, 2): [(2, x, z), (2, w, y)],
        (1, 0): [(2, x, y), (2, w, z)],
        (1, 1): [(1, w, w), (-1, x, x), (1, y, y), (-1, z, z)],
        (1, 2): [(2, y, z), (-2, w, x)],
        (2, 0): [(2, x, z), (-2, w, y)],
        (2, 1): [(2, y, z), (2, w, x)],
        (2, 2): [(1, w, w), (-1, x, x), (-1, y, y), (1, z, z)],
    }
    g = np.zeros((4, 4, 3, 3))
    for (i, j), terms in table.items():
        for c, a, b in terms:
            g[a, b, i, j] += c
    return g.reshape(16, 9)


def _quat_rate_tensor() -> np.ndarray:
    """E (12, 4): d q/dt = (q (x) omega).flat @ E, i.e. 0.5 q (x) [0, omega] (Fossen 2011 sec. 2.2.2)."""
    w, x, y, z = range(4)
    p, q, r = range(3)
    table = {
        0: [(-1, x, p), (-1, y, q), (-1, z, r)],   # dw = -0.5 qv . omega
        1: [(1, w, p), (1, y, r), (-1, z, q)],     # dqv = 0.5 (w omega + qv x omega)
        2: [(1, w, q), (1, z, p), (-1, x, r)],
        3: [(1, w, r), (1, x, q), (-1, y, p)],
    }
    e = np.zeros((4, 3, 4))
    for i, terms in table.items():
        for c, a, b in terms:
            e[a, b, i] += 0.5 * c
    return e.reshape(12, 4)


_G_ROT = _rotation_tensor()
_E_QDOT = _quat_rate_tensor()
# G with |q|^2 (the trace of q q^T) as a tenth column: one product gives R |q|^2 and |q|^2.
_G_ROT_NORM = np.hstack([_G_ROT, np.eye(4).reshape(16, 1)])


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """R_ned_body (n, 3, 3) from quaternions (n, 4) (or (4,) -> (1, 3, 3)). Orthogonal for any q != 0
    (to rounding): q need not be normalized."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[None, :]
    n = q.shape[0]
    scaled = (q[:, :, None] * q[:, None, :]).reshape(n, 16) @ _G_ROT_NORM     # [R |q|^2, |q|^2]
    return (scaled[:, :9] / scaled[:, 9:]).reshape(n, 3, 3)


def quat_from_euler(roll, pitch, yaw) -> np.ndarray:
    """Unit quaternions (n, 4) for ZYX Euler angles: R = Rz(yaw) Ry(pitch) Rx(roll). Scalars give n = 1."""
    roll, pitch, yaw = (np.atleast_1d(np.asarray(a, dtype=float)) for a in np.broadcast_arrays(roll, pitch, yaw))
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.stack([cr * cp * cy + sr * sp * sy,
                     sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy], axis=1)


def euler_from_quat(q: np.ndarray):
    """(roll, pitch, yaw), each (n,), ZYX convention, from quaternions (n, 4)."""
    r = rotation_matrices(q)
    roll = np.arctan2(r[:, 2, 1], r[:, 2, 2])
    pitch = -np.arcsin(np.clip(r[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[:, 1, 0], r[:, 0, 0])
    return roll, pitch, yaw


# ---------------------------------------------------------------------------------------------------
# state containers
# ---------------------------------------------------------------------------------------------------

def _rows(a, n: Optional[int], width: int, name: str) -> np.ndarray:
    a = np.array(a, dtype=float)  # copy
    if a.ndim == 1:
        a = np.tile(a, (1 if n is None else n, 1))
    if a.ndim != 2 or a.shape[1] != width or (n is not None and a.shape[0] != n):
        raise ValueError(f"{name} must have shape (n, {width}), got {a.shape}")
    return a


@dataclass
class FleetState:
    """State of n vehicles. ``nu_r_body`` is relative to the water; ``q_ned_body`` is [w, x, y, z]."""

    eta_ned: np.ndarray
    q_ned_body: np.ndarray
    nu_r_body: np.ndarray
    omega_body: np.ndarray

    def __post_init__(self):
        self.eta_ned = _rows(self.eta_ned, None, 3, "eta_ned")
        n = self.eta_ned.shape[0]
        self.q_ned_body = _rows(self.q_ned_body, n, 4, "q_ned_body")
        self.nu_r_body = _rows(self.nu_r_body, n, 3, "nu_r_body")
        self.omega_body = _rows(self.omega_body, n, 3, "omega_body")

    @property
    def n(self) -> int:
        return self.eta_ned.shape[0]

    def copy(self) -> "FleetState":
        return FleetState(self.eta_ned, self.q_ned_body, self.nu_r_body, self.omega_body)  # __post_init__ copies

    def R_ned_body(self) -> np.ndarray:
        return rotation_matrices(self.q_ned_body)

    def zeta_r_body(self) -> np.ndarray:
        """[nu_r, omega] (n, 6)."""
        return np.hstack([self.nu_r_body, self.omega_body])

    def to_array(self) -> np.ndarray:
        """Packed (n, 13): [eta_ned(3), q_ned_body(4), nu_r_body(3), omega_body(3)]."""
        return np.hstack([self.eta_ned, self.q_ned_body, self.nu_r_body, self.omega_body])

    @classmethod
    def from_array(cls, x: np.ndarray) -> "FleetState":
        x = np.atleast_2d(x)
        return cls(x[:, 0:3], x[:, 3:7], x[:, 7:10], x[:, 10:13])

    @classmethod
    def from_euler(cls, eta_ned, roll=0.0, pitch=0.0, yaw=0.0, nu_r_body=(0.0, 0.0, 0.0),
                   omega_body=(0.0, 0.0, 0.0)) -> "FleetState":
        """Build a state from ZYX Euler angles (rad); 1-D arguments are shared by every vehicle."""
        eta = np.atleast_2d(np.asarray(eta_ned, dtype=float))
        q = quat_from_euler(roll, pitch, yaw)
        if q.shape[0] == 1 and eta.shape[0] > 1:
            q = np.tile(q, (eta.shape[0], 1))
        if eta.shape[0] == 1 and q.shape[0] > 1:
            eta = np.tile(eta, (q.shape[0], 1))
        return cls(eta, q, nu_r_body, omega_body)


class StateDerivative(NamedTuple):
    """Time derivative of a :class:`FleetState` (same shapes)."""

    eta_dot_ned: np.ndarray
    q_dot: np.ndarray
    nu_r_dot_body: np.ndarray
    omega_dot_body: np.ndarray


# ---------------------------------------------------------------------------------------------------
# integrator work buffer: state-major, one row per base quantity, one column per vehicle
# ---------------------------------------------------------------------------------------------------

class _StateRows(NamedTuple):
    """Where the quaternion and zeta_r = [nu_r, omega] rows of a state live in the work buffer."""

    q: slice
    zeta: slice


_ROW_ONE = 0                      # constant 1 (second factor of the linear monomials)
_ROWS_Y = slice(1, 11)            # RK4 stage state [q(4), nu_r(3), omega(3)] (the flow does not use eta)
_ROWS_ACC = slice(11, 24)         # running RK4 increment, packed order
_ROWS_X0 = slice(24, 37)          # state at the start of the step, packed [eta(3), q(4), nu_r(3), omega(3)]
_ROWS_ABS = slice(37, 43)         # |zeta_r| of the state being differentiated
_ROWS_TAU = slice(43, 46)         # [thrust, pitch moment, yaw moment], held over the call
_ROWS_VC = slice(46, 49)          # current V_c (NED)
_NB = 49
_ROWS_Y_STATE = _StateRows(q=slice(_ROWS_Y.start, _ROWS_Y.start + 4), zeta=slice(_ROWS_Y.start + 4, _ROWS_Y.stop))
_ROWS_X0_STATE = _StateRows(q=slice(_ROWS_X0.start + 3, _ROWS_X0.start + 7),
                            zeta=slice(_ROWS_X0.start + 7, _ROWS_X0.stop))

#: base quantities the flow's monomials are made of (this order also makes monomials canonical)
_SYMBOLS = (("one",) + tuple(f"q{a}" for a in range(4)) + tuple(f"z{j}" for j in range(6))
            + tuple(f"a{j}" for j in range(6)) + tuple(f"tau{j}" for j in range(3))
            + tuple(f"vc{j}" for j in range(3)) + tuple(f"x0_{i}" for i in range(13))
            + tuple(f"acc_{i}" for i in range(13)))


def _work_rows(state_rows: _StateRows) -> dict:
    """symbol -> work-buffer row, with q and zeta read from ``state_rows``."""
    rows = {"one": _ROW_ONE}
    for name, start, count in (("q", state_rows.q.start, 4), ("z", state_rows.zeta.start, 6),
                               ("a", _ROWS_ABS.start, 6), ("tau", _ROWS_TAU.start, 3),
                               ("vc", _ROWS_VC.start, 3), ("x0_", _ROWS_X0.start, 13),
                               ("acc_", _ROWS_ACC.start, 13)):
        rows.update({f"{name}{i}": start + i for i in range(count)})
    assert set(rows) == set(_SYMBOLS)
    return rows


class _Flow(NamedTuple):
    """d x/dt = k_map @ f, f[c] = product of the factors of monomials[c], gathered from the work buffer
    by ``idx_*`` (first factors, second factors (1 for linear monomials), third factors of the cubic tail)."""

    monomials: tuple
    k_map: np.ndarray       # (13, NF)
    idx_x0: np.ndarray      # gather indices with the state in the x0 rows
    idx_y: np.ndarray       # ... in the stage-state rows
    n_cubic: int            # the last n_cubic monomials have three factors


if hasattr(np, "vecdot"):                      # numpy >= 2.0: one call
    def _sum_squares(a: np.ndarray) -> np.ndarray:
        return np.vecdot(a, a, axis=0)
else:  # pragma: no cover
    def _sum_squares(a: np.ndarray) -> np.ndarray:
        return np.einsum("in,in->n", a, a)


# ---------------------------------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------------------------------

def _coriolis_rb_matrix(p: LauvParams, zeta) -> np.ndarray:
    """C_RB(omega), linear-velocity-independent form (Fossen 2011 sec. 3.3, Property 8.1)::

        C_RB = [[ m S(omega),        -m S(omega) S(r_g) ],
                [ m S(r_g) S(omega),  -S(I_o omega)     ]]
    """
    omega = np.asarray(zeta[3:], dtype=float)
    r_g = np.array([0.0, 0.0, p.z_g_m])
    i_o = np.diag([p.ixx_kgm2, p.iyy_kgm2, p.izz_kgm2])
    c = np.zeros((6, 6))
    c[:3, :3] = p.mass_kg * skew(omega)
    c[:3, 3:] = -p.mass_kg * skew(omega) @ skew(r_g)
    c[3:, :3] = p.mass_kg * skew(r_g) @ skew(omega)
    c[3:, 3:] = -skew(i_o @ omega)
    return c


def _coriolis_added_matrix(m_a: np.ndarray, zeta) -> np.ndarray:
    """C_A(zeta_r) for a symmetric added-mass matrix M_A (Fossen 2011 sec. 6.3)::

        C_A = [[ 0,            -S(A11 nu + A12 omega) ],
               [ -S(A11 nu + A12 omega), -S(A21 nu + A22 omega) ]]
    """
    a = m_a @ np.asarray(zeta, dtype=float)
    c = np.zeros((6, 6))
    c[:3, 3:] = -skew(a[:3])
    c[3:, :3] = -skew(a[:3])
    c[3:, 3:] = -skew(a[3:])
    return c


def damping_matrices(p: LauvParams):
    """(D_lin, D_quad, L_lift), each (6, 6), with the hydrodynamic force (SNAME, docs/DESIGN.md section 2.1)::

        tau_hyd = -D_lin zeta - D_quad (zeta * |zeta|) + u * L_lift zeta

    i.e. D_lin = -[X_u, Y_v, Y_r, ...], D_quad = -[X_uu, Y_vv, Y_rr, ...] and L_lift = [Y_uv, Y_ur, ...].
    Index order zeta = [u, v, w, p, q, r].
    """
    u, v, w, pp, q, r = range(6)

    def pattern(d_u, d_v, d_w, d_p, d_q, d_r, y_r, z_q, m_w, n_v):
        a = np.zeros((6, 6))
        a[u, u], a[v, v], a[w, w], a[pp, pp], a[q, q], a[r, r] = d_u, d_v, d_w, d_p, d_q, d_r
        a[v, r], a[w, q], a[q, w], a[r, v] = y_r, z_q, m_w, n_v
        return a

    d_lin = -pattern(p.X_u, p.Y_v, p.Z_w, p.K_p, p.M_q, p.N_r, p.Y_r, p.Z_q, p.M_w, p.N_v)
    d_quad = -pattern(p.X_uu, p.Y_vv, p.Z_ww, p.K_pp, p.M_qq, p.N_rr, p.Y_rr, p.Z_qq, p.M_ww, p.N_vv)
    lift = np.zeros((6, 6))
    lift[v, v], lift[v, r] = p.Y_uv, p.Y_ur      # Y = Y_uv u v + Y_ur u r
    lift[w, w], lift[w, q] = p.Z_uw, p.Z_uq      # Z = Z_uw u w + Z_uq u q
    lift[q, w], lift[q, q] = p.M_uw, p.M_uq      # M = M_uw u w + M_uq u q
    lift[r, v], lift[r, r] = p.N_uv, p.N_ur      # N = N_uv u v + N_ur u r
    return d_lin, d_quad, lift


class LauvModel:
    """6-DOF LAUV dynamics for a fleet (see module docstring). Parameters are fixed at construction."""

    def __init__(self, params: LauvParams):
        self.params = p = params
        self.M = mass_matrix(p)                      # M = M_RB + M_A (6x6)
        self.M_RB = rigid_body_mass_matrix(p)
        self.M_A = added_mass_matrix(p)
        self.M_inv = np.linalg.inv(self.M)
        self.D_lin, self.D_quad, self.L_lift = damping_matrices(p)

        # quadratic form: C_RB(zeta) zeta + C_A(zeta) zeta - u L_lift zeta = sum_jk Q[i, j, k] zeta_j zeta_k
        # (C is linear in zeta, so C(zeta) = sum_k zeta_k C(e_k) and Q[:, :, k] = C(e_k)).
        eye6 = np.eye(6)
        q_tensor = np.stack([_coriolis_rb_matrix(p, e) + _coriolis_added_matrix(self.M_A, e) for e in eye6],
                            axis=2)
        q_tensor[:, :, 0] -= self.L_lift            # lift: -u L zeta, u = zeta_0
        self._Q = q_tensor

        # restoring (docs/DESIGN.md section 2.1, Fossen 2011 sec. 4.1), generalized force on the LEFT side:
        #   g(R) = -[ (W - B) b ; (W r_g - B r_b) x b ],   b = R^T e3 (down, in body axes)
        # with r_g = [0,0,z_g], r_b = [0,0,z_b]: (c e3) x b = c [-b_y, b_x, 0], c = W z_g - B z_b.
        # For W = B: g = [0; -W z_gb (e3 x R^T e3)].
        c = p.weight_n * p.z_g_m - p.buoyancy_n * p.z_b_m
        g_r = np.zeros((3, 6))
        g_r[:, :3] = -(p.weight_n - p.buoyancy_n) * np.eye(3)
        g_r[1, 3] = c            # K:  c * b_y
        g_r[0, 4] = -c           # M: -c * b_x
        self._G_restoring = g_r

        # one (51, 6) map: n(zeta, R) = [zeta, zeta|zeta|, zeta(x)zeta, b] @ N_MAP
        self._N_MAP = np.vstack([self.D_lin.T, self.D_quad.T, q_tensor.transpose(1, 2, 0).reshape(36, 6), g_r])
        self._N_MAP_MINV = self._N_MAP @ self.M_inv.T  # fold M^-1 in for the integrator

        # input matrices B (6x3), tau = [thrust, pitch moment, yaw moment]
        self._B = {}
        for act in ACTUATIONS:
            b = np.zeros((6, 3))
            b[0, 0] = 1.0          # surge force
            b[4, 1] = 1.0          # pitch moment
            b[5, 2] = 1.0          # yaw moment
            if act == "fins":      # side forces in the fins' fixed force/moment ratio (docs/DESIGN.md section 2.3)
                b[2, 1] = p.Z_ds / p.M_ds
                b[1, 2] = p.Y_dr / p.N_dr
            b.setflags(write=False)
            self._B[act] = b
        self._MINV_B_T = {act: (self.M_inv @ b).T.copy() for act, b in self._B.items()}

        self._flows = {act: self._build_flow(act) for act in ACTUATIONS}   # d x/dt = K f (integrator)
        self._rk4_cache = {}
        self._fin_gain = np.array([abs(p.M_ds), abs(p.N_dr)]) * p.fin_max_rad   # |M|, |N| max at u = 1 m/s

    # -- input side ------------------------------------------------------------------------------
    def input_matrix(self, actuation: str = "moments") -> np.ndarray:
        """B (6, 3) for tau = [thrust_N, pitch_moment_Nm, yaw_moment_Nm] (read-only array)."""
        try:
            return self._B[actuation]
        except KeyError:
            raise ValueError(f"actuation must be one of {ACTUATIONS}, got {actuation!r}") from None

    def fin_moment_limits(self, u_r) -> np.ndarray:
        """(n, 2) largest |M| and |N| (N m) the fins can make at surge speed u_r (m/s): |M_ds| u^2 delta_max."""
        u_r = np.asarray(u_r, dtype=float).reshape(-1, 1)
        return (u_r * u_r) * self._fin_gain

    def fin_angles_from_moments(self, u_r, pitch_moment_nm, yaw_moment_nm, u_min: float = 0.1) -> np.ndarray:
        """(n, 2) [delta_s, delta_r] (rad) giving the moments: M = M_ds u^2 delta_s, N = N_dr u^2 delta_r.

        u is floored at ``u_min`` (mapping needs u_r bounded away from 0), angles clipped to fin_max_rad.
        """
        u = np.maximum(np.atleast_1d(np.asarray(u_r, dtype=float)), u_min)
        u2 = u * u
        p = self.params
        d_s = np.asarray(pitch_moment_nm, dtype=float) / (p.M_ds * u2)
        d_r = np.asarray(yaw_moment_nm, dtype=float) / (p.N_dr * u2)
        return np.clip(np.stack([d_s, d_r], axis=-1), -p.fin_max_rad, p.fin_max_rad)

    def clip_inputs(self, tau, u_r):
        """Clip tau (n, 3): thrust to [0, thrust_max], moments to the fin limits at u_r.

        Returns (tau_clipped (n, 3), saturated (n, 3) bool: the raw value was outside its range).
        """
        tau = np.atleast_2d(np.asarray(tau, dtype=float))
        upper = np.empty(tau.shape)            # [thrust_max, fin limits]; lower [0, -fin limits]
        upper[:, 0] = self.params.thrust_max_n
        upper[:, 1:] = self.fin_moment_limits(u_r)
        lower = -upper
        lower[:, 0] = 0.0
        clipped = np.minimum(np.maximum(tau, lower), upper)
        return clipped, clipped != tau

    # -- forces ------------------------------------------------------------------------------------
    def restoring_body(self, R_ned_body) -> np.ndarray:
        """g(R) (n, 6), the restoring generalized force as it appears on the left side."""
        R_ned_body = np.asarray(R_ned_body, dtype=float).reshape(-1, 3, 3)
        return R_ned_body[:, 2, :] @ self._G_restoring      # R^T e3 is the third row of R

    def _features(self, R_ned_body, nu_r_body, omega_body) -> np.ndarray:
        """[zeta, zeta |zeta|, zeta (x) zeta, R^T e3] (n, 51), the terms _N_MAP weighs."""
        zeta = np.concatenate((np.atleast_2d(nu_r_body), np.atleast_2d(omega_body)), axis=1)
        n = zeta.shape[0]
        zz = (zeta[:, :, None] * zeta[:, None, :]).reshape(n, 36)
        b = np.asarray(R_ned_body, dtype=float).reshape(-1, 3, 3)[:, 2, :]
        return np.concatenate((zeta, zeta * np.abs(zeta), zz, b), axis=1)

    def coriolis_damping_restoring(self, R_ned_body, nu_r_body, omega_body) -> np.ndarray:
        """n(zeta_r, R) = C_RB(zeta_r) zeta_r + C_A(zeta_r) zeta_r + D(zeta_r) zeta_r - lift + g(R), (n, 6).

        D(zeta) zeta = D_lin zeta + D_quad (zeta |zeta|); lift = u L_lift zeta (a hydrodynamic force, so it
        enters n with a minus sign since n is on the left side).
        """
        return self._features(R_ned_body, nu_r_body, omega_body) @ self._N_MAP

    def zeta_dot(self, R_ned_body, nu_r_body, omega_body, tau_body, actuation: str = "moments") -> np.ndarray:
        """d zeta_r/dt = M^-1 (B tau - n) (n, 6)."""
        self.input_matrix(actuation)
        tau = np.atleast_2d(np.asarray(tau_body, dtype=float))
        return tau @ self._MINV_B_T[actuation] - self._features(R_ned_body, nu_r_body, omega_body) @ self._N_MAP_MINV

    # -- kinematics + integration -------------------------------------------------------------------
    # The packed derivative of x = [eta_ned(3), q(4), nu_r(3), omega(3)] per vehicle is, term by term,
    #   d eta/dt  = R(q) nu_r + V_c                       (R(q) quadratic in q: _G_ROT)
    #   d q/dt    = 0.5 q (x) [0, omega]                  (bilinear in q, omega: _E_QDOT)
    #   d zeta/dt = M^-1 B tau - M^-1 n(zeta, R(q))       (n: _N_MAP, with b = R^T e3 quadratic in q)
    # so d x/dt is a constant linear combination of monomials in the base quantities
    #   q_a, zeta_j, |zeta_j|, tau_j, V_c,i        (e.g. q_a q_b nu_j, q_a omega_l, zeta_j |zeta_j|, zeta_j zeta_k)
    # _build_flow collects the coefficient of every distinct monomial from the readable pieces above into
    # K (13, NF):  d x/dt = K f,  f = the monomials' values (NF, n).
    # In the integrator R(q) is used in its homogeneous form |q|^2 R without the division: the flow
    # keeps |q| = 1 exactly, so this is the same ODE on the solution and RK4 keeps its order.
    #
    # Cost at small fleets is the number of numpy calls, so the integrator works in one state-major buffer
    # (a row per base quantity, a column per vehicle; rows _ROW_* at module level) and evaluates f with one gather
    # (``take``) of the factors and two products. The RK4 stage updates are linear in the stage derivative,
    # so they are folded into the same matrix product: the start state x0 and the running increment acc
    # are extra (linear) monomials, and stage s computes in ONE product (_rk4_maps)
    #   s = 1:  y = x0 + dt/2 k1,  acc = dt/6 k1
    #   s = 2:  y = x0 + dt/2 k2,  acc += dt/3 k2
    #   s = 3:  y = x0 + dt k3,    acc += dt/3 k3
    #   s = 4:  x0 <- x0 + acc + dt/6 k4      (= x0 + dt/6 (k1 + 2 k2 + 2 k3 + k4)), then q renormalized,
    # k_s = K f(stage state). That is 5 numpy calls per stage plus 3 per step for the renormalization.

    def _build_flow(self, actuation: str) -> "_Flow":
        """The packed flow d x/dt = K f for one actuation, with the gather indices of its monomials f."""
        coef = {}

        def add(row: int, value: float, *factors: str) -> None:
            if value != 0.0:
                key = tuple(sorted(factors, key=_SYMBOLS.index))      # q0 q1 == q1 q0: one monomial
                coef.setdefault(key, np.zeros(13))[row] += value

        g = _G_ROT.reshape(4, 4, 3, 3)       # |q|^2 R_ij = sum_ab g[a, b, i, j] q_a q_b
        e = _E_QDOT.reshape(4, 3, 4)         # dq_i/dt = sum_al e[a, l, i] q_a omega_l
        quats = list(itertools.product(range(4), range(4)))
        # d eta/dt = |q|^2 R(q) nu_r + V_c
        for i in range(3):
            add(i, 1.0, f"vc{i}")
            for (a, b), j in itertools.product(quats, range(3)):
                add(i, g[a, b, i, j], f"q{a}", f"q{b}", f"z{j}")
        # d q/dt = 0.5 q (x) [0, omega]
        for i, a, axis in itertools.product(range(4), range(4), range(3)):
            add(3 + i, e[a, axis, i], f"q{a}", f"z{3 + axis}")
        # d zeta/dt = M^-1 B tau - M^-1 n(zeta, R):  n = [zeta, zeta|zeta|, zeta (x) zeta, b] @ N_MAP
        m = self._N_MAP_MINV                  # (51, 6)
        minv_b = self._MINV_B_T[actuation]    # (3, 6)
        for i in range(6):
            row = 7 + i
            for j in range(3):
                add(row, minv_b[j, i], f"tau{j}")
            for j in range(6):
                add(row, -m[j, i], f"z{j}")
                add(row, -m[6 + j, i], f"z{j}", f"a{j}")
                for k in range(6):
                    add(row, -m[12 + 6 * j + k, i], f"z{j}", f"z{k}")
            for axis, (a, b) in itertools.product(range(3), quats):    # b_l = |q|^2 R_2l (third row of R)
                add(row, -m[48 + axis, i] * g[a, b, 2, axis], f"q{a}", f"q{b}")

        monomials = [key for key, c in coef.items() if np.any(c != 0.0)]
        monomials += [(f"x0_{i}",) for i in range(13)] + [(f"acc_{i}",) for i in range(13)]   # RK4 bookkeeping
        monomials.sort(key=len)               # stable: linear, quadratic, then the cubic ones last
        k_map = np.column_stack([coef.get(key, np.zeros(13)) for key in monomials])
        n_cubic = sum(len(key) == 3 for key in monomials)
        assert max(map(len, monomials)) <= 3

        def gather_index(stage_rows):
            rows = _work_rows(stage_rows)
            first = [rows[key[0]] for key in monomials]
            second = [rows[key[1]] if len(key) > 1 else _ROW_ONE for key in monomials]
            third = [rows[key[2]] for key in monomials if len(key) == 3]
            return np.array(first + second + third, dtype=np.intp)

        return _Flow(tuple(monomials), k_map, gather_index(_ROWS_X0_STATE), gather_index(_ROWS_Y_STATE), n_cubic)

    def _flow(self, actuation: str) -> "_Flow":
        try:
            return self._flows[actuation]
        except KeyError:
            raise ValueError(f"actuation must be one of {ACTUATIONS}, got {actuation!r}") from None

    @staticmethod
    def _work(state: FleetState, tau, current_ned) -> np.ndarray:
        """The integrator buffer (_NB, n) with x0 = state, tau and V_c filled in (the rest zero).

        tau and current_ned broadcast to (n, 3) like numpy arrays do (one row for all, or one per vehicle).
        """
        work = np.zeros((_NB, state.n))
        work[_ROW_ONE] = 1.0
        x0 = work[_ROWS_X0]
        x0[0:3] = state.eta_ned.T
        x0[3:7] = state.q_ned_body.T
        x0[7:10] = state.nu_r_body.T
        x0[10:13] = state.omega_body.T
        work[_ROWS_TAU].T[...] = tau              # (n, 3) view: numpy broadcasting of tau
        if current_ned is not None:
            work[_ROWS_VC].T[...] = current_ned
        return work

    @staticmethod
    def _monomials(work: np.ndarray, flow: "_Flow", idx: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """f (NF, n) of the state whose zeta rows are ``zeta`` (readable form of the integrator's inner loop)."""
        np.abs(zeta, out=work[_ROWS_ABS])
        t = work.take(idx, axis=0)
        nf = flow.k_map.shape[1]
        f = t[:nf] * t[nf:2 * nf]
        f[nf - flow.n_cubic:] *= t[2 * nf:]
        return f

    def _rk4_maps(self, actuation: str, dt: float):
        """The four RK4 stage matrices (see the comment above), cached per (actuation, dt)."""
        key = (actuation, dt)
        maps = self._rk4_cache.get(key)
        if maps is None:
            flow = self._flow(actuation)
            k_map = flow.k_map
            column = {key: c for c, key in enumerate(flow.monomials)}
            pick_x0, pick_acc = np.zeros_like(k_map), np.zeros_like(k_map)   # x0 and acc as linear monomials
            for i in range(13):
                pick_x0[i, column[(f"x0_{i}",)]] = 1.0
                pick_acc[i, column[(f"acc_{i}",)]] = 1.0
            y = slice(3, 13)                  # stage state rows [q, nu_r, omega] of the packed state
            h2, h3, h6 = dt / 2.0, dt / 3.0, dt / 6.0
            maps = (np.vstack([pick_x0[y] + h2 * k_map[y], h6 * k_map]),
                    np.vstack([pick_x0[y] + h2 * k_map[y], pick_acc + h3 * k_map]),
                    np.vstack([pick_x0[y] + dt * k_map[y], pick_acc + h3 * k_map]),
                    pick_x0 + pick_acc + h6 * k_map)
            maps = tuple(np.ascontiguousarray(s) for s in maps)
            if len(self._rk4_cache) >= 16:
                self._rk4_cache.clear()
            self._rk4_cache[key] = maps
        return maps

    def state_derivative(self, state: FleetState, tau, current_ned=None, actuation: str = "moments"):
        """Time derivative of the state as a :class:`StateDerivative`."""
        flow = self._flow(actuation)
        work = self._work(state, tau, current_ned)
        q = work[_ROWS_X0_STATE.q]
        q /= np.linalg.norm(q, axis=0)
        d = (flow.k_map @ self._monomials(work, flow, flow.idx_x0, work[_ROWS_X0_STATE.zeta])).T
        return StateDerivative(d[:, 0:3], d[:, 3:7], d[:, 7:10], d[:, 10:13])

    @staticmethod
    def _rk4_packed(work: np.ndarray, flow: "_Flow", maps, steps: int) -> None:
        """``steps`` RK4 steps in place on the x0 rows of ``work``."""
        n = work.shape[1]
        t = np.empty((flow.idx_x0.size, n))          # gathered factors: first, second, third (cubic only)
        f = np.empty((flow.k_map.shape[1], n))       # monomial values
        nf = f.shape[0]
        first, second, third = t[:nf], t[nf:2 * nf], t[2 * nf:]
        cubic = f[nf - flow.n_cubic:]
        abs_zeta = work[_ROWS_ABS]
        stage_out = work[_ROWS_Y.start:_ROWS_ACC.stop]        # [y; acc], adjacent rows
        x0, q0 = work[_ROWS_X0], work[_ROWS_X0_STATE.q]
        zeta_x0, zeta_y = work[_ROWS_X0_STATE.zeta], work[_ROWS_Y_STATE.zeta]
        s1, s2, s3, s4 = maps
        stages = ((zeta_x0, flow.idx_x0, s1, stage_out),      # stage 1 reads the step's start state x0
                  (zeta_y, flow.idx_y, s2, stage_out),
                  (zeta_y, flow.idx_y, s3, stage_out),
                  (zeta_y, flow.idx_y, s4, x0))
        take, absolute, multiply, sqrt = work.take, np.abs, np.multiply, np.sqrt
        for _ in range(steps):
            for zeta, idx, stage_map, out in stages:
                absolute(zeta, out=abs_zeta)
                take(idx, 0, t, "clip")               # (indices are in range; 'clip' avoids a buffered copy)
                multiply(first, second, out=f)
                multiply(cubic, third, out=cubic)
                stage_map.dot(f, out)                  # (ndarray.dot: the cheapest BLAS call)
            q0 /= sqrt(_sum_squares(q0))             # renormalize the quaternion after the step

    def rk4_step(self, state: FleetState, tau, dt: float, current_ned=None,
                 actuation: str = "moments") -> FleetState:
        """One classical RK4 step of length dt with tau held constant (zero-order hold)."""
        return self.rk4_substeps(state, tau, dt, 1, current_ned, actuation)

    def rk4_substeps(self, state: FleetState, tau, dt: float, steps: int, current_ned=None,
                     actuation: str = "moments") -> FleetState:
        """``steps`` RK4 steps of length dt with the same input (e.g. 10 x 10 ms per 10 Hz state)."""
        flow = self._flow(actuation)
        dt = float(dt)
        work = self._work(state, tau, current_ned)
        self._rk4_packed(work, flow, self._rk4_maps(actuation, dt), int(steps))
        x = work[_ROWS_X0]
        return FleetState(x[0:3].T, x[3:7].T, x[7:10].T, x[10:13].T)   # FleetState copies

    # -- outputs -------------------------------------------------------------------------------------
    def ground_velocity_ned(self, state: FleetState, current_ned=None) -> np.ndarray:
        """Ground-referenced velocity of the body origin in NED, R nu_r + V_c (n, 3)."""
        v = np.einsum("nij,nj->ni", state.R_ned_body(), state.nu_r_body)
        return v if current_ned is None else v + np.asarray(current_ned, dtype=float)

    def kinetic_energy(self, state: FleetState) -> np.ndarray:
        """0.5 zeta_r^T M zeta_r per vehicle (n,), relative to the water (J)."""
        z = state.zeta_r_body()
        return 0.5 * np.einsum("ni,ij,nj->n", z, self.M, z)

    def potential_energy(self, state: FleetState) -> np.ndarray:
        """Restoring potential (n,) (J): -(W - B) z_ned + (W z_g - B z_b)(1 - R_33).

        For W = B this is W z_gb (1 - cos(tilt)); its gradient gives g(R) above.
        """
        p = self.params
        r33 = state.R_ned_body()[:, 2, 2]
        c = p.weight_n * p.z_g_m - p.buoyancy_n * p.z_b_m
        return -(p.weight_n - p.buoyancy_n) * state.eta_ned[:, 2] + c * (1.0 - r33)
