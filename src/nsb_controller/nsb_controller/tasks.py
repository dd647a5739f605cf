"""NSB tasks for double integrators: COLAV (20)-(23), formation (24)-(29),
path following (30)-(39), with structured pseudo-inverses.

Velocity convention: every velocity here is GROUND-referenced (what odometry
gives). With a constant current, d/dt of the ground hand velocity is mu, so the
ground velocity is used wherever the paper writes v + V_c or sigma_dot.

Array conventions: per-vehicle quantities are (m, 3) arrays in world_ned;
stacked paper vectors are their row-major flattening.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .paths import PathFrame

_EPS = 1e-12


# --- helpers ------------------------------------------------------------------

def sat(x: np.ndarray) -> np.ndarray:
    """(29): sat(x) = x tanh||x|| / ||x|| over the whole stacked vector (-> x at 0)."""
    x = np.asarray(x, dtype=float)
    nrm = float(np.sqrt(np.sum(x * x)))
    if nrm < 1e-8:
        return x * (1.0 - nrm * nrm / 3.0)        # tanh(n)/n series
    return x * (np.tanh(nrm) / nrm)


def pinv_rows(J: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Moore-Penrose pseudo-inverse of a small matrix via its smaller Gram matrix G.

    Well conditioned (cond_1(G) < 1/rtol): J^T (J J^T)^-1 (or (J^T J)^-1 J^T).
    Otherwise the rank-revealing fallback: eigen-decomposition of G with eigenvalues
    below rtol * max dropped, i.e. the exact pseudo-inverse of the numerically
    non-degenerate part (e.g. three collinear vehicles with all three pairs active).
    """
    J = np.asarray(J, dtype=float)
    rows, cols = J.shape
    if rows == 0 or cols == 0:
        return np.zeros((cols, rows))
    wide = rows <= cols
    G = J @ J.T if wide else J.T @ J
    try:
        Ginv = np.linalg.inv(G)
        ok = np.all(np.isfinite(Ginv)) and \
            np.linalg.norm(G, 1) * np.linalg.norm(Ginv, 1) < 1.0 / rtol
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        lam, V = np.linalg.eigh(G)
        keep = lam > rtol * max(float(lam[-1]), _EPS)
        Ginv = (V[:, keep] / lam[keep]) @ V[:, keep].T
    return J.T @ Ginv if wide else Ginv @ J.T


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product written out (cheaper than np.cross for small arrays)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


# --- 1) inter-vehicle collision avoidance (20)-(23) -------------------------------

@lru_cache(maxsize=32)
def _pair_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(n, 1)
    return i, j


@dataclass(frozen=True)
class ColavPairs:
    """Active COLAV pairs (20): indices i < j into the fleet, ||p_i - p_j|| < d_colav."""

    i: np.ndarray        # (l,) int
    j: np.ndarray        # (l,) int
    dist: np.ndarray     # (l,) sigma_1,k
    u: np.ndarray        # (l,3) unit vector (p_i - p_j)/||p_i - p_j||

    @property
    def count(self) -> int:
        return int(self.i.size)

    def as_array(self) -> np.ndarray:
        return np.stack([self.i, self.j], axis=-1).astype(int)


def find_colav_pairs(p_ned: np.ndarray, d_colav: float, movable: np.ndarray) -> ColavPairs:
    """Vectorized pair search (20). Pairs of two immovable vehicles are skipped."""
    n = p_ned.shape[0]
    ii, jj = _pair_indices(n)
    diff = p_ned[ii] - p_ned[jj]
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    sel = (dist < d_colav) & (movable[ii] | movable[jj])
    ii, jj, diff, dist = ii[sel], jj[sel], diff[sel], dist[sel]
    u = np.empty_like(diff)
    ok = dist > 1e-9
    u[ok] = diff[ok] / dist[ok, None]
    u[~ok] = (1.0, 0.0, 0.0)            # coincident points: any fixed direction
    return ColavPairs(i=ii, j=jj, dist=dist, u=u)


def colav_jacobian(pairs: ColavPairs, col_of: np.ndarray, m: int) -> np.ndarray:
    """J1 (22) as an (l, 3m) matrix over the movable vehicles.

    col_of maps fleet index -> column block (-1 for an immovable vehicle, whose
    columns are dropped: it is an obstacle the task cannot move).
    """
    l = pairs.count
    J = np.zeros((l, m, 3))
    rows = np.arange(l)
    ci, cj = col_of[pairs.i], col_of[pairs.j]
    a, b = ci >= 0, cj >= 0
    J[rows[a], ci[a]] = pairs.u[a]
    J[rows[b], cj[b]] = -pairs.u[b]
    return J.reshape(l, 3 * m)


def colav_rates(pairs: ColavPairs, v_ground: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sigma_1 dot = u^T (v_i - v_j) and (J1dot v)_k = dv^T (I - u u^T) dv / d."""
    dv = v_ground[pairs.i] - v_ground[pairs.j]
    s_dot = np.einsum("ij,ij->i", pairs.u, dv)
    jdot_v = (np.einsum("ij,ij->i", dv, dv) - s_dot**2) / np.maximum(pairs.dist, 1e-9)
    return s_dot, jdot_v


def colav_acceleration(pairs: ColavPairs, v_ground: np.ndarray, d_colav: float,
                       lambda_p1: float, lambda_d1: float, col_of: np.ndarray, m: int,
                       rtol: float = 1e-9):
    """(23): v1 = -J1^+ (Lp1 (sigma1 - d_colav) + Ld1 sigma1_dot + J1dot v).

    Returns (v1 (m,3), J1 (l,3m), J1^+ (3m,l)).
    """
    J1 = colav_jacobian(pairs, col_of, m)
    J1p = pinv_rows(J1, rtol)
    s_dot, jdot_v = colav_rates(pairs, v_ground)
    rhs = lambda_p1 * (pairs.dist - d_colav) + lambda_d1 * s_dot + jdot_v
    v1 = -(J1p @ rhs).reshape(m, 3)
    return v1, J1, J1p


def null1_apply(J1: np.ndarray, J1p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """N1 x = x - J1^+ (J1 x) for x of shape (m,3)."""
    if J1.shape[0] == 0:
        return x
    flat = x.reshape(-1)
    return (flat - J1p @ (J1 @ flat)).reshape(x.shape)


def null12_apply(u_fixed: np.ndarray, x: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """N12 x, N12 = projector onto null([J1; J2]) over the m movable vehicles.

    null(J2) = {1 (x) a}; COLAV rows between two movable vehicles vanish on it, rows
    u_k^T of pairs with an immovable vehicle (u_fixed, (k,3)) require u_k . a = 0:
    N12 x = 1 (x) P mean(x), P = I3 - U^+ U (= N2 x when u_fixed is empty).
    """
    a = x.mean(axis=0)
    if u_fixed.shape[0]:
        a = a - pinv_rows(u_fixed, rtol) @ (u_fixed @ a)
    return np.broadcast_to(a, x.shape).copy()


# --- 2) formation keeping (24)-(29) ---------------------------------------------

def j2_apply(x: np.ndarray) -> np.ndarray:
    """J2 x (26): rows x_i - mean(x) for i = 1..m-1."""
    return x[:-1] - x.mean(axis=0)


def j2_pinv_apply(y: np.ndarray) -> np.ndarray:
    """J2^+ y in closed form: J2 J2^T = I - 11^T/m has inverse I + 11^T, so
    J2^+ y = J2^T (I + 11^T) y = [y_1, ..., y_{m-1}, -sum_k y_k]."""
    return np.vstack([y, -y.sum(axis=0, keepdims=True)])


def formation_desired(frame: PathFrame, offsets_path: np.ndarray, xi_dot: float,
                      xi_ddot: float):
    """(25) sigma_d = R_p p_f and its time derivatives, all slots (m,3).

    With w = omega_p xi_dot (path frame) and wdot = omega_p' xi_dot^2 + omega_p xi_ddot:
    sigma_d_dot = R_p (w x p_f),  sigma_d_ddot = R_p (w x (w x p_f) + wdot x p_f).
    """
    R = frame.R
    w = frame.omega * xi_dot
    wdot = frame.domega * xi_dot**2 + frame.omega * xi_ddot
    wxp = cross(w, offsets_path)
    sd = offsets_path @ R.T
    sd_dot = wxp @ R.T
    sd_ddot = (cross(w, wxp) + cross(wdot, offsets_path)) @ R.T
    return sd, sd_dot, sd_ddot


@dataclass(frozen=True)
class FormationTerms:
    v2: np.ndarray               # (m,3) task acceleration (28)
    err_slots: np.ndarray        # (m,3) p_i - p_b - R_p p_f,i, all slots
    err_rate_slots: np.ndarray   # (m,3) its time derivative (ground velocities)
    sigma_d: np.ndarray          # (m,3) R_p p_f,i
    error_norm: float            # over all m slots
    error_norm_task: float       # ||sigma2 - sigma_d2|| over the m-1 task rows


def formation_acceleration(p: np.ndarray, v_ground: np.ndarray, offsets_path: np.ndarray,
                           frame: PathFrame, xi_dot: float, xi_ddot: float,
                           v2_max: float, lambda_p2: float, lambda_d2: float) -> FormationTerms:
    """(28): v2 = J2^+ (sigma_d2_ddot - v2max sat(Lp2 e) - Ld2 e_dot), e = sigma2 - sigma_d2."""
    sd, sd_dot, sd_ddot = formation_desired(frame, offsets_path, xi_dot, xi_ddot)
    e = p - p.mean(axis=0) - sd               # all slots; task rows are e[:-1]
    e_dot = v_ground - v_ground.mean(axis=0) - sd_dot
    y = sd_ddot[:-1] - v2_max * sat(lambda_p2 * e[:-1]) - lambda_d2 * e_dot[:-1]
    v2 = j2_pinv_apply(y)
    return FormationTerms(v2=v2, err_slots=e, err_rate_slots=e_dot, sigma_d=sd,
                          error_norm=float(np.sqrt(np.sum(e * e))),
                          error_norm_task=float(np.sqrt(np.sum(e[:-1] * e[:-1]))))


# --- 3) path following (30)-(39) ----------------------------------------------------

def path_error(frame: PathFrame, p_b: np.ndarray, pdot_b: np.ndarray, xi_dot: float):
    """(18)/(53) p_b^p = R_p^T (p_b - p_p) and (54b) its rate
    R_p^T (pdot_b - p_p' xi_dot) - (omega_p xi_dot) x p_b^p (ground pdot_b)."""
    e = frame.R.T @ (p_b - frame.p)
    e_dot = frame.R.T @ (pdot_b - frame.d1 * xi_dot) - cross(frame.omega * xi_dot, e)
    return e, e_dot


def path_error_position(frame: PathFrame, p_b: np.ndarray) -> np.ndarray:
    return frame.R.T @ (p_b - frame.p)


def _lookahead(e: np.ndarray, delta_0: float):
    """(34) Delta and (35) D = sqrt(Delta^2 + y^2 + z^2)."""
    x, y, z = e
    Delta = np.sqrt(delta_0**2 + x * x + y * y + z * z)
    D = np.sqrt(Delta**2 + y * y + z * z)
    return Delta, D


def _xi_shape(e: np.ndarray, delta_0: float, k_xi: float):
    """f(e) = Delta/D + k_xi x / sqrt(1 + x^2) of (39) and its gradient."""
    x, y, z = e
    Delta, D = _lookahead(e, delta_0)
    f = Delta / D + k_xi * x / np.sqrt(1.0 + x * x)
    dDelta = e / Delta
    dD = np.array([x, 2.0 * y, 2.0 * z]) / D
    grad = (dDelta * D - Delta * dD) / D**2
    grad[0] += k_xi / (1.0 + x * x) ** 1.5
    return f, grad


def xi_dot_law(frame: PathFrame, e: np.ndarray, u_los: float, delta_0: float,
               k_xi: float) -> float:
    """(39): xi_dot = U_LOS / ||p_p'|| (Delta/D + k_xi x / sqrt(1 + x^2))."""
    f, _ = _xi_shape(e, delta_0, k_xi)
    return float(u_los * f / frame.speed)


def xi_ddot_law(frame: PathFrame, e: np.ndarray, e_dot: np.ndarray, xi_dot: float,
                u_los: float, delta_0: float, k_xi: float) -> float:
    """Exact time derivative of (39) given the measured barycenter velocity:
    xi_ddot = U/s grad f . e_dot - xi_dot^2 (p'.p'')/s^2, s = ||p'||."""
    _, grad = _xi_shape(e, delta_0, k_xi)
    s = float(frame.speed)
    q = float(frame.d1 @ frame.d2)
    return float(u_los / s * (grad @ e_dot) - xi_dot**2 * q / s**2)


def los_velocity(frame: PathFrame, e: np.ndarray, e_dot: np.ndarray, xi_dot: float,
                 u_los: float, delta_0: float):
    """(32) v_LOS = R_p g, g = U [Delta, -y, -z] / D, and its exact time derivative
    dv_LOS/dt = R_p ((omega_p xi_dot) x g + g_dot). Needs pdot_b (through e_dot)
    and xi_dot, not xi_ddot."""
    x, y, z = e
    xd, yd, zd = e_dot
    Delta, D = _lookahead(e, delta_0)
    Delta_dot = (x * xd + y * yd + z * zd) / Delta
    D_dot = (x * xd + 2.0 * y * yd + 2.0 * z * zd) / D
    g = u_los * np.array([Delta, -y, -z]) / D
    g_dot = u_los * (np.array([Delta_dot, -yd, -zd]) / D
                     - np.array([Delta, -y, -z]) * D_dot / D**2)
    v = frame.R @ g
    dv = frame.R @ (cross(frame.omega * xi_dot, g) + g_dot)
    return v, dv


def soft_limit(x: float, limit: float, knee: float = 0.8):
    """Odd C^2 soft clamp of |x| to `limit`: identity up to knee*limit, then
    a + (limit - a) tanh((|x| - a)/(limit - a)). Returns (value, slope)."""
    a = knee * limit
    ax = abs(x)
    if ax <= a:
        return x, 1.0
    w = limit - a
    t = np.tanh((ax - a) / w)
    return float(np.sign(x) * (a + w * t)), float(1.0 - t * t)


def path_acceleration(v_los: np.ndarray, dv_los: np.ndarray, pdot_b: np.ndarray,
                      p_v: np.ndarray, p_b: np.ndarray, lambda_p3: float,
                      lambda_i3: float) -> np.ndarray:
    """(31) sigma3_ddot* = dv_LOS + Lp3 (v_LOS - pdot_b) + Li3 (p_v - p_b) (ground pdot_b);
    (38) v3 = 1 (x) sigma3_ddot*."""
    return dv_los + lambda_p3 * (v_los - pdot_b) + lambda_i3 * (p_v - p_b)
