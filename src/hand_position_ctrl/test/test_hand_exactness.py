"""The input solve is an exact linearization: applying its tau to the model gives dx2/dt = mu."""

import numpy as np
import pytest

from auv_model.lauv import FleetState, rotation_matrices
from hand_position_ctrl.core import HandPositionController, hand_acceleration_ned, hand_state

RNG = np.random.default_rng(2024)


def _random_case(n, rng=RNG):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    nu_r = np.column_stack([rng.uniform(0.3, 2.0, n), rng.uniform(-0.3, 0.3, (n, 2))])
    omega = rng.uniform(-0.3, 0.3, (n, 3))
    mu = rng.uniform(-0.5, 0.5, (n, 3))
    return q, nu_r, omega, mu


def _oracle_dx2(R, nu_r, omega, nu_r_dot, omega_dot, h):
    """dx2/dt = R (S(omega)(nu_r + omega x L) + dnu_r/dt + domega/dt x L), by np.cross."""
    L = np.array([h, 0.0, 0.0])
    s = nu_r + np.cross(omega, L)
    body = np.cross(omega, s) + nu_r_dot + np.cross(omega_dot, L)
    return np.einsum("nij,nj->ni", R, body)


def _mismatch(model, ctrl, R, nu_r, omega, mu, tau):
    zd = model.zeta_dot(R, nu_r, omega, tau, ctrl.actuation)
    return np.abs(_oracle_dx2(R, nu_r, omega, zd[:, :3], zd[:, 3:], ctrl.h) - mu).max()


@pytest.mark.parametrize("actuation", ["moments", "fins"])
@pytest.mark.parametrize("h", [1.0, 0.5, 3.0])
def test_applied_tau_gives_commanded_hand_acceleration(nominal_model, actuation, h):
    ctrl = HandPositionController(nominal_model, h=h, actuation=actuation)
    q, nu_r, omega, mu = _random_case(200)
    R = rotation_matrices(q)
    tau = ctrl.compute(R, nu_r, omega, mu)
    assert tau.shape == (200, 3)
    assert _mismatch(nominal_model, ctrl, R, nu_r, omega, mu, tau) < 1e-12
    # the library's own monitor formula agrees with the oracle
    zd = nominal_model.zeta_dot(R, nu_r, omega, tau, actuation)
    np.testing.assert_allclose(hand_acceleration_ned(R, nu_r, omega, zd[:, :3], zd[:, 3:], h), mu, atol=1e-12)


@pytest.mark.parametrize("actuation", ["moments", "fins"])
def test_oracle_detects_wrong_solves(nominal_model, actuation):
    """The exactness check is sharp: a 1e-6 relative error in tau, or the paper's restoring sign, fail it."""
    ctrl = HandPositionController(nominal_model, h=1.0, actuation=actuation)
    q, nu_r, omega, mu = _random_case(200)
    R = rotation_matrices(q)
    tau = ctrl.compute(R, nu_r, omega, mu)
    assert _mismatch(nominal_model, ctrl, R, nu_r, omega, mu, tau * (1 + 1e-6)) > 1e-9
    # wrong-sign restoring term: solve with n - 2 g instead of n
    n_wrong = nominal_model.coriolis_damping_restoring(R, nu_r, omega) - 2 * nominal_model.restoring_body(R)
    a = np.einsum("nji,nj->ni", R, mu) - np.cross(omega, nu_r + np.cross(omega, [1.0, 0.0, 0.0]))
    tau_wrong = (a + n_wrong @ (ctrl.P @ nominal_model.M_inv).T) @ ctrl.A_inv.T
    assert _mismatch(nominal_model, ctrl, R, nu_r, omega, mu, tau_wrong) > 1e-3
    # and the correct formula written out the same way reproduces compute()
    n_ok = nominal_model.coriolis_damping_restoring(R, nu_r, omega)
    np.testing.assert_allclose((a + n_ok @ (ctrl.P @ nominal_model.M_inv).T) @ ctrl.A_inv.T, tau, atol=1e-12)


def test_single_vehicle_shapes(nominal_model):
    ctrl = HandPositionController(nominal_model)
    q, nu_r, omega, mu = _random_case(1)
    tau = ctrl.compute(rotation_matrices(q)[0], nu_r[0], omega[0], mu[0])
    assert tau.shape == (1, 3)
    tau_n = ctrl.compute(rotation_matrices(q), nu_r, omega, mu)
    np.testing.assert_allclose(tau, tau_n, rtol=0, atol=0)


def _x1_x2(state, h):
    return hand_state(state.R_ned_body(), state.eta_ned, state.nu_r_body, state.omega_body, h)


@pytest.mark.parametrize("actuation", ["moments", "fins"])
def test_exact_with_current_along_the_integrated_model(nominal_model, actuation):
    """With V_c != 0 the solve needs the water-relative nu_r: integrate the model (RK4, held tau) one step
    forward and one back and difference x2 = R (nu_r + omega x L): the centred difference equals mu to
    O(dt^2); dx1/dt equals x2 + V_c. Solving with the ground velocity instead fails the check."""
    v_c = np.array([0.0, 0.25, 0.05])
    h, dt = 1.0, 1e-4
    ctrl = HandPositionController(nominal_model, h=h, actuation=actuation)
    q, nu_r, omega, mu = _random_case(50)
    s = FleetState(RNG.normal(size=(50, 3)) * 10, q, nu_r, omega)
    R = s.R_ned_body()

    def fd(tau):
        fwd = nominal_model.rk4_step(s, tau, dt, current_ned=v_c, actuation=actuation)
        bwd = nominal_model.rk4_step(s, tau, -dt, current_ned=v_c, actuation=actuation)
        (x1f, x2f), (x1b, x2b) = _x1_x2(fwd, h), _x1_x2(bwd, h)
        return (x1f - x1b) / (2 * dt), (x2f - x2b) / (2 * dt)

    tau = ctrl.compute(R, s.nu_r_body, s.omega_body, mu)
    dx1, dx2 = fd(tau)
    _, x2 = _x1_x2(s, h)
    np.testing.assert_allclose(dx2, mu, atol=1e-6)
    np.testing.assert_allclose(dx1, x2 + v_c, atol=1e-7)
    # wrong: feeding the ground-referenced body velocity nu = nu_r + R^T V_c to the solve
    nu_ground = s.nu_r_body + np.einsum("nji,j->ni", R, v_c)
    _, dx2_wrong = fd(ctrl.compute(R, nu_ground, s.omega_body, mu))
    assert np.abs(dx2_wrong - mu).max() > 1e-2
