"""Time-domain behaviour of the LAUV model: rest, trim speed, current, energy, RK4 order, frames."""

import numpy as np
import pytest

from auv_model.lauv import FleetState, LauvModel, euler_from_quat, quat_from_euler, rotation_matrices

CURRENT = np.array([0.0, 0.25, 0.05])     # docs/DESIGN.md section 5.1 scenario current (NED, m/s)


def _disturbed_state(n=1):
    return FleetState.from_euler(np.zeros((n, 3)), roll=np.radians(20.0), pitch=np.radians(15.0), yaw=0.3,
                                 nu_r_body=[1.0, 0.2, 0.1], omega_body=[0.3, 0.1, -0.2])


@pytest.mark.parametrize("which", ["nominal_params", "vsim_params"])
def test_unforced_vehicle_comes_to_rest_upright(request, which):
    """Zero input, zero current: damping stops it and the restoring moment levels it (CG below CB).

    Slowest mode is pitch (overdamped: W z_gb / |M_q| ~ 0.18 1/s) and surge (19 kg / 2.4 ~ 8 s); roll
    (K_p = -0.3, I_x = 0.04) is lightly damped but fast, so 120 s is ample.
    """
    model = LauvModel(request.getfixturevalue(which))
    s = _disturbed_state()
    s = model.rk4_substeps(s, [0.0, 0.0, 0.0], 0.01, 12000)
    roll, pitch, _ = euler_from_quat(s.q_ned_body)
    assert abs(roll[0]) < np.radians(0.1)
    assert np.abs(s.omega_body).max() < 1e-4
    if which == "nominal_params":
        assert abs(pitch[0]) < np.radians(0.1)
        assert np.abs(s.zeta_r_body()).max() < 1e-4
    else:
        # VSIM is ~2 N buoyant: it ends in a steady upward glide; the flipped cross damping M_w w
        # balances the restoring moment at a small nose-up pitch (measured ~4.7 deg).
        d = model.state_derivative(s, [0.0, 0.0, 0.0])
        assert np.abs(np.hstack([d.nu_r_dot_body, d.omega_dot_body])).max() < 1e-6
        assert model.ground_velocity_ned(s)[0, 2] < -0.05
        assert 0.0 < pitch[0] < np.radians(10.0)


def test_constant_thrust_settles_at_trim_speed(model):
    """Level start, constant T = 2, 5, 8 N (three vehicles at once): surge settles where
    2.4 U + 2.4 U^2 = T (docs/DESIGN.md section 2.5) within 2 %, and the vehicle stays straight and level."""
    thrust = np.array([2.0, 5.0, 8.0])
    s = FleetState.from_euler(np.zeros((3, 3)))
    tau = np.column_stack([thrust, np.zeros(3), np.zeros(3)])
    s = model.rk4_substeps(s, tau, 0.01, 6000)
    u_trim = (-2.4 + np.sqrt(2.4 ** 2 + 4 * 2.4 * thrust)) / (2 * 2.4)
    assert np.all(np.abs(s.nu_r_body[:, 0] - u_trim) < 0.02 * u_trim), (s.nu_r_body[:, 0], u_trim)
    assert np.abs(s.zeta_r_body()[:, 1:]).max() < 1e-4


def test_vehicle_at_rest_in_water_drifts_with_current(model):
    s0 = FleetState.from_euler([[0.0, 0.0, 5.0]], yaw=0.7)
    s = model.rk4_substeps(s0, [0.0, 0.0, 0.0], 0.01, 2000, current_ned=CURRENT)
    np.testing.assert_allclose(s.nu_r_body, 0.0, atol=1e-12)
    np.testing.assert_allclose(model.ground_velocity_ned(s, CURRENT), CURRENT[None], atol=1e-12)
    np.testing.assert_allclose(s.eta_ned - s0.eta_ned, 20.0 * CURRENT[None], atol=1e-9)


def test_current_adds_to_ground_velocity(model):
    s0 = FleetState.from_euler([[0.0, 0.0, 0.0]], yaw=0.0, nu_r_body=[1.0, 0.0, 0.0])
    d0 = model.state_derivative(s0, [2.4 * 2, 0.0, 0.0])             # trim thrust at 1 m/s
    d1 = model.state_derivative(s0, [2.4 * 2, 0.0, 0.0], current_ned=CURRENT)
    np.testing.assert_allclose(d1.eta_dot_ned - d0.eta_dot_ned, CURRENT[None], atol=1e-15)
    np.testing.assert_array_equal(d1.nu_r_dot_body, d0.nu_r_dot_body)   # current does not enter kinetics
    np.testing.assert_allclose(d0.nu_r_dot_body, 0.0, atol=1e-15)


@pytest.mark.parametrize("which,current", [("nominal_params", CURRENT), ("vsim_params", [0.0, 0.25, 0.0])])
def test_energy_does_not_grow_without_input(request, which, current):
    """Kinetic (relative) + restoring potential is non-increasing along an unforced trajectory.

    For W != B the potential has a -(W - B) z term, which a vertical current would pump, so the buoyant
    VSIM case uses a horizontal current.
    """
    model = LauvModel(request.getfixturevalue(which))
    s = _disturbed_state()
    e = [model.kinetic_energy(s)[0] + model.potential_energy(s)[0]]
    for _ in range(600):
        s = model.rk4_substeps(s, [0.0, 0.0, 0.0], 0.01, 10, current_ned=current)
        e.append(model.kinetic_energy(s)[0] + model.potential_energy(s)[0])
    e = np.array(e)
    assert np.diff(e).max() <= 1e-9 * e[0]
    assert e[-1] < 0.1 * e[0] if which == "nominal_params" else e[-1] < e[0]


def test_stability_checks_detect_cg_above_cb(nominal_params):
    """The rest/energy checks above can fail: with the CG above the CB (z_gb < 0, a parameter set that
    load_params rejects, built here directly) the same model tips over and the tilt energy grows."""
    import dataclasses

    model = LauvModel(dataclasses.replace(nominal_params, z_gb_m=-0.01, z_g_m=-0.01))
    s = FleetState.from_euler([0.0, 0.0, 0.0], roll=0.05)
    s = model.rk4_substeps(s, [0.0, 0.0, 0.0], 0.01, 1000)
    roll, _, _ = euler_from_quat(s.q_ned_body)
    assert abs(roll[0]) > 1.0                             # it falls over


def test_rk4_is_fourth_order(model):
    """Errors at dt, dt/2, dt/4 against a tiny-dt reference shrink by ~16 each halving."""
    s0 = FleetState.from_euler([0.0, 0.0, 0.0], roll=0.3, pitch=0.2, yaw=0.1,
                               nu_r_body=[1.2, 0.1, 0.1], omega_body=[0.2, 0.1, 0.1])
    tau, t_end = [6.0, 1.0, 0.8], 2.0
    ref = model.rk4_substeps(s0, tau, t_end / 4000, 4000, current_ned=CURRENT).to_array()
    err = []
    for steps in (40, 80, 160):                            # dt = 0.05, 0.025, 0.0125
        x = model.rk4_substeps(s0, tau, t_end / steps, steps, current_ned=CURRENT).to_array()
        err.append(np.abs(x - ref).max())
    ratios = np.array(err[:-1]) / np.array(err[1:])
    assert np.all((ratios > 12) & (ratios < 20)), ratios


def test_fleet_equals_vehicles_alone(model):
    rng = np.random.default_rng(3)
    n = 7
    q = rng.normal(size=(n, 4))
    s = FleetState(rng.normal(size=(n, 3)) * 10, q / np.linalg.norm(q, axis=1, keepdims=True),
                   rng.uniform(-0.3, 0.3, (n, 3)) + [1.0, 0, 0], rng.uniform(-0.2, 0.2, (n, 3)))
    tau = np.column_stack([rng.uniform(0, 10, n), rng.uniform(-2, 2, (n, 2))])
    fleet = model.rk4_substeps(s, tau, 0.01, 200, current_ned=CURRENT, actuation="fins").to_array()
    for k in range(n):
        alone = FleetState.from_array(s.to_array()[k:k + 1])
        xk = model.rk4_substeps(alone, tau[k:k + 1], 0.01, 200, current_ned=CURRENT, actuation="fins").to_array()
        np.testing.assert_allclose(fleet[k:k + 1], xk, rtol=1e-14, atol=1e-14)


def test_quaternion_stays_unit(model):
    s = _disturbed_state(3)
    s = model.rk4_substeps(s, [[5.0, 2.0, -2.0]] * 3, 0.01, 3000)
    np.testing.assert_allclose(np.linalg.norm(s.q_ned_body, axis=1), 1.0, atol=1e-14)
    R = s.R_ned_body()
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), (3, 3, 3)),
                               atol=1e-14)


def test_frames_heading_east_moves_east(model):
    s0 = FleetState.from_euler([0.0, 0.0, 0.0], yaw=np.pi / 2, nu_r_body=[1.0, 0.0, 0.0])
    s = model.rk4_substeps(s0, [4.8, 0.0, 0.0], 0.01, 100)          # trim thrust for 1 m/s
    np.testing.assert_allclose(s.eta_ned[0], [0.0, 1.0, 0.0], atol=1e-9)
    # nose up (positive pitch in NED/FRD) climbs: z decreases
    s0 = FleetState.from_euler([0.0, 0.0, 0.0], pitch=np.radians(30), nu_r_body=[1.0, 0.0, 0.0])
    assert model.state_derivative(s0, [0.0, 0.0, 0.0]).eta_dot_ned[0, 2] == pytest.approx(-0.5)
    # positive yaw rate turns toward starboard: heading increases
    s0 = FleetState.from_euler([0.0, 0.0, 0.0], omega_body=[0.0, 0.0, 0.1])
    s = model.rk4_substeps(s0, [0.0, 0.0, 0.0], 0.01, 10)
    assert euler_from_quat(s.q_ned_body)[2][0] > 0


def test_quaternion_euler_round_trip():
    rng = np.random.default_rng(11)
    roll, pitch, yaw = rng.uniform(-3, 3, 100), rng.uniform(-1.5, 1.5, 100), rng.uniform(-3, 3, 100)
    q = quat_from_euler(roll, pitch, yaw)
    r2, p2, y2 = euler_from_quat(q)
    np.testing.assert_allclose(np.column_stack([r2, p2, y2]), np.column_stack([roll, pitch, yaw]), atol=1e-12)
    # R = Rz Ry Rx
    c, s = np.cos, np.sin
    k = 5
    rz = np.array([[c(yaw[k]), -s(yaw[k]), 0], [s(yaw[k]), c(yaw[k]), 0], [0, 0, 1]])
    ry = np.array([[c(pitch[k]), 0, s(pitch[k])], [0, 1, 0], [-s(pitch[k]), 0, c(pitch[k])]])
    rx = np.array([[1, 0, 0], [0, c(roll[k]), -s(roll[k])], [0, s(roll[k]), c(roll[k])]])
    np.testing.assert_allclose(rotation_matrices(q[k])[0], rz @ ry @ rx, atol=1e-14)


def test_derivative_shapes_and_kinetic_energy(model):
    s = _disturbed_state(4)
    d = model.state_derivative(s, [1.0, 0.0, 0.0])
    assert d.eta_dot_ned.shape == (4, 3) and d.q_dot.shape == (4, 4)
    assert d.nu_r_dot_body.shape == (4, 3) and d.omega_dot_body.shape == (4, 3)
    z = s.zeta_r_body()[0]
    assert model.kinetic_energy(s)[0] == pytest.approx(0.5 * z @ model.M @ z)
    zd = model.zeta_dot(s.R_ned_body(), s.nu_r_body, s.omega_body, [[1.0, 0.0, 0.0]] * 4)
    np.testing.assert_allclose(zd, np.hstack([d.nu_r_dot_body, d.omega_dot_body]), rtol=1e-13, atol=1e-15)


def test_rotation_needs_no_unit_quaternion_and_rows_do_not_depend_on_the_batch():
    """R(q) divides by |q|^2: a scaled quaternion gives the same orthogonal matrix (the controller and
    the supervisor pass the odometry's q as it comes); one vehicle's R is the same bits alone or in
    a fleet (a node computes one vehicle, the closed loop and the simulator many)."""
    rng = np.random.default_rng(5)
    q = rng.normal(size=(40, 4))
    unit = q / np.linalg.norm(q, axis=1, keepdims=True)
    r = rotation_matrices(q * rng.uniform(0.5, 3.0, (40, 1)))
    np.testing.assert_allclose(r, rotation_matrices(unit), atol=1e-15)
    np.testing.assert_allclose(np.einsum("nki,nkj->nij", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-14)
    for i in (0, 17, 39):
        assert np.array_equal(rotation_matrices(q[i])[0], rotation_matrices(q)[i])
