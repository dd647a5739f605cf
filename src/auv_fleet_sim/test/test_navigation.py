"""The navigation model without ROS: NavigationConfig, DeadReckoning, navigation_rng.

Expected values come from the model's equations worked by hand for a straight, level course at
constant speed (the truth is then eta(t) = eta0 + U t (cos psi, sin psi, 0)): a scale error s gives
an along-track drift s * distance, a heading bias b the displacement turned by b, white velocity
noise a random walk whose variance per axis after k trapezoidal steps is sigma^2 T^2 (k - 1/2); the
statistical checks use chi-square bounds at a two-sided 1e-4 level over many vehicles at once."""
import math

import numpy as np
import pytest
from scipy import stats

from auv_fleet_sim.navigation import (NAVIGATION_FIELDS, NS_PER_S, DeadReckoning, NavigationConfig,
                                      navigation_rng)
from auv_model.lauv import euler_from_quat, quat_from_euler

T_S = 0.1
T_NS = int(T_S * NS_PER_S)
ALPHA = 1e-4


def course(n, k, yaw=0.0, speed=1.0, depth=10.0):
    """The true odometry of n vehicles on a straight level course at step k (stamp, eta, q, nu, omega)."""
    t_s = k * T_S
    eta = np.tile([speed * t_s * math.cos(yaw), speed * t_s * math.sin(yaw), depth], (n, 1))
    eta[:, 1] += 20.0 * np.arange(n)
    q = np.tile(quat_from_euler(0.0, 0.0, yaw), (n, 1))
    return k * T_NS, eta, q, np.tile([speed, 0.0, 0.0], (n, 1)), np.zeros((n, 3))


def fly(config, n, steps, seed=1, yaw=0.0, speed=1.0):
    """Every step's (truth eta, estimate) over ``steps`` steps: arrays (steps, n, 3) and the estimates."""
    nav = DeadReckoning(config, n, navigation_rng(seed), T_S)
    truth, estimate = [], []
    for k in range(steps):
        t_ns, eta, q, nu, omega = course(n, k, yaw, speed)
        out = nav.step(t_ns, eta, q, nu, omega)
        truth.append(eta)
        estimate.append(out)
    return np.array(truth), estimate


def horizontal_errors(truth, estimate, k):
    return estimate[k][0][:, :2] - truth[k][:, :2]


def assert_variance(samples, variance):
    """The samples (any shape, zero mean) have this variance: chi-square bound on their sum of squares."""
    x = np.ravel(samples)
    statistic = float(np.sum(x ** 2) / variance)
    low, high = stats.chi2.ppf([ALPHA / 2, 1 - ALPHA / 2], x.size)
    assert low < statistic < high, (statistic, low, high, x.size)


def test_ideal_returns_its_inputs_and_draws_nothing():
    rng = navigation_rng(3)
    before = rng.bit_generator.state
    nav = DeadReckoning(NavigationConfig(), 2, rng, T_S)
    arrays = course(2, 0)
    out = nav.step(*arrays)
    assert all(a is b for a, b in zip(out, arrays[1:]))
    assert rng.bit_generator.state == before


def test_white_velocity_noise_is_a_random_walk_of_the_configured_size():
    sigma, n = 0.3, 4000
    truth, estimate = fly(NavigationConfig(mode='dead_reckoning', velocity_noise_mps=sigma), n, 101)
    for k in (1, 25, 100):
        assert_variance(horizontal_errors(truth, estimate, k), (sigma * T_S) ** 2 * (k - 0.5))
    # and the reported body velocity carries the same per-sample noise
    assert_variance(estimate[50][2] - np.array([1.0, 0.0, 0.0]), sigma ** 2)


def test_scale_error_drifts_along_track_by_scale_times_distance():
    scale, yaw, steps = 0.002, 0.7, 1001        # 100 s at 1 m/s: 100 m
    truth, estimate = fly(NavigationConfig(mode='dead_reckoning', velocity_scale_error=scale), 2, steps, yaw=yaw)
    error = horizontal_errors(truth, estimate, steps - 1)
    along = np.array([math.cos(yaw), math.sin(yaw)])
    np.testing.assert_allclose(error, np.tile(scale * 100.0 * along, (2, 1)), atol=1e-9)
    np.testing.assert_allclose(estimate[-1][2][:, 0], 1.0 + scale, rtol=0, atol=1e-15)


def test_heading_bias_turns_the_track_cross_track_drift_distance_sin_bias():
    bias, yaw, steps = 0.01, -2.0, 1001
    truth, estimate = fly(NavigationConfig(mode='dead_reckoning', heading_bias_rad=bias), 1, steps, yaw=yaw)
    error = horizontal_errors(truth, estimate, steps - 1)[0]
    along, right = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    assert error @ right == pytest.approx(100.0 * math.sin(bias), rel=1e-9)      # to starboard: psi grows
    assert error @ along == pytest.approx(100.0 * (math.cos(bias) - 1.0), abs=1e-9)
    _, _, yaw_est = euler_from_quat(estimate[-1][1])
    assert yaw_est[0] == pytest.approx(yaw + bias, abs=1e-12)


def test_attitude_depth_and_rate_noise_have_their_configured_spread():
    config = NavigationConfig(mode='dead_reckoning', attitude_noise_rad=0.02, heading_noise_rad=0.01,
                              depth_noise_m=0.3, rate_noise_radps=0.005)
    truth, estimate = fly(config, 3000, 2, yaw=0.3)
    eta, q, _, omega = estimate[1]
    roll, pitch, yaw = euler_from_quat(q)
    assert_variance(np.column_stack((roll, pitch)), 0.02 ** 2)
    assert_variance(yaw - 0.3, 0.01 ** 2)
    assert_variance(eta[:, 2] - truth[1][:, 2], 0.3 ** 2)
    assert_variance(omega, 0.005 ** 2)


def test_a_fix_resets_the_error_to_the_fix_accuracy():
    accuracy, n = 0.4, 3000
    config = NavigationConfig(mode='dead_reckoning', velocity_noise_mps=1.0, fix_period_s=5.0, fix_accuracy_m=accuracy)
    truth, estimate = fly(config, n, 101)
    assert_variance(horizontal_errors(truth, estimate, 49), (1.0 * T_S) ** 2 * 48.5)     # before: the walk
    assert_variance(horizontal_errors(truth, estimate, 50), accuracy ** 2)              # at the fix
    assert_variance(horizontal_errors(truth, estimate, 100), accuracy ** 2)             # and the next one


def test_a_delayed_fix_removes_the_error_it_measured_when_it_arrives():
    bias = 0.02                                     # deterministic drift; exact fixes
    drift_only = NavigationConfig(mode='dead_reckoning', heading_bias_rad=bias)
    with_fixes = NavigationConfig(mode='dead_reckoning', heading_bias_rad=bias, fix_period_s=10.0, fix_delay_s=2.0)
    truth, free = fly(drift_only, 1, 201)
    _, fixed = fly(with_fixes, 1, 201)
    err_free = [horizontal_errors(truth, free, k)[0] for k in range(201)]
    err_fixed = [horizontal_errors(truth, fixed, k)[0] for k in range(201)]
    for k in range(120):                           # measured at 10 s, not used before 12 s
        np.testing.assert_allclose(err_fixed[k], err_free[k], atol=1e-12)
    np.testing.assert_allclose(err_fixed[120], err_free[120] - err_free[100], atol=1e-12)
    # the second fix (20 s) is applied at 22 s: beyond the run; the error stays the drift since 10 s
    np.testing.assert_allclose(err_fixed[200], err_free[200] - err_free[100], atol=1e-12)


def largest_step(err):
    return np.linalg.norm(np.diff(err, axis=0), axis=1).max()


def test_a_blended_fix_moves_the_estimate_smoothly_to_where_the_jump_would_put_it():
    bias, tau = 0.02, 1.5                           # deterministic drift; exact fixes at 10 s, used at once
    jump = NavigationConfig(mode='dead_reckoning', heading_bias_rad=bias, fix_period_s=10.0)
    blend = NavigationConfig(mode='dead_reckoning', heading_bias_rad=bias, fix_period_s=10.0, fix_blend_s=tau)
    truth, jumped = fly(jump, 1, 181)
    _, blended = fly(blend, 1, 181)
    err_jump = np.array([horizontal_errors(truth, jumped, k)[0] for k in range(181)])
    err_blend = np.array([horizontal_errors(truth, blended, k)[0] for k in range(181)])
    np.testing.assert_allclose(err_blend[:100], err_jump[:100], atol=1e-12)      # the same before the fix
    correction = err_blend[100] - err_jump[100]                                   # still outstanding at 10 s
    for k in range(101, 181):                       # the outstanding part decays by exp(-T / tau) per step
        np.testing.assert_allclose(err_blend[k] - err_jump[k], correction * math.exp(-(k - 100) * T_S / tau),
                                   rtol=1e-9, atol=1e-12)
    assert largest_step(err_blend[95:110]) < 0.1 * largest_step(err_jump[95:110])   # no jump


def test_a_seed_gives_one_mission():
    config = NavigationConfig(mode='dead_reckoning', velocity_noise_mps=0.1, heading_noise_rad=0.01,
                              fix_period_s=1.0, fix_accuracy_m=1.0)
    one, two, other = (fly(config, 3, 30, seed=s)[1] for s in (7, 7, 8))
    for a, b in zip(one[-1], two[-1]):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(one[-1][0], other[-1][0])


def test_the_navigation_stream_is_not_the_seeds_own():
    assert navigation_rng(5).standard_normal() != np.random.default_rng(5).standard_normal()
    assert navigation_rng(5).standard_normal() == navigation_rng(5).standard_normal()


@pytest.mark.parametrize('field, value', [('velocity_noise_mps', -0.1), ('velocity_scale_error', 0.5),
                                          ('heading_noise_rad', math.nan), ('fix_delay_s', -1.0),
                                          ('fix_accuracy_m', 'x')])
def test_an_invalid_figure_names_its_field(field, value):
    with pytest.raises(ValueError, match=f'^{field}: '):
        NavigationConfig(mode='dead_reckoning', **{field: value})


def test_an_unknown_mode_and_a_bad_parameter_name_the_field():
    with pytest.raises(ValueError, match='^mode: '):
        NavigationConfig(mode='gps')
    values = {f'navigation.{name}': default for name, (default, *_) in NAVIGATION_FIELDS.items()}
    values['navigation.mode'] = 'dead_reckoning'
    assert NavigationConfig.from_parameters(values).mode == 'dead_reckoning'
    values['navigation.depth_noise_m'] = 100.0
    with pytest.raises(ValueError, match=r'^parameter navigation\.depth_noise_m: '):
        NavigationConfig.from_parameters(values)


def test_steps_must_move_forward_by_whole_periods():
    nav = DeadReckoning(NavigationConfig(mode='dead_reckoning'), 1, navigation_rng(0), T_S)
    nav.step(*course(1, 0))
    with pytest.raises(ValueError, match='not a whole number of state periods'):
        nav.step(*course(1, 0))
    nav.step(*course(1, 3))                         # a skipped sample: integrated over 3 periods
