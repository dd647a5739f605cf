"""Analytic time derivatives (xi_ddot, p_b^p rate, sigma_d2 and its derivatives,
dv_LOS/dt) against central finite differences along a trajectory, every path type."""
import numpy as np
import pytest

from _traj import Trajectory
from nsb_controller import tasks
from test_paths import PATHS

OFFSETS = np.array([[0, 10, 5], [0, -10, 5], [0, 0, -10]], float)

# (name, offset of p_b(0) from the path in the path frame, velocity, sinusoid amplitude)
CASES = [
    ("on_path", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ("lateral_error", [2.0, -12.0, 4.0], [0.8, 0.3, -0.1], [0.5, 0.4, 0.2]),
    ("behind_far", [-30.0, 25.0, -18.0], [1.2, -0.5, 0.3], [1.0, 0.0, 0.6]),
    ("ahead_vertical", [8.0, 0.5, 20.0], [0.2, 0.1, -0.9], [0.0, 1.5, 0.1]),
]
XI0 = {"ellipse": 1.0, "ellipse_reverse": 2.5, "helix_up": 0.4, "helix_down_rev": 3.0}
DELTA = 2e-3       # FD step [s] (= 4 RK4 steps of the trajectory)
H = 5e-4


def _fd(traj, fn, k):
    j = int(round(DELTA / traj.h))
    f_m, f_0, f_p = fn(traj.state(k - j)), fn(traj.state(k)), fn(traj.state(k + j))
    return (f_p - f_m) / (2 * DELTA), (f_p - 2 * f_0 + f_m) / DELTA**2


_CACHE = {}


def _traj(path_name, case):
    key = (path_name, case[0])
    if key not in _CACHE:
        _, off, vel, amp = case
        _CACHE[key] = Trajectory(PATHS[path_name], XI0.get(path_name, 5.0), off, vel, amp,
                                 t_end=2 * DELTA, h=H)
    return _CACHE[key]


@pytest.fixture(scope="module", params=sorted(PATHS))
def path_name(request):
    return request.param


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_xi_ddot_and_path_error_rate(path_name, case):
    traj = _traj(path_name, case)
    k = len(traj.ts) // 2
    s = traj.state(k)
    d_xid, _ = _fd(traj, lambda st: np.array([st["xi_dot"]]), k)
    assert s["xi_ddot"] == pytest.approx(d_xid[0], rel=1e-5, abs=1e-7)
    d_e, _ = _fd(traj, lambda st: st["e"], k)
    np.testing.assert_allclose(s["e_dot"], d_e, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_sigma_d2_first_and_second_derivative(path_name, case):
    traj = _traj(path_name, case)
    k = len(traj.ts) // 2
    s = traj.state(k)

    def sd(st):
        return tasks.formation_desired(st["fr"], OFFSETS, st["xi_dot"], st["xi_ddot"])[0]

    _, sd_dot, sd_ddot = tasks.formation_desired(s["fr"], OFFSETS, s["xi_dot"], s["xi_ddot"])
    d1, d2 = _fd(traj, sd, k)
    scale = max(1.0, float(np.abs(sd_ddot).max()))
    np.testing.assert_allclose(sd_dot, d1, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(sd_ddot, d2, atol=2e-5 * scale)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("vz_limit", [None, 0.05])
def test_los_velocity_derivative(path_name, case, vz_limit):
    traj = _traj(path_name, case)
    k = len(traj.ts) // 2

    def vlos(st, with_rate=False):
        v, dv = tasks.los_velocity(st["fr"], st["e"], st["e_dot"], st["xi_dot"], 1.0, 15.0)
        if vz_limit is not None:
            v[2], slope = tasks.soft_limit(float(v[2]), vz_limit)
            dv[2] *= slope
        return (v, dv) if with_rate else v

    v, dv = vlos(traj.state(k), True)
    d1, _ = _fd(traj, vlos, k)
    np.testing.assert_allclose(dv, d1, rtol=1e-5, atol=1e-7)
    assert np.linalg.norm(v) <= 1.0 + 1e-12            # ||v_LOS|| = U_LOS before limiting
    if vz_limit is not None:
        assert abs(v[2]) <= vz_limit


def test_los_velocity_magnitude_and_direction_on_path():
    from nsb_controller.paths import path_frame
    path = PATHS["spiral_paper"]
    fr = path_frame(path, 30.0)
    v, _ = tasks.los_velocity(fr, np.zeros(3), np.zeros(3), 0.0, 1.3, 15.0)
    np.testing.assert_allclose(v, 1.3 * fr.R[:, 0])     # on the path: along the tangent


def test_soft_limit_is_c1_and_bounded():
    lim = 0.4
    xs = np.linspace(-2, 2, 4001)
    vals = np.array([tasks.soft_limit(x, lim)[0] for x in xs])
    slopes = np.array([tasks.soft_limit(x, lim)[1] for x in xs])
    assert np.all(np.abs(vals) <= lim)
    np.testing.assert_allclose(np.gradient(vals, xs)[1:-1], slopes[1:-1], atol=2e-3)
    assert tasks.soft_limit(0.2, lim) == (0.2, 1.0)     # identity below the knee
