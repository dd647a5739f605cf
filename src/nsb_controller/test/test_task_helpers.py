"""tasks.py's building blocks at the edges the supervisor's usual inputs do not reach.

Written against the survivors of `make mutation` on tasks.py; every expected value is a
definition (numpy's pseudo-inverse and norms, the pair geometry, tanh) or a documented contract.
"""
import math

import numpy as np
import pytest

from nsb_controller import tasks
from nsb_controller.nsb import MissionConfig, NsbSupervisor
from nsb_controller.paths import SpiralPath, path_frame
from _oracles import pair_distance_accel


def test_matrix_one_norm_is_the_largest_column_sum():
    A = np.array([[1.0, -7.0], [2.0, 3.0], [-4.0, 0.5]])
    assert tasks._norm1(A) == np.linalg.norm(A, 1) == 10.5


@pytest.mark.parametrize('shape, scale', [((1, 3), 1.0), ((3, 3), 1e3), ((200, 3), 1e-3), ((0, 3), 1.0),
                                          ((5, 1), 1.0), ((4, 6), 1e150)])
def test_row_norms_are_numpy_s_to_the_bit(shape, scale):
    a = np.random.default_rng(2).normal(size=shape) * scale
    assert np.array_equal(tasks.row_norms(a), np.linalg.norm(a, axis=1))


def test_pinv_rows_of_empty_and_single_column_matrices():
    assert tasks.pinv_rows(np.zeros((0, 3))).shape == (3, 0)
    assert tasks.pinv_rows(np.zeros((2, 0))).shape == (0, 2)
    column = np.array([[1.0], [2.0]])
    np.testing.assert_allclose(tasks.pinv_rows(column), np.linalg.pinv(column), rtol=1e-14)


def test_pinv_rows_drops_directions_below_the_tolerance_relative_to_the_largest():
    """cond(J J^T) = 1.5e9 > 1/rtol: the numerically degenerate direction is dropped (the
    rank-revealing branch), whatever the scale of J."""
    J = np.diag([1.0, math.sqrt(1.0 / 1.5e9)])
    np.testing.assert_allclose(tasks.pinv_rows(J, 1e-9), [[1.0, 0.0], [0.0, 0.0]], atol=1e-12)
    # just inside the tolerance: the exact inverse
    K = np.diag([1.0, math.sqrt(1.0 / 0.5e9)])
    np.testing.assert_allclose(tasks.pinv_rows(K, 1e-9), np.linalg.inv(K), rtol=1e-9)
    # relative, not absolute: scaling J scales the pseudo-inverse inversely, nothing else
    near = np.array([[1.0, 0.0, 0.0], [1.0, 1e-6, 0.0]])
    for scale in (1e-3, 1.0, 1e3):
        np.testing.assert_allclose(tasks.pinv_rows(scale * near, 1e-9), tasks.pinv_rows(near, 1e-9) / scale,
                                   rtol=1e-9, atol=1e-12 / scale)


def test_sat_is_tanh_of_the_norm_below_one_too():
    for n in (0.5, 0.999, 2e-8):
        x = n * np.array([0.6, -0.8])
        np.testing.assert_allclose(tasks.sat(x), x * math.tanh(n) / n, rtol=1e-15)
    tiny = np.array([3e-9, -4e-9])
    assert np.array_equal(tasks.sat(tiny), tiny)
    assert tasks.sat(tiny) is not tiny


@pytest.mark.parametrize("gap", [10.0, 10.0 + 1e-12])
def test_a_pair_at_d_colav_or_beyond_is_not_active(gap):
    """(20): the COLAV task of a pair is active while its distance is below d_colav."""
    p = np.array([[0.0, 0.0, 0.0], [gap, 0.0, 0.0]])
    assert tasks.find_colav_pairs(p, 10.0, np.ones(2, bool)).count == 0
    assert tasks.find_colav_pairs(p, gap + 1e-9, np.ones(2, bool)).count == 1


def test_close_pairs_keep_their_true_direction_and_rates():
    """Vehicles 0.5 m apart (below 1 m): u is their unit vector, and the rates are those of the
    distance itself."""
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0], [30.0, 0.0, 0.0]])
    v = np.array([[0.1, 0.2, 0.0], [0.0, -0.3, 0.1], [1.0, 0.0, 0.0]])
    pairs = tasks.find_colav_pairs(p, 10.0, np.ones(3, bool))
    assert pairs.as_array().tolist() == [[0, 1]]
    assert pairs.as_array().dtype.kind == "i"
    np.testing.assert_allclose(pairs.u[0], [0.0, -1.0, 0.0])
    s_dot, jdot_v = tasks.colav_rates(pairs, v)
    sigma, sigma_dot, sigma_ddot = pair_distance_accel(p, v, np.zeros((3, 3)), 0, 1, eps=1e-3)
    assert s_dot[0] == pytest.approx(sigma_dot, rel=1e-9)
    assert jdot_v[0] == pytest.approx(sigma_ddot, rel=1e-6)   # no acceleration: J1dot v alone


def _pairs_one_by_one(p, d_colav, movable):
    """(20) written out pair by pair: (i, j, distance, unit vector) for i < j in row order."""
    found = []
    for i in range(len(p)):
        for j in range(i + 1, len(p)):
            diff = p[i] - p[j]
            dist = math.sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2])
            if dist < d_colav and (movable[i] or movable[j]):
                found.append((i, j, dist, diff / dist))
    return found


def _large_fleet(n):
    """n vehicles about 12 m apart on a line far from the origin, with pairs just inside
    (0, 1) and just outside (2, 3) d_colav = 10 m, and about one in five stale."""
    rng = np.random.default_rng(n)
    line = np.zeros((n, 3))
    line[:, 0] = 12.0 * np.arange(n)
    p = line + rng.normal(scale=2.0, size=(n, 3)) + np.array([3.0e4, -2.0e4, 50.0])
    p[1] = p[0] + np.array([10.0 - 1e-9, 0.0, 0.0])
    p[3] = p[2] + np.array([0.0, 10.0 + 1e-9, 0.0])
    return p, rng.random(n) > 0.2


@pytest.mark.parametrize("n", [tasks.PREFILTER_MIN_N - 1, tasks.PREFILTER_MIN_N, 200])
def test_the_pair_search_of_a_large_fleet_finds_every_pair_and_only_those(n):
    """A large fleet's search rules far pairs out first (tasks.PREFILTER_MIN_N): the pairs, their
    order and their values must be the pair-by-pair ones."""
    p, movable = _large_fleet(n)
    pairs = tasks.find_colav_pairs(p, 10.0, movable)
    expected = _pairs_one_by_one(p, 10.0, movable)
    assert expected and len(expected) < n                  # some pairs close, most far apart
    assert pairs.as_array().tolist() == [[i, j] for i, j, _, _ in expected]
    assert (0, 1) in {(i, j) for i, j, _, _ in expected} and (2, 3) not in {(i, j) for i, j, _, _ in expected}
    np.testing.assert_allclose(pairs.dist, [d for _, _, d, _ in expected], rtol=1e-15, atol=0)
    np.testing.assert_allclose(pairs.u, [u for _, _, _, u in expected], rtol=1e-14, atol=1e-15)


def test_ruling_far_pairs_out_first_changes_no_bit(monkeypatch):
    """The prefilter only saves time: the search over every pair gives the same arrays, bit for bit
    (lockstep missions are reproducible across this change)."""
    p, movable = _large_fleet(200)
    pairs = tasks.find_colav_pairs(p, 10.0, movable)
    monkeypatch.setattr(tasks, "PREFILTER_MIN_N", 10**9)
    every = tasks.find_colav_pairs(p, 10.0, movable)
    assert pairs.count > 5
    for a, b in ((pairs.i, every.i), (pairs.j, every.j), (pairs.dist, every.dist), (pairs.u, every.u)):
        assert a.dtype == b.dtype and np.array_equal(a, b)


@pytest.mark.parametrize("n", [0, 1, 2, tasks.PREFILTER_MIN_N - 1, tasks.PREFILTER_MIN_N, 200])
def test_the_smallest_pair_distance_is_that_of_every_pair_bit_for_bit(n):
    """min over the (n, n) distance matrix, the way the status computed it before: same bits."""
    p, _ = _large_fleet(max(n, 4))
    p = p[:n]
    got = tasks.min_pair_distance(p)
    if n < 2:
        assert got == math.inf
        return
    every = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)[np.triu_indices(n, 1)]
    assert got == float(np.min(every))
    assert got == pytest.approx(min(d for _, _, d, _ in _pairs_one_by_one(p, math.inf, np.ones(n, bool))),
                                rel=1e-15)


def test_no_pairs_is_a_shared_read_only_result():
    far = np.array([[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]])
    pairs = tasks.find_colav_pairs(far, 10.0, np.ones(2, bool))
    assert pairs.count == 0 and pairs.as_array().shape == (0, 2) and pairs.as_array().dtype.kind == "i"
    for a in (pairs.i, pairs.j, pairs.dist, pairs.u):
        assert not a.flags.writeable


def test_colav_row_of_a_pair_with_a_stale_first_vehicle():
    """Vehicle 0 stale (column -1), vehicle 1 movable at column block 0: only vehicle 1's
    columns, -u (22)."""
    p = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [40.0, 0.0, 0.0]])
    pairs = tasks.find_colav_pairs(p, 10.0, np.array([False, True, True]))
    J = tasks.colav_jacobian(pairs, np.array([-1, 0, 1]), 2)
    np.testing.assert_allclose(J, [[0.6, 0.8, 0.0, 0.0, 0.0, 0.0]])


def test_colav_acceleration_default_tolerance_keeps_a_rank_deficient_set_of_pairs():
    """Three vehicles on a line, all pairs active (J1 has rank 2): the default tolerance is the
    supervisor's 1e-9, and the two independent rows still follow their spring-damper."""
    p = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [6.0, 0.0, 0.0]])
    v = np.array([[0.2, 0.0, 0.0], [0.0, 0.1, 0.0], [-0.1, 0.0, 0.0]])
    pairs = tasks.find_colav_pairs(p, 10.0, np.ones(3, bool))
    v1, J1, J1p = tasks.colav_acceleration(pairs, v, 10.0, 0.5, 1.4, np.arange(3), 3)
    v1_explicit, _, _ = tasks.colav_acceleration(pairs, v, 10.0, 0.5, 1.4, np.arange(3), 3, rtol=1e-9)
    np.testing.assert_array_equal(v1, v1_explicit)
    assert np.linalg.norm(v1) > 0.1
    np.testing.assert_allclose(J1p, np.linalg.pinv(J1, rcond=1e-9), atol=1e-10)
    # and a given tolerance is the one used: three pairs of a right triangle (J1 of full rank
    # 3, Gram eigenvalues apart) keep only their strongest direction at rtol 0.9
    tri = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
    tri_pairs = tasks.find_colav_pairs(tri, 10.0, np.ones(3, bool))
    ranks = [np.linalg.matrix_rank(tasks.colav_acceleration(tri_pairs, v, 10.0, 0.5, 1.4, np.arange(3), 3,
                                                            **kw)[2], tol=1e-9)
             for kw in ({}, {'rtol': 0.9})]
    assert ranks == [3, 1]


def test_null12_honours_its_tolerance():
    """Two nearly parallel rows u (immovable neighbours): a loose tolerance treats them as one."""
    u = np.array([[1.0, 0.0, 0.0], [math.cos(1e-3), math.sin(1e-3), 0.0]])
    x = np.tile([0.3, 0.7, -0.2], (2, 1))
    tight = tasks.null12_apply(u, x, rtol=1e-9)
    loose = tasks.null12_apply(u, x, rtol=1e-3)
    np.testing.assert_allclose(tight[0], [0.0, 0.0, -0.2], atol=1e-9)        # both directions removed
    np.testing.assert_allclose(loose[0], [0.0, 0.7, -0.2], atol=1e-3)        # only along u ~ x


def test_formation_acceleration_barycenter_defaults_and_slot_errors():
    fr = path_frame(SpiralPath(), 20.0)
    off = np.array([[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]])
    rng = np.random.default_rng(7)
    p, v = rng.normal(size=(3, 3)) * 5.0, rng.normal(size=(3, 3))
    args = (p, v, off, fr, 0.7, 0.01, 0.25, 0.25, 0.5)
    default = tasks.formation_acceleration(*args)
    given = tasks.formation_acceleration(*args, p_b=p.mean(axis=0), pdot_b=v.mean(axis=0))
    np.testing.assert_array_equal(default.v2, given.v2)
    np.testing.assert_allclose(default.err_slots, p - p.mean(axis=0) - default.sigma_d, atol=1e-14)
    assert default.error_norm == pytest.approx(np.linalg.norm(default.err_slots))
    # the error rate is the derivative of the slot error along the motion (xi_dot 0.7)
    h = 1e-5
    ahead = tasks.formation_acceleration(p + v * h, v, off, path_frame(SpiralPath(), 20.0 + 0.7 * h),
                                         0.7, 0.01, 0.25, 0.25, 0.5)
    behind = tasks.formation_acceleration(p - v * h, v, off, path_frame(SpiralPath(), 20.0 - 0.7 * h),
                                          0.7, 0.01, 0.25, 0.25, 0.5)
    np.testing.assert_allclose(default.err_rate_slots, (ahead.err_slots - behind.err_slots) / (2 * h),
                               atol=1e-7)


def test_supervisor_reports_colav_pairs_as_integer_indices():
    cfg = MissionConfig(formation_offsets_path=[[0.0, 3.0, 0.0], [0.0, -3.0, 0.0]],
                        path={"type": "straight", "start": [0, 0, 10], "direction": [1, 0, 0]})
    out = NsbSupervisor(cfg).step([[0.0, 2.0, 10.0], [0.0, -2.0, 10.0]], np.zeros((2, 3)))
    assert out.colav_pairs.tolist() == [[0, 1]] and out.colav_pairs.dtype.kind == "i"


def test_coincident_vehicles_get_a_fixed_unit_direction_and_the_others_their_own():
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    pairs = tasks.find_colav_pairs(p, 10.0, np.ones(3, bool))
    assert pairs.as_array().tolist() == [[0, 1], [0, 2], [1, 2]]
    np.testing.assert_allclose(pairs.u, [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0]])
    np.testing.assert_allclose(pairs.dist, [0.0, 3.0, 3.0])


def _fallback_pinv(J, rtol):
    """The documented rank-revealing pseudo-inverse: eigenvalues of J J^T below rtol x the
    largest dropped."""
    lam, V = np.linalg.eigh(J @ J.T)
    keep = lam > rtol * lam[-1]
    return J.T @ (V[:, keep] / lam[keep]) @ V[:, keep].T


@pytest.mark.parametrize("G", [
    [[1.0, 0.5], [0.5, 0.25 + 1.5e-9]],          # cond_1 = 2.25 / 1.5e-9 = 1.5e9
    [[0.25 + 1.5e-9, 0.5], [0.5, 1.0]],          # the same, rows and columns swapped
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0 / 1.5e9]],   # three rows
])
def test_the_switch_to_the_rank_revealing_branch_is_at_cond_one_over_rtol(G):
    """cond_1(J J^T) = 1.5e9 > 1/rtol = 1e9: the rank-revealing branch (the small direction
    dropped), not the plain inverse of J J^T."""
    G = np.array(G)
    J = np.linalg.cholesky(G)
    assert np.linalg.norm(G, 1) * np.linalg.norm(np.linalg.inv(G), 1) == pytest.approx(1.5e9, rel=1e-3)
    got = tasks.pinv_rows(J, 1e-9)
    np.testing.assert_allclose(got, _fallback_pinv(J, 1e-9), atol=1e-6)
    assert np.linalg.norm(got) < 10.0 < np.linalg.norm(np.linalg.inv(J))


def test_read_only_marks_an_array_not_writeable():
    """(The shared no-pairs result is built with it at import time.)"""
    a = np.zeros(3)
    assert tasks._read_only(a) is a and not a.flags.writeable
    with pytest.raises(ValueError):
        a[0] = 1.0
