"""Hand-point kinematics (eq. (16)) against independent oracles: np.cross, and R from first principles."""
import numpy as np
import pytest

from auv_model.kinematics import hand_point_and_velocity, omega_cross_hand_matrix
from auv_model.lauv import rotation_matrices


@pytest.mark.parametrize('h', [0.0, 0.35, 1.0, 2.5])
def test_omega_cross_hand_matrix_is_the_cross_product_with_the_hand_lever(h):
    omega = np.random.default_rng(3).normal(size=(20, 3))
    np.testing.assert_array_equal(omega @ omega_cross_hand_matrix(h), np.cross(omega, [h, 0.0, 0.0]) + 0.0)
    assert not omega_cross_hand_matrix(h).flags.writeable


def test_hand_point_and_velocity_is_eta_plus_r_l_and_r_times_nu_plus_omega_cross_l():
    rng = np.random.default_rng(8)
    n, h = 7, 0.8
    R = rotation_matrices(rng.normal(size=(n, 4)))
    eta, nu, omega = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    x1, x1_dot = hand_point_and_velocity(R, eta, nu, omega, h)
    for i in range(n):
        lever = np.array([h, 0.0, 0.0])
        np.testing.assert_allclose(x1[i], eta[i] + R[i] @ lever, atol=1e-14)
        np.testing.assert_allclose(x1_dot[i], R[i] @ (nu[i] + np.cross(omega[i], lever)), atol=1e-14)
        one = hand_point_and_velocity(R[i:i + 1], eta[i:i + 1], nu[i:i + 1], omega[i:i + 1], h)
        assert np.array_equal(one[0][0], x1[i]) and np.array_equal(one[1][0], x1_dot[i])   # batch-independent
