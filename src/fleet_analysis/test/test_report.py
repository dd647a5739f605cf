"""Metrics and figures from the synthetic bag of test/synthetic_bag.py, whose every value is known in
closed form (its docstring lists them)."""
import json
import math

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from fleet_analysis import report
from fleet_analysis.report import compute_metrics, load_mission, write_report
from fleet_analysis.theorem4_report import SHIPPED_SCENARIOS
from synthetic_bag import (  # the bag and what it is built from: a workspace test helper (test/)
    DT, N, RTF, VEHICLES, write_synthetic_bag)


@pytest.fixture(scope='module')
def typestore():
    from fleet_analysis.typestore import default_typestore
    return default_typestore()


@pytest.fixture(scope='module')
def synthetic_bag(typestore, tmp_path_factory):
    return write_synthetic_bag(typestore, tmp_path_factory.mktemp('synthetic') / 'bag')


@pytest.fixture(scope='module')
def metrics(synthetic_bag):
    return compute_metrics(load_mission(synthetic_bag), d_colav_m=4.0, exit_reason='time limit')


# --------------------------------------------------------------------------------------

def test_loads_the_series(synthetic_bag):
    data = load_mission(synthetic_bag)
    assert data.vehicles == VEHICLES
    v = data.vehicle['auv0']
    assert len(v.t) == N and v.t[-1] == pytest.approx(120.0)
    np.testing.assert_allclose(v.position[400], [80.0, 0.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(v.hand_position[400], [81.0, 0.5, 3.0], atol=1e-9)
    assert v.saturated.shape == (N, 3) and v.saturated[:50, 0].all() and not v.saturated[50:, 0].any()
    assert len(data.status) == N and data.status.vehicle_names == VEHICLES
    assert data.storage == 'mcap'
    assert data.custom_data['scenario'] == 'synthetic'
    ship = data.obstacles['ship']
    assert len(ship.stamp) == 2
    np.testing.assert_allclose(ship.position_at(20.0), [50.0, 30.0, 0.0])   # moving
    np.testing.assert_allclose(ship.position_at(100.0), [70.0, 30.0, 0.0])  # stopped at 60 s
    assert data.path.shape == (31, 3)
    assert data.message_counts['/clock'] == N


def test_identification_and_time(metrics):
    assert metrics['scenario'] == 'synthetic'       # from the bag's custom_data
    assert metrics['exit_reason'] == 'time limit'
    assert metrics['vehicles'] == VEHICLES
    assert metrics['sim_time_s'] == pytest.approx(120.0)
    assert metrics['wall_time_s'] == pytest.approx(1.0 + 120.0 / RTF)
    assert metrics['real_time_factor'] == pytest.approx(RTF)
    assert metrics['missing_topics'] == []


def test_formation_and_path(metrics):
    assert metrics['formation_error_final_supervisor_m'] == pytest.approx(5.0 * math.exp(-6.0))
    assert metrics['formation_error_max_m'] == pytest.approx(5.0)
    assert metrics['formation_error_max_after_30s_m'] == pytest.approx(5.0 * math.exp(-1.5))
    assert metrics['path_error_final_supervisor_m'] == pytest.approx(0.25)
    # without the scenario nothing is recomputed, and the report says so
    assert metrics['formation_error_final_m'] is None and metrics['path_error_final_m'] is None
    assert metrics['judge'] is None and metrics['judge_agreement'] is None
    assert any('no scenario' in note for note in metrics['notes'])
    assert metrics['path_error_max_m'] == pytest.approx(2.0)
    assert metrics['xi_final'] == pytest.approx(120.0)
    assert metrics['min_inter_vehicle_distance_status_m'] == pytest.approx(3.5)
    assert metrics['stale_vehicles'] == ['auv2'] and metrics['rejected_messages'] == 3


def test_inter_vehicle_distance(metrics):
    assert metrics['min_inter_vehicle_distance_m'] == pytest.approx(3.0)
    assert metrics['min_inter_vehicle_distance_pair'] == ['auv0', 'auv1']
    assert metrics['min_inter_vehicle_distance_time_s'] == pytest.approx(80.0)
    assert metrics['min_inter_vehicle_distance_body_m'] == pytest.approx(3.0)
    per_pair = metrics['min_inter_vehicle_distance_per_pair_m']
    assert per_pair['auv1-auv2'] == pytest.approx(20.0)
    assert per_pair['auv0-auv2'] == pytest.approx(math.sqrt(109.0))
    # below d_COLAV = 4 m while |0.25 t - 20| < sqrt(7): samples 69.6 .. 90.4 s
    assert metrics['d_colav_m'] == 4.0
    assert metrics['below_d_colav_s']['auv0-auv1'] == pytest.approx(21.0)
    assert metrics['below_d_colav_s']['auv1-auv2'] == 0.0
    assert metrics['below_d_colav_max_s'] == pytest.approx(21.0)


def test_obstacle_clearance_uses_the_moving_track(metrics):
    assert metrics['min_obstacle_clearance_body_m'] == pytest.approx(7.0)
    assert metrics['min_obstacle_clearance_hand_m'] == pytest.approx(6.5)
    assert metrics['min_obstacle_clearance_m'] == pytest.approx(6.5)
    assert metrics['min_obstacle_clearance_vehicle'] == 'auv2'
    assert metrics['min_obstacle_clearance_obstacle'] == 'ship'
    # The t=60 estimate (stopped at x=70) is used: hand x = t + 1 = 70 at t = 69 s.
    assert metrics['min_obstacle_clearance_time_s'] == pytest.approx(69.0)
    assert metrics['obstacles']['ship']['avoidance_radius_m'] == 13.0


def test_angular_rates_and_attitude(metrics):
    assert metrics['max_angular_rate_rad_s'] == pytest.approx(0.4)
    assert metrics['max_angular_rates_rad_s'] == pytest.approx({'p': 0.05, 'q': 0.4, 'r': 0.3})
    assert metrics['max_angular_rate_after_30s_rad_s'] == pytest.approx(0.3)
    assert metrics['max_angular_rates_after_30s_rad_s'] == pytest.approx(
        {'p': 0.05, 'q': 0.02, 'r': 0.3})
    assert metrics['max_pitch_deg'] == pytest.approx(12.0)
    assert metrics['max_roll_deg'] == pytest.approx(5.0)
    assert metrics['max_pitch_deg_per_vehicle'] == pytest.approx({'auv0': 0.0, 'auv1': 12.0, 'auv2': 0.0})


def test_task_activity(metrics):
    assert metrics['colav_active_s'] == pytest.approx(20.0)
    assert np.allclose(metrics['colav_intervals'], [[70.0, 90.0]])
    assert metrics['obstacle_avoidance_active_s'] == pytest.approx(20.0)
    assert np.allclose(metrics['obstacle_avoidance_intervals'], [[50.0, 60.0], [100.0, 110.0]])
    assert metrics['formation_active_s'] == pytest.approx(120.0)
    assert metrics['avoided_obstacles'] == ['ship']


def test_saturation_and_failsafe(metrics):
    thrust = metrics['thrust_saturated_s']
    assert thrust['per_vehicle'] == pytest.approx({'auv0': 10.0, 'auv1': 0.0, 'auv2': 0.0})
    assert thrust['total'] == pytest.approx(10.0) and thrust['max'] == pytest.approx(10.0)
    moment = metrics['moment_saturated_s']
    assert moment['per_vehicle'] == pytest.approx({'auv0': 0.0, 'auv1': 5.0, 'auv2': 3.0})
    assert moment['total'] == pytest.approx(8.0) and moment['max'] == pytest.approx(5.0)
    assert metrics['pitch_moment_saturated_s']['per_vehicle']['auv2'] == pytest.approx(2.0)
    assert metrics['yaw_moment_saturated_s']['per_vehicle']['auv2'] == pytest.approx(2.0)
    assert metrics['failsafe_s']['per_vehicle'] == pytest.approx({'auv0': 0.0, 'auv1': 1.0, 'auv2': 0.0})


def drift(name, t):
    """The synthetic navigation error: auv1 drifts north-east 0.01 m/s per axis and 0.02 m/s down (and is
    put right at 100 s), the others know their state."""
    return (0.01 * t, 0.01 * t, 0.02 * t) if name == 'auv1' and t < 100.0 else (0.0, 0.0, 0.0)


@pytest.fixture(scope='module')
def drifting(typestore, tmp_path_factory):
    bag = write_synthetic_bag(typestore, tmp_path_factory.mktemp('drifting') / 'bag', navigation_error=drift)
    return load_mission(bag), compute_metrics(load_mission(bag), d_colav_m=4.0, exit_reason='time limit')


def test_with_ground_truth_the_mission_is_judged_on_it(drifting, metrics):
    data, judged = drifting
    np.testing.assert_allclose(data.vehicle['auv1'].position[400], [80.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(data.estimate['auv1'].position[400], [80.8, 0.8, 1.6], atol=1e-9)
    np.testing.assert_allclose(data.vehicle['auv1'].hand_position[400], [81.0, 0.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(data.estimate['auv1'].hand_position[400], [81.8, 1.3, 1.6], atol=1e-9)
    for key in ('min_inter_vehicle_distance_m', 'min_inter_vehicle_distance_time_s', 'below_d_colav_s',
                'min_inter_vehicle_distance_body_m', 'min_obstacle_clearance_m', 'max_pitch_deg'):
        assert judged[key] == pytest.approx(metrics[key]), key


def test_navigation_error_per_vehicle_max_and_final(drifting):
    _, judged = drifting
    auv1 = judged['navigation_error']['auv1']
    t_max = 99.8                                   # the last sample before the fix at 100 s
    assert auv1['max_horizontal_m'] == pytest.approx(0.01 * t_max * math.sqrt(2))
    assert auv1['max_3d_m'] == pytest.approx(0.01 * t_max * math.sqrt(6))
    assert auv1['final_horizontal_m'] == 0.0 and auv1['final_3d_m'] == 0.0
    assert judged['navigation_error']['auv0']['max_3d_m'] == 0.0
    assert judged['navigation_error_max_3d_m'] == pytest.approx(0.01 * t_max * math.sqrt(6))
    assert not any('ground_truth' in note for note in judged['notes'])


def test_metrics_are_strict_json(metrics):
    text = json.dumps(metrics, allow_nan=False)
    assert json.loads(text) == metrics


def _assert_png(path, min_bytes=20_000):
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    assert len(data) > min_bytes, f'{path} looks empty ({len(data)} bytes)'


def test_write_report(synthetic_bag, tmp_path):
    out = tmp_path / 'report'
    result = write_report(synthetic_bag, out, d_colav_m=4.0, scenario_name='straight-lines',
                          exit_reason='end_xi reached', extra={'exit_code': 0})
    on_disk = json.loads((out / 'metrics.json').read_text())
    assert on_disk == result
    assert result['scenario'] == 'straight-lines' and result['exit_code'] == 0
    assert result['figures'] == {'trajectories': 'trajectories.png', 'timeseries': 'timeseries.png'}
    assert len(result['notes']) == 2 and 'no scenario' in result['notes'][1]
    assert 'no ground_truth/odom' in result['notes'][0] and result['navigation_error'] is None
    _assert_png(out / 'trajectories.png')
    _assert_png(out / 'timeseries.png')


def test_command_line(synthetic_bag, tmp_path, capsys):
    assert report.main([str(synthetic_bag), '--out', str(tmp_path), '--d-colav', '4']) == 0
    assert json.loads((tmp_path / 'metrics.json').read_text())['below_d_colav_max_s'] == pytest.approx(21.0)
    assert capsys.readouterr().out.strip() == str(tmp_path / 'metrics.json')


def test_plot_pixels_are_not_blank(synthetic_bag, tmp_path):
    from matplotlib.image import imread
    data = load_mission(synthetic_bag)
    for draw, name in ((lambda p: report.plot_trajectories(data, p), 'traj.png'),
                       (lambda p: report.plot_timeseries(data, p, 4.0), 'ts.png')):
        image = imread(draw(tmp_path / name))
        rgb = image[..., :3].reshape(-1, 3)
        coloured = np.mean(np.ptp(rgb, axis=1) > 0.2)  # share of clearly coloured pixels
        assert coloured > 0.003, name


# --------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------

def test_hold_rule_and_intervals():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 20.0, 21.0])
    flags = np.array([False, True, True, False, True, True, False])
    assert report.active_seconds(t, flags) == pytest.approx(4.0)  # 1 + 1 + 1 + 1 (gap -> nominal)
    assert report.active_intervals(t, flags) == [[1.0, 3.0], [4.0, 5.0], [20.0, 21.0]]
    assert report.active_seconds(np.array([5.0]), np.array([True])) == 0.0


def test_align_by_stamp_and_by_interpolation():
    t = np.array([0.0, 1.0, 2.0, 10.0])
    values = np.array([[0.0], [1.0], [2.0], [10.0]])
    out, valid = report.align(np.array([1.0, 1.5, 5.0, 11.0, -1.0]), t, values)
    assert valid.tolist() == [True, True, False, False, False]
    assert out[:2, 0].tolist() == [1.0, 1.5]


def _fleet_with_stamps(stamps):
    """MissionData whose vehicle k has hand points sampled at stamps[k] (an empty list: none)."""
    rng = np.random.default_rng(7)
    names = [f'auv{k}' for k in range(len(stamps))]
    vehicle = {}
    for name, t in zip(names, stamps):
        t = np.asarray(t, dtype=float)
        vehicle[name] = report.VehicleData(name, hand_t=t, hand_position=rng.normal(0.0, 20.0, (len(t), 3)),
                                           t=t, position=rng.normal(0.0, 20.0, (len(t), 3)))
    return report.MissionData(
        bag_dir=None, vehicles=names, vehicle=vehicle, status=None, obstacles={}, path=None, message_counts={},
        topic_types={}, log_span_ns=None, state_log_span_ns=None, sim_span_s=None, custom_data={}, storage=None)


SHARED = np.arange(0.0, 5.0, 0.1)


@pytest.mark.parametrize('stamps', [
    [SHARED] * 5,                                                   # one stamp set (the simulator's)
    [SHARED, SHARED + 0.05, SHARED, SHARED[10:], SHARED[::2]],       # offsets, late starts, decimated
    [SHARED, [], SHARED, np.r_[SHARED[:10], SHARED[30:]], SHARED],   # a silent vehicle, a gap > 0.5 s
    [SHARED, SHARED + 10.0, SHARED],                                 # never overlapping: no pair
])
def test_pair_distances_are_each_pair_aligned_on_the_first(stamps):
    """The oracle is the definition: b aligned on a's stamps (align), then the distance."""
    data = _fleet_with_stamps(stamps)
    for use_hand in (True, False):
        pairs = report.pair_distances(data, use_hand=use_hand)
        expected = {}
        for i, a in enumerate(data.vehicles):
            for b in data.vehicles[i + 1:]:
                va, vb = data.vehicle[a], data.vehicle[b]
                ta, pa = (va.hand_t, va.hand_position) if use_hand else (va.t, va.position)
                tb, pb = (vb.hand_t, vb.hand_position) if use_hand else (vb.t, vb.position)
                if len(ta) and len(tb):
                    at, valid = report.align(ta, tb, pb)
                    if valid.any():
                        expected[(a, b)] = (ta[valid], np.linalg.norm(pa[valid] - at[valid], axis=1))
        assert list(pairs) == list(expected)
        for key, (t, d) in expected.items():
            assert np.array_equal(pairs[key][0], t) and np.array_equal(pairs[key][1], d), key


def test_quaternion_to_euler():
    a = math.radians(30) / 2
    euler = report.quaternion_to_euler(np.array([[0, math.sin(a), 0, math.cos(a)],
                                                 [0, 0, math.sin(a), math.cos(a)]]))
    np.testing.assert_allclose(np.degrees(euler), [[0, 30, 0], [0, 0, 30]], atol=1e-9)


# --------------------------------------------------------------------------------------
# Errors recomputed from the odometry (fleet_analysis.judge) against the status
# --------------------------------------------------------------------------------------

#: A straight path along x through the origin; slots in the path frame (x ahead, y right, z down).
SYNTHETIC_SCENARIO = {
    'name': 'synthetic', 'vehicles': {'count': 3, 'hand_length_m': 1.0},
    'path': {'type': 'straight', 'start': [0.0, 0.0, 0.0], 'direction': [1.0, 0.0, 0.0]},
    'formation': {'offsets_path': [[0.0, -10.0, 2.0], [0.0, 0.0, -1.0], [0.0, 10.0, -1.0]]}}


def test_errors_are_recomputed_from_the_odometry(synthetic_bag, tmp_path):
    """At t = 120 s every vehicle is level: hands = bodies + (1, 0, 0) = (121, 10, 3),
    (121, 0, 0), (121, 20, 0); barycenter (121, 10, 1): 10 m right of and 1 m below the path
    -> sqrt(101) m; relative to it the hands are (0, 0, 2), (0, -10, -1), (0, 10, -1) against
    slots (0, -10, 2), (0, 0, -1), (0, 10, -1) -> sqrt(10^2 + 10^2) m."""
    result = write_report(synthetic_bag, tmp_path, scenario=SYNTHETIC_SCENARIO)
    assert result['path_error_final_m'] == pytest.approx(math.sqrt(101.0), rel=1e-9)
    assert result['formation_error_final_m'] == pytest.approx(math.sqrt(200.0), rel=1e-9)
    assert result['judge']['final_time_s'] == pytest.approx(120.0)
    assert result['judge']['final_vehicles'] == 3 and result['judge']['samples'] == N
    # the supervisor's own figures stay beside them
    assert result['formation_error_final_supervisor_m'] == pytest.approx(5.0 * math.exp(-6.0))
    assert result['path_error_final_supervisor_m'] == pytest.approx(0.25)


def test_a_status_inconsistent_with_the_odometry_is_flagged(synthetic_bag, tmp_path):
    """The synthetic status's errors are made up (5 exp(-t/20), 2 m then 0.25 m) and its
    path error is below the barycenter's distance to the path: every check disagrees."""
    result = write_report(synthetic_bag, tmp_path, scenario=SYNTHETIC_SCENARIO)
    agreement = result['judge_agreement']
    assert agreement['agree'] is False
    assert agreement['mismatches'] == ['formation_error', 'path_error', 'path_error_bound']
    assert agreement['status_samples'] == N and agreement['status_samples_compared'] == N
    assert agreement['formation_error']['disagreeing'] > 0.9 * N
    # first at t = 1.4 s, where the status says auv2 is stale: the barycenter of the other two
    # is 10 m off the path; then from about t = 12 sqrt(3) s on, where the lateral offset t/12
    # passes sqrt(2^2 - 1) (auv1's 12 deg pitch for 20 <= t < 30 s lifts its hand point and
    # delays this by a few samples)
    bound = agreement['path_error_bound']
    assert bound['first_disagreeing_time_s'] == pytest.approx(1.4)
    level = sum(1 for k in range(N) if k * DT >= 30.0)
    assert 1 + level + 10 * 5 - 10 <= bound['disagreeing'] <= 1 + level + 10 * 5
    assert any('disagree' in note for note in result['notes'])


def test_the_scenario_is_found_next_to_the_bag(synthetic_bag, tmp_path):
    import yaml
    (tmp_path / 'scenario.yaml').write_text(yaml.safe_dump(SYNTHETIC_SCENARIO))
    result = write_report(synthetic_bag, tmp_path)
    assert result['formation_error_final_m'] == pytest.approx(math.sqrt(200.0), rel=1e-9)
    assert load_mission(synthetic_bag).status.stale_mask[7].tolist() == [False, False, True]


# --------------------------------------------------------------------------------------
# Theorem 4 margins (fleet_analysis.theorem4_report)
# --------------------------------------------------------------------------------------

#: the nominal LAUV at h = 1 m, by hand: a_y = a_z = (23 + 11.5) / 34, |a_ye| = |a_ze| = |19 - 20.6 - 3.84| / 34,
#: a_xyz = 0 (so the roll rate drops out of (65)); alpha = A_Y - SLOPE ||x2||
A_Y = 34.5 / 34.0
SLOPE = 1.0 + 5.44 / 34.0
PAPER_SCENARIO = SHIPPED_SCENARIOS / 'paper_spiral.yaml'


def test_theorem4_needs_the_scenario(metrics):
    assert metrics['theorem4'] == {'available': False,
                                   'reason': 'no scenario: the vehicle model and hand length are unknown'}


#: a 0.2 m/s current along x: every hand moves through the water at about 0.8 m/s, just below the
#: A_Y / SLOPE = 0.875 m/s where alpha changes sign
CURRENT_SCENARIO = {**SYNTHETIC_SCENARIO, 'environment': {'current_ned': [0.2, 0.0, 0.0]}}


def synthetic_x2(name, k):
    """x2 = R (nu + omega x L) - V_c from the synthetic odometry (h = 1 m, body velocity (1, 0, 0))."""
    q = 0.4 if (name == 'auv1' and k == 50) else 0.02 if name == 'auv1' else 0.0
    r = -0.3 if (name == 'auv2' and k == 250) else 0.0
    pitch = math.radians(12.0) if (name == 'auv1' and 100 <= k < 150) else 0.0
    body = np.array([1.0, r, -q])
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([c * body[0] + s * body[2], body[1], -s * body[0] + c * body[2]]) - [0.2, 0.0, 0.0]


def test_theorem4_margins_along_the_mission(synthetic_bag, tmp_path):
    """The synthetic scenario has no initial state or mission: x2_bar is the largest ||x2|| along the
    mission, auv1's sqrt(0.8^2 + 0.4^2) at t = 10 s, where its margin is negative for one 0.2 s sample;
    auv0 (0.8 m/s) and auv2 stay positive all the time (auv2's 0.3 rad/s yaw rate at t = 50 s raises its
    speed to sqrt(0.73) m/s)."""
    t4 = write_report(synthetic_bag, tmp_path, scenario=CURRENT_SCENARIO)['theorem4']
    assert t4['available'] is True and t4['model_file'].endswith('lauv_nominal.yaml')
    assert t4['constants']['a_y'] == pytest.approx(A_Y) and t4['constants']['a_xyz'] == 0.0
    assert t4['constants']['p_bar'] == pytest.approx(176.6 * 0.01 / 0.3)
    assert t4['x2_bar_source'] == 'mission' and t4['x2_bar_mps'] == pytest.approx(math.sqrt(0.8))
    assert t4['x2_max_mission_mps'] == pytest.approx(math.sqrt(0.8))
    assert any('largest hand speed along the mission' in note for note in t4['notes'])
    assert t4['alpha_bar_y'] == pytest.approx(A_Y - math.sqrt(0.8) * SLOPE) == t4['alpha_bar_z']
    assert t4['sufficient_condition_holds'] is False
    per = t4['per_vehicle']
    assert per['auv0']['alpha_y_min'] == pytest.approx(A_Y - 0.8 * SLOPE) and A_Y - 0.8 * SLOPE > 0.0
    assert per['auv0']['alpha_y_positive_s'] == pytest.approx(120.0) and per['auv0']['seconds'] == pytest.approx(120.0)
    assert per['auv0']['alpha_z_positive_fraction'] == pytest.approx(1.0)
    assert per['auv1']['alpha_z_min'] == pytest.approx(A_Y - math.sqrt(0.8) * SLOPE) and per['auv1']['alpha_z_min'] < 0
    assert per['auv1']['alpha_y_positive_s'] == pytest.approx(119.8)
    assert per['auv1']['alpha_y_positive_fraction'] == pytest.approx(119.8 / 120.0)
    assert per['auv2']['alpha_y_min'] == pytest.approx(A_Y - math.sqrt(0.73) * SLOPE) and per['auv2']['alpha_y_min'] > 0
    assert per['auv2']['x2_max_mps'] == pytest.approx(math.sqrt(0.73)) and per['auv0']['p_max_rad_s'] == 0.05
    assert t4['alpha_y_min'] == pytest.approx(A_Y - math.sqrt(0.8) * SLOPE) == t4['alpha_z_min']
    # the controller's own x2 (hand_state velocity_water_ned) is loaded too
    np.testing.assert_allclose(load_mission(synthetic_bag).vehicle['auv2'].hand_velocity_water[100], [0, 0, 0.2])


def test_theorem4_bound_from_the_path_of_a_complete_scenario(synthetic_bag, tmp_path):
    """The shipped paper scenario (its vehicle file relative to config/scenarios): x2_bar is the
    largest speed through the water a converged slot needs, U_LOS = 1 m/s in the 0.26 m/s current
    plus the turns, so between 1 and 1.6 m/s: the bound is negative, the condition does not hold."""
    import yaml
    scenario = yaml.safe_load(PAPER_SCENARIO.read_text())
    t4 = write_report(synthetic_bag, tmp_path, scenario=scenario)['theorem4']
    assert t4['x2_bar_source'] == 'path' and 1.0 < t4['x2_bar_mps'] < 1.6 and t4['notes'] == []
    assert t4['alpha_bar_y'] == pytest.approx(A_Y - t4['x2_bar_mps'] * SLOPE)
    assert t4['sufficient_condition_holds'] is False


@pytest.mark.parametrize('change, reason', [
    ({'actuation': 'fins'}, "actuation 'fins'"),
    ({'hand_length_m': -1.0}, 'hand_length_m'),
    ({'model': 'nowhere.yaml'}, 'nowhere.yaml'),
    ({'environment': {'current_ned': [0.0, 0.25]}}, 'environment.current_ned'),
])
def test_theorem4_unavailable_says_why(synthetic_bag, tmp_path, change, reason):
    scenario = {**SYNTHETIC_SCENARIO, 'vehicles': {**SYNTHETIC_SCENARIO['vehicles'], **change}}
    if 'environment' in change:
        scenario = {**SYNTHETIC_SCENARIO, 'environment': change['environment']}
    t4 = compute_metrics(load_mission(synthetic_bag), scenario=scenario)['theorem4']
    assert t4['available'] is False and reason in t4['reason'], t4


def test_theorem4_panel_draws_the_smallest_margin(synthetic_bag):
    """min over vehicles of A_Y - SLOPE ||x2|| at every stamp, and the bound at x2_bar = sqrt(0.8)."""
    data = load_mission(synthetic_bag)
    ax = report.draw_timeseries(data, 4.0, CURRENT_SCENARIO).axes[6]
    assert ax.get_title(loc='left').startswith('(g) Theorem 4 margins')
    lines = {line.get_label(): line for line in ax.get_lines()}
    curve = lines['alpha_y (pitch) = alpha_z (yaw) (overlapping)']   # a_y = a_z, a_ye = a_ze: one curve
    expected = [min(A_Y - SLOPE * np.linalg.norm(synthetic_x2(name, k)) for name in VEHICLES) for k in range(N)]
    np.testing.assert_allclose(curve.get_xdata(), np.arange(N) * DT, atol=1e-9)
    np.testing.assert_allclose(curve.get_ydata(), expected, atol=1e-12)
    bound = [label for label in lines if label.startswith('alpha_bar_y')]
    level = A_Y - math.sqrt(0.8) * SLOPE
    assert bound == [f'alpha_bar_y = {level:.2f}, alpha_bar_z = {level:.2f} (x2_bar 0.89 m/s)']
    empty = report.draw_timeseries(data, 4.0).axes[6]
    assert not [line for line in empty.get_lines() if not line.get_label().startswith('_')]
    assert any('no scenario' in text.get_text() for text in empty.texts)


# --------------------------------------------------------------------------------------
# Short, partial, empty and broken bags
# --------------------------------------------------------------------------------------

def test_empty_bag(typestore, tmp_path):
    bag = tmp_path / 'bag'
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    writer.add_connection('/fleet/status', 'fleet_msgs/msg/FleetStatus', typestore=typestore)
    writer.close()
    result = write_report(bag, tmp_path / 'out', d_colav_m=5.0)
    for key in ('sim_time_s', 'wall_time_s', 'real_time_factor', 'formation_error_final_m',
                'path_error_final_m', 'min_inter_vehicle_distance_m', 'min_obstacle_clearance_m',
                'max_angular_rate_rad_s', 'max_pitch_deg', 'colav_active_s'):
        assert result[key] is None, key
    assert result['vehicles'] == [] and result['notes']
    json.dumps(result, allow_nan=False)
    assert (tmp_path / 'out' / 'metrics.json').is_file()
    for name in ('trajectories.png', 'timeseries.png'):  # drawn with a "no data" note
        _assert_png(tmp_path / 'out' / name, min_bytes=5_000)


def test_bag_without_any_topic(tmp_path):
    bag = tmp_path / 'bag'
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    writer.close()
    result = write_report(bag, tmp_path / 'out')
    assert result['sim_time_s'] is None and result['figures']['timeseries'] == 'timeseries.png'


def test_mission_cut_short(typestore, tmp_path):
    """A few steps, no hand_state, no obstacles: what can be computed is, the rest is None."""
    bag = write_synthetic_bag(typestore, tmp_path / 'bag', vehicles=['auv0', 'auv1'], steps=4,
                              hand=False, obstacles=False)
    result = write_report(bag, tmp_path / 'out', d_colav_m=4.0)
    assert result['vehicles'] == VEHICLES  # the status names all three
    assert result['sim_time_s'] == pytest.approx(0.6)
    assert result['real_time_factor'] == pytest.approx(RTF)
    assert result['formation_error_final_supervisor_m'] == pytest.approx(5.0 * math.exp(-0.6 / 20))
    assert result['min_inter_vehicle_distance_m'] is None       # no hand points
    assert result['min_inter_vehicle_distance_body_m'] == pytest.approx(
        math.hypot(20 - 0.25 * 0.6, 3.0))
    assert result['min_obstacle_clearance_m'] is None
    assert result['max_angular_rates_after_30s_rad_s'] is None
    assert result['max_angular_rates_rad_s']['p'] == pytest.approx(0.05)
    assert result['thrust_saturated_s'] == {'per_vehicle': {}, 'total': None, 'max': None}
    assert '/auv2/odom' in result['missing_topics'] and '/obstacles' in result['missing_topics']
    assert result['notes']
    _assert_png(tmp_path / 'out' / 'trajectories.png', min_bytes=5_000)
    _assert_png(tmp_path / 'out' / 'timeseries.png', min_bytes=5_000)


def test_unreadable_bag_gives_a_report_with_a_note(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag.mcap').write_bytes(b'\x89MCAP0\r\n truncated')
    result = write_report(bag, tmp_path / 'out', scenario_name='x', exit_reason='node crashed')
    assert result['sim_time_s'] is None and result['scenario'] == 'x'
    assert 'metadata.yaml' in result['notes'][0]
    assert json.loads((tmp_path / 'out' / 'metrics.json').read_text()) == result
