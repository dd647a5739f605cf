"""NSB tasks for double integrators: COLAV (20)-(23), formation (24)-(29),
path following (30)-(39), with structured pseudo-inverses.

Velocity convention: every velocity here is GROUND-referenced (what odometry
gives). With a constant current, d/dt of the ground hand velocity is mu, so the
ground velocity is used wherever the paper writes v + V_c or sigma_dot.

Array conventions: per-vehicle quantities are (m, 3) arrays in world_ned;
stacked paper vectors are their row-major flattening. Barycenter quantities
(path following) are single 3-vectors: they are computed with plain floats
(a numpy call on 3 elements costs more than its arithmetic), and the public
functions return them as arrays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .paths import PathFrame

_EPS = 1e-12


# --- helpers ------------------------------------------------------------------

def sat(x: np.ndarray) -> np.ndarray:
    """(29): sat(x) = x tanh||x|| / ||x|| over the whole stacked vector (-> x at 0)."""
    x = np.asarray(x, dtype=float)
    nrm = math.sqrt(float(np.vdot(x, x)))
    if nrm < 1e-8:
        return x.copy()            # tanh(n)/n = 1 - n^2/3 + ... is 1.0 in double precision here
    return x * (math.tanh(nrm) / nrm)


def _norm1(A: np.ndarray) -> float:
    """Matrix 1-norm (max column sum), as np.linalg.norm(A, 1) without its overhead."""
    return float(np.abs(A).sum(axis=0).max())


def row_norms(a: np.ndarray) -> np.ndarray:
    """||a_i|| per row of (n, k): np.linalg.norm(a, axis=1) to the bit (the same sum of squares and
    square root), without its overhead (called per update for a few vehicles)."""
    return np.sqrt((a * a).sum(axis=1))


def _well_conditioned_inverse(G: np.ndarray, rtol: float):
    """G^-1 if it exists with cond_1(G) = ||G||_1 ||G^-1||_1 < 1/rtol, else None.
    1x1 and 2x2 (one or two COLAV pairs, the usual sizes) in closed form."""
    k = G.shape[0]
    if k > 2:
        try:
            Ginv = np.linalg.inv(G)
        except np.linalg.LinAlgError:
            return None
        ok = np.isfinite(Ginv).all() and _norm1(G) * _norm1(Ginv) < 1.0 / rtol
        return Ginv if ok else None
    if k == 1:
        g = float(G[0, 0])
        if g == 0.0:
            return None
        inv = [[1.0 / g]]
        cond = abs(g) * abs(1.0 / g)
    else:
        (a, b), (c, d) = G.tolist()
        det = a * d - b * c
        if det == 0.0:
            return None
        inv = [[d / det, -b / det], [-c / det, a / det]]
        cond = max(abs(a) + abs(c), abs(b) + abs(d)) * max(abs(d) + abs(c), abs(b) + abs(a)) \
            / abs(det)
    return np.array(inv) if math.isfinite(cond) and cond < 1.0 / rtol else None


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
    Ginv = _well_conditioned_inverse(G, rtol)
    if Ginv is None:
        lam, V = np.linalg.eigh(G)
        keep = lam > rtol * max(float(lam[-1]), _EPS)
        Ginv = (V[:, keep] / lam[keep]) @ V[:, keep].T
    return J.T @ Ginv if wide else Ginv @ J.T


# 3-vectors as float triples (barycenter / path quantities)

def _floats(x):
    """A 3-vector as a float sequence (arrays converted; lists and tuples as they are)."""
    return x if isinstance(x, (list, tuple)) else np.asarray(x, dtype=float).tolist()


def _dot3(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross3(a, b) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rot(R, x) -> tuple:
    """R x, R given as rows."""
    return (_dot3(R[0], x), _dot3(R[1], x), _dot3(R[2], x))


def _rot_t(R, x) -> tuple:
    """R^T x, R given as rows."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    x0, x1, x2 = x
    return (r00 * x0 + r10 * x1 + r20 * x2,
            r01 * x0 + r11 * x1 + r21 * x2,
            r02 * x0 + r12 * x1 + r22 * x2)


# 3x3 matrices for np.array as 9 entries row by row (a flat list converts faster)

def _skew_entries(w) -> list:
    """S(w), S(w) x = w x x."""
    return [0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0]


def _skew_sq_plus_skew_entries(w, u) -> list:
    """S(w)^2 + S(u) = w w^T - (w.w) I + S(u)."""
    ww = _dot3(w, w)
    (a, b, c), (x, y, z) = w, u
    return [a * a - ww, a * b - z, a * c + y,
            b * a + z, b * b - ww, b * c - x,
            c * a - y, c * b + x, c * c - ww]


_I3_ENTRIES = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]


# --- 1) inter-vehicle collision avoidance (20)-(23) -------------------------------

@lru_cache(maxsize=32)
def _pair_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(n, 1)
    return i, j


@lru_cache(maxsize=32)
def _upper_triangle(n: int) -> np.ndarray:
    """(n, n) bool, True above the diagonal (read-only)."""
    return _read_only(np.triu(np.ones((n, n), dtype=bool), 1))


#: From this many vehicles on, the pair search first rules out the pairs that are certainly far
#: apart (one matrix product instead of gathering all n (n - 1) / 2 pairs); below, gathering is cheaper.
PREFILTER_MIN_N = 40
#: Pairs closer than d_colav + this [m] by the cheap bound are checked exactly (its rounding error
#: is ~1e-16 of the fleet's squared extent: far below this margin).
PREFILTER_MARGIN_M = 1.0


def _candidate_pairs(p_ned: np.ndarray, d_colav: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs i < j, in np.triu_indices order, that may be closer than d_colav: every pair
    for a small fleet; for a large one, those whose squared distance from the Gram matrix of the
    centred points, |c_i|^2 + |c_j|^2 - 2 c_i.c_j, is below (d_colav + margin)^2. The exact
    distance of each candidate is then computed as for every pair, so the pairs found (and their
    values) are the same either way."""
    n = p_ned.shape[0]
    if n < PREFILTER_MIN_N:
        return _pair_indices(n)
    d2, sq = _gram_distances(p_ned)
    bound = (d_colav + PREFILTER_MARGIN_M) ** 2 + 1e-12 * float(sq.max())
    return np.divmod(np.flatnonzero((d2 < bound) & _upper_triangle(n)), n)   # row-major, like np.nonzero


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
        if not self.count:
            return np.zeros((0, 2), dtype=int)
        out = np.empty((self.count, 2), dtype=int)
        out[:, 0], out[:, 1] = self.i, self.j
        return out


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


# shared result when no pair is within d_colav (read-only, so sharing is safe)
_NO_PAIRS = ColavPairs(i=_read_only(np.zeros(0, int)), j=_read_only(np.zeros(0, int)),
                       dist=_read_only(np.zeros(0)), u=_read_only(np.zeros((0, 3))))


def min_pair_distance(p_ned: np.ndarray) -> float:
    """The smallest ||p_i - p_j|| over the pairs i < j (inf for fewer than two points), computed
    exactly (row_norms of the differences) over the pairs the Gram bound leaves in play for
    a large fleet: those within twice its rounding error of the smallest bound."""
    n = p_ned.shape[0]
    if n < 2:
        return math.inf
    if n < PREFILTER_MIN_N:
        ii, jj = _pair_indices(n)
    else:
        d2, sq = _gram_distances(p_ned)
        slack = 2e-12 * float(sq.max()) + 1e-300
        upper = _upper_triangle(n)
        ii, jj = np.divmod(np.flatnonzero((d2 <= float(d2[upper].min()) + slack) & upper), n)
    return float(row_norms(p_ned[ii] - p_ned[jj]).min())


def _gram_distances(p_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, n) squared distances |c_i|^2 + |c_j|^2 - 2 c_i.c_j of the centred points (cheap, with a
    rounding error of ~1e-16 of the largest |c_i|^2), and those |c_i|^2."""
    c = p_ned - p_ned.mean(axis=0)
    sq = np.einsum("ij,ij->i", c, c)
    d2 = c @ c.T
    d2 *= -2.0
    d2 += sq[:, None]
    d2 += sq[None, :]
    return d2, sq


def find_colav_pairs(p_ned: np.ndarray, d_colav: float, movable: np.ndarray) -> ColavPairs:
    """Vectorized pair search (20). Pairs of two immovable vehicles are skipped."""
    ii, jj = _candidate_pairs(p_ned, d_colav)
    if not ii.size:
        return _NO_PAIRS
    diff = p_ned[ii] - p_ned[jj]
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    sel = dist < d_colav
    if not sel.any():
        return _NO_PAIRS
    sel &= movable[ii] | movable[jj]
    ii, jj, diff, dist = ii[sel], jj[sel], diff[sel], dist[sel]
    ok = dist > 1e-9
    if ok.all():
        u = diff / dist[:, None]
    else:
        u = np.empty_like(diff)
        u[ok] = diff[ok] / dist[ok, None]
        u[~ok] = (1.0, 0.0, 0.0)            # coincident points: any fixed direction
    return ColavPairs(i=ii, j=jj, dist=dist, u=u)


def colav_jacobian(pairs: ColavPairs, col_of: np.ndarray, m: int) -> np.ndarray:
    """J1 (22) as an (l, 3m) matrix over the movable vehicles.

    col_of maps fleet index -> column block (-1 for an immovable vehicle, whose
    columns are dropped: it is an obstacle the task cannot move).
    """
    n_pairs = pairs.count
    J = np.zeros((n_pairs, m, 3))
    rows = np.arange(n_pairs)
    ci, cj = col_of[pairs.i], col_of[pairs.j]
    if min(ci.min(initial=0), cj.min(initial=0)) >= 0:     # all movable (usual case)
        J[rows, ci] = pairs.u
        J[rows, cj] = -pairs.u
    else:
        a, b = ci >= 0, cj >= 0
        J[rows[a], ci[a]] = pairs.u[a]
        J[rows[b], cj[b]] = -pairs.u[b]
    return J.reshape(n_pairs, 3 * m)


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
    out = np.empty((y.shape[0] + 1,) + y.shape[1:])
    out[:-1] = y
    out[-1] = -y.sum(axis=0)
    return out


def formation_desired(frame: PathFrame, offsets_path: np.ndarray, xi_dot: float,
                      xi_ddot: float):
    """(25) sigma_d = R_p p_f and its time derivatives, all slots (m,3).

    With w = omega_p xi_dot (path frame) and wdot = omega_p' xi_dot^2 + omega_p xi_ddot,
    dR_p/dt = R_p S(w) and d2R_p/dt2 = R_p (S(w)^2 + S(wdot)) (paths module), so
    sigma_d_dot = R_p (w x p_f),  sigma_d_ddot = R_p (w x (w x p_f) + wdot x p_f):
    the three matrices R_p [I, S(w), S(w)^2 + S(wdot)] applied to all slots at once.
    """
    om, dom = frame.omega.tolist(), frame.domega.tolist()
    w = [c * xi_dot for c in om]
    wdot = [a * xi_dot**2 + b * xi_ddot for a, b in zip(dom, om)]
    K = np.array(_I3_ENTRIES + _skew_entries(w) + _skew_sq_plus_skew_entries(w, wdot))
    R_k = frame.R @ K.reshape(3, 3, 3)              # R_p, dR_p/dt, d2R_p/dt2
    sd, sd_dot, sd_ddot = offsets_path @ R_k.transpose(0, 2, 1)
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
                           v2_max: float, lambda_p2: float, lambda_d2: float,
                           p_b: np.ndarray | None = None,
                           pdot_b: np.ndarray | None = None) -> FormationTerms:
    """(28): v2 = J2^+ (sigma_d2_ddot - v2max sat(Lp2 e) - Ld2 e_dot), e = sigma2 - sigma_d2.

    p_b, pdot_b: the barycenter and its rate if already known (default: mean of p, v)."""
    sd, sd_dot, sd_ddot = formation_desired(frame, offsets_path, xi_dot, xi_ddot)
    if p_b is None:
        p_b = p.mean(axis=0)
    if pdot_b is None:
        pdot_b = v_ground.mean(axis=0)
    e = p - p_b - sd                          # all slots; task rows are e[:-1]
    e_dot = v_ground - pdot_b - sd_dot
    e_task = e[:-1]
    y = sd_ddot[:-1] - v2_max * sat(lambda_p2 * e_task) - lambda_d2 * e_dot[:-1]
    v2 = j2_pinv_apply(y)
    sq_task = float(np.vdot(e_task, e_task))
    sq_last = float(e[-1] @ e[-1])
    return FormationTerms(v2=v2, err_slots=e, err_rate_slots=e_dot, sigma_d=sd,
                          error_norm=math.sqrt(sq_task + sq_last),
                          error_norm_task=math.sqrt(sq_task))


# --- 3) path following (30)-(39) ----------------------------------------------------
# Barycenter quantities: float triples inside, arrays at the public interface.

def _path_error_position(R, p_p, p_b):
    """(18)/(53) e = R_p^T (p_b - p_p)."""
    return _rot_t(R, [b - a for b, a in zip(p_b, p_p)])


def _path_error_rate(R, d1, omega, e, pdot_b, xi_dot):
    """(54b) e_dot = R_p^T (pdot_b - p_p' xi_dot) - (omega_p xi_dot) x e (ground pdot_b)."""
    rate = _rot_t(R, [b - c * xi_dot for b, c in zip(pdot_b, d1)])
    w = [c * xi_dot for c in omega]
    return tuple(a - b for a, b in zip(rate, _cross3(w, e)))


def path_error(frame: PathFrame, p_b: np.ndarray, pdot_b: np.ndarray, xi_dot: float):
    """(18)/(53) p_b^p = R_p^T (p_b - p_p) and (54b) its rate
    R_p^T (pdot_b - p_p' xi_dot) - (omega_p xi_dot) x p_b^p (ground pdot_b)."""
    R = frame.R.tolist()
    e = _path_error_position(R, frame.p.tolist(), _floats(p_b))
    e_dot = _path_error_rate(R, frame.d1.tolist(), frame.omega.tolist(), e, _floats(pdot_b),
                             float(xi_dot))
    return np.array(e), np.array(e_dot)


def path_error_position(frame: PathFrame, p_b: np.ndarray) -> np.ndarray:
    return np.array(_path_error_position(frame.R.tolist(), frame.p.tolist(), _floats(p_b)))


def _lookahead(e, delta_0: float):
    """(34) Delta and (35) D = sqrt(Delta^2 + y^2 + z^2)."""
    x, y, z = e
    Delta = math.sqrt(delta_0 * delta_0 + x * x + y * y + z * z)
    D = math.sqrt(Delta * Delta + y * y + z * z)
    return Delta, D


def _xi_shape(e, delta_0: float, k_xi: float):
    """f(e) = Delta/D + k_xi x / sqrt(1 + x^2) of (39) and its gradient (a list)."""
    x, y, z = e
    Delta, D = _lookahead(e, delta_0)
    f = Delta / D + k_xi * x / math.sqrt(1.0 + x * x)
    dDelta = (x / Delta, y / Delta, z / Delta)          # d Delta / de
    dD = (x / D, 2.0 * y / D, 2.0 * z / D)               # d D / de
    grad = [(a * D - Delta * b) / (D * D) for a, b in zip(dDelta, dD)]
    q = 1.0 + x * x
    grad[0] += k_xi / (q * math.sqrt(q))                  # d/dx x / sqrt(1 + x^2)
    return f, grad


def _xi_ddot(grad, e_dot, xi_dot: float, u_los: float, s: float, q: float) -> float:
    """d/dt (39) = U/s grad f . e_dot - xi_dot^2 q/s^2, s = ||p'||, q = p'.p''."""
    return u_los / s * _dot3(grad, e_dot) - xi_dot * xi_dot * q / (s * s)


def xi_dot_law(frame: PathFrame, e: np.ndarray, u_los: float, delta_0: float,
               k_xi: float) -> float:
    """(39): xi_dot = U_LOS / ||p_p'|| (Delta/D + k_xi x / sqrt(1 + x^2))."""
    f, _ = _xi_shape(_floats(e), delta_0, k_xi)
    return float(u_los * f / float(frame.speed))


def xi_ddot_law(frame: PathFrame, e: np.ndarray, e_dot: np.ndarray, xi_dot: float,
                u_los: float, delta_0: float, k_xi: float) -> float:
    """Exact time derivative of (39) given the measured barycenter velocity:
    xi_ddot = U/s grad f . e_dot - xi_dot^2 (p'.p'')/s^2, s = ||p'||."""
    _, grad = _xi_shape(_floats(e), delta_0, k_xi)
    q = _dot3(frame.d1.tolist(), frame.d2.tolist())
    return float(_xi_ddot(grad, _floats(e_dot), float(xi_dot), u_los, float(frame.speed), q))


def _los_velocity(R, omega, e, e_dot, xi_dot: float, u_los: float, delta_0: float):
    """(32) v_LOS = R_p g, g = U [Delta, -y, -z] / D, and
    dv_LOS/dt = R_p ((omega_p xi_dot) x g + g_dot)."""
    x, y, z = e
    xd, yd, zd = e_dot
    Delta, D = _lookahead(e, delta_0)
    Delta_dot = (x * xd + y * yd + z * zd) / Delta
    D_dot = (x * xd + 2.0 * y * yd + 2.0 * z * zd) / D
    c, c_dot = (Delta, -y, -z), (Delta_dot, -yd, -zd)
    g = [u_los * a / D for a in c]
    g_dot = [u_los * (b / D - a * D_dot / (D * D)) for a, b in zip(c, c_dot)]
    w = [a * xi_dot for a in omega]
    v = _rot(R, g)
    dv = _rot(R, [a + b for a, b in zip(_cross3(w, g), g_dot)])
    return v, dv


def los_velocity(frame: PathFrame, e: np.ndarray, e_dot: np.ndarray, xi_dot: float,
                 u_los: float, delta_0: float):
    """(32) v_LOS = R_p g, g = U [Delta, -y, -z] / D, and its exact time derivative
    dv_LOS/dt = R_p ((omega_p xi_dot) x g + g_dot). Needs pdot_b (through e_dot)
    and xi_dot, not xi_ddot."""
    v, dv = _los_velocity(frame.R.tolist(), frame.omega.tolist(), _floats(e), _floats(e_dot),
                          float(xi_dot), u_los, delta_0)
    return np.array(v), np.array(dv)


class PathFollowing(NamedTuple):
    """Path-following quantities of one update (float triples / floats)."""

    e: tuple          # p_b^p (18)
    e_dot: tuple      # its rate (54b)
    xi_dot: float     # (39)
    xi_ddot: float    # d/dt (39)
    v_los: tuple      # (32)
    dv_los: tuple     # d/dt (32)


def path_following(frame: PathFrame, p_b, pdot_b, u_los: float, delta_0: float,
                   k_xi: float) -> PathFollowing:
    """(18), (39), (32) and their exact rates, each evaluated once: xi_dot needs e only,
    e_dot needs xi_dot, and xi_ddot and dv_LOS need e_dot.

    Same values as path_error_position -> xi_dot_law -> path_error -> xi_ddot_law ->
    los_velocity, without their repeated work."""
    R, omega, d1 = frame.R.tolist(), frame.omega.tolist(), frame.d1.tolist()
    s = float(frame.speed)
    e = _path_error_position(R, frame.p.tolist(), _floats(p_b))
    f, grad = _xi_shape(e, delta_0, k_xi)
    xi_dot = u_los * f / s                                                    # (39)
    e_dot = _path_error_rate(R, d1, omega, e, _floats(pdot_b), xi_dot)
    xi_ddot = _xi_ddot(grad, e_dot, xi_dot, u_los, s, _dot3(d1, frame.d2.tolist()))
    v_los, dv_los = _los_velocity(R, omega, e, e_dot, xi_dot, u_los, delta_0)   # (32)
    return PathFollowing(e, e_dot, xi_dot, xi_ddot, v_los, dv_los)


def soft_limit(x: float, limit: float, knee: float = 0.8):
    """Odd C^2 soft clamp of |x| to `limit`: identity up to knee*limit, then
    a + (limit - a) tanh((|x| - a)/(limit - a)). Returns (value, slope)."""
    a = knee * limit
    ax = abs(x)
    if ax <= a:
        return x, 1.0
    w = limit - a
    t = math.tanh((ax - a) / w)
    return math.copysign(a + w * t, x), 1.0 - t * t


def path_acceleration(v_los, dv_los, pdot_b, p_v, p_b, lambda_p3: float,
                      lambda_i3: float) -> np.ndarray:
    """(31) sigma3_ddot* = dv_LOS + Lp3 (v_LOS - pdot_b) + Li3 (p_v - p_b) (pdot_b over ground or
    through the water: MissionConfig.path_velocity);
    (38) v3 = 1 (x) sigma3_ddot*. Arguments: 3-vectors (arrays or float sequences)."""
    return np.array([dv + lambda_p3 * (v - pd) + lambda_i3 * (pv - pb) for v, dv, pd, pv, pb
                     in zip(_floats(v_los), _floats(dv_los), _floats(pdot_b), _floats(p_v),
                            _floats(p_b))])
