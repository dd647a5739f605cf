"""Ground truth and navigation through the real graph: a short lockstep paper mission with DVL/INS
dead reckoning. The simulator publishes both streams, the vehicles fly on their estimates (odom),
the report judges on the truth and measures the navigation error, and the ROS-free closed loop,
which applies the same navigation model with the same generator, equals the graph bit for bit in
both streams. (With ideal navigation the two streams are the same bytes: test_determinism.py.)"""
import json
import subprocess

import numpy as np
import pytest

from faults_helpers import PATIENT_LOCKSTEP, scenario_file

pytestmark = pytest.mark.ros

DURATION_S = 15.0
STEPS = int(DURATION_S * 10) + 1
NAVIGATION = {'mode': 'dead_reckoning', 'velocity_noise_mps': 0.02, 'velocity_scale_error': 0.01,
              'heading_bias_rad': 0.01, 'heading_noise_rad': 0.002, 'depth_noise_m': 0.05,
              'attitude_noise_rad': 0.002, 'rate_noise_radps': 0.001, 'fix_period_s': 10.0,
              'fix_accuracy_m': 0.5, 'fix_delay_s': 1.0}


@pytest.fixture(scope='module')
def mission(tmp_path_factory):
    from fleet_mission.processes import find_executable
    base = tmp_path_factory.mktemp('navigation')
    scenario = scenario_file(base, **{**PATIENT_LOCKSTEP, 'mission.duration_s': DURATION_S, 'seed': 3,
                                      **{f'navigation.{k}': v for k, v in NAVIGATION.items()}})
    out = base / 'run'
    done = subprocess.run([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario), '--out', str(out),
                           '--quiet'], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return scenario, out


def test_odom_is_the_estimate_and_ground_truth_the_state(mission):
    from fleet_analysis.determinism import odometry_states
    _, out = mission
    names = ['auv0', 'auv1', 'auv2']
    estimate = odometry_states(out / 'bag', names)
    truth = odometry_states(out / 'bag', names, 'ground_truth/odom')
    assert estimate.shape == truth.shape == (STEPS, 3, 13)
    np.testing.assert_array_equal(estimate[0, :, :2], truth[0, :, :2])     # the start is a known position
    horizontal = np.hypot(*(estimate[:, :, :2] - truth[:, :, :2]).transpose(2, 0, 1))
    assert horizontal[1:].min() > 0.0 and horizontal.max() < 5.0


def test_the_report_judges_on_truth_and_measures_the_navigation_error(mission):
    _, out = mission
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['deterministic'] is True, metrics['nondeterminism']
    errors = metrics['navigation_error']
    assert sorted(errors) == ['auv0', 'auv1', 'auv2']
    assert all(0.0 < e['max_horizontal_m'] <= e['max_3d_m'] < 5.0 for e in errors.values())
    assert metrics['navigation_error_max_3d_m'] == max(e['max_3d_m'] for e in errors.values())
    assert metrics['formation_error_final_estimate_m'] != metrics['formation_error_final_m']
    assert metrics['message_counts']['/auv1/ground_truth/odom'] == STEPS


def test_the_closed_loop_flies_the_same_navigation_bit_for_bit(mission):
    from fleet_scenario import scenario as scn
    from fleet_mission.closed_loop import ClosedLoop
    from fleet_analysis.determinism import closed_loop_states, first_state_difference, odometry_states
    scenario, out = mission
    loop = ClosedLoop(scn.load(scenario))
    records = loop.run(DURATION_S, keep=True)
    assert first_state_difference(odometry_states(out / 'bag', loop.names), closed_loop_states(records)) is None
    assert first_state_difference(odometry_states(out / 'bag', loop.names, 'ground_truth/odom'),
                                  closed_loop_states(records, truth=True)) is None
