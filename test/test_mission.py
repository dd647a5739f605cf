"""fleet_mission end to end through the real multi-process graph: a shortened paper mission
with recording and report, scenario validation before anything starts, and a node killed
mid-mission."""
import json
import math
import subprocess

import numpy as np
import pytest

from faults_helpers import DELETE, recorded_steps, scenario_file
from harness import REPO

pytestmark = pytest.mark.ros
PAPER = REPO / 'config' / 'scenarios' / 'paper_spiral.yaml'


def fleet_mission(*args, env=None, timeout=600, **kwargs):
    from fleet_mission.processes import find_executable
    return subprocess.run([find_executable('fleet_mission', 'fleet_mission'), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env, **kwargs)


def scenario_copy(tmp_path, name='scenario.yaml', **changes):
    return scenario_file(tmp_path, name, **changes)


def read_bag(bag_dir):
    from rosbags.rosbag2 import Reader
    from fleet_mission.recorder import build_typestore
    store = build_typestore()
    counts, last = {}, {}
    with Reader(bag_dir) as reader:
        for connection, _, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            last[connection.topic] = (connection.msgtype, raw)
    decoded = {t: store.deserialize_cdr(raw, msgtype) for t, (msgtype, raw) in last.items()}
    return counts, decoded


def test_short_paper_mission_records_and_reports(tmp_path):
    scenario = scenario_copy(tmp_path, **{'mission.duration_s': 60.0})
    out = tmp_path / 'run'
    result = fleet_mission('run', scenario, '--out', out)
    assert result.returncode == 0, result.stdout + result.stderr
    metrics = json.loads((out / 'metrics.json').read_text())
    for key in ('scenario', 'vehicles', 'sim_time_s', 'wall_time_s', 'real_time_factor',
                'formation_error_final_m', 'path_error_final_m', 'min_inter_vehicle_distance_m',
                'min_obstacle_clearance_m', 'max_angular_rate_rad_s', 'colav_active_s',
                'obstacle_avoidance_active_s', 'max_pitch_deg', 'thrust_saturated_s', 'exit_reason'):
        assert key in metrics, key
    assert metrics['scenario'] == 'paper_spiral' and metrics['vehicles'] == ['auv0', 'auv1', 'auv2']
    assert metrics['exit_reason'] == 'time limit'
    assert metrics['sim_time_s'] == pytest.approx(60.0, abs=0.2)
    assert metrics['real_time_factor'] > 1.0
    # 60 s into the paper's mission (the errors recomputed from the odometry, not the supervisor's):
    # converging from 45 m, one vehicle still waiting in a gap (docs/DESIGN.md section 5.2), COLAV
    # holding the pairs just above d_COLAV = 10 m, the fleet still far from the cylinder. The bands
    # hold what this mission reaches at 60 s (formation 15.6 m, path 1.0 m, distance 9.67 m, clearance
    # 73 m, the same in every lockstep run); a factor-2 error in any of them leaves its band.
    assert 10.0 < metrics['formation_error_final_m'] < 25.0
    assert 0.6 < metrics['path_error_final_m'] < 1.8
    assert 9.5 <= metrics['min_inter_vehicle_distance_m'] < 10.0
    assert metrics['max_angular_rate_rad_s'] < 0.3
    assert 50.0 < metrics['min_obstacle_clearance_m'] < 120.0
    assert metrics['judge_agreement']['agree'] is True
    # Theorem 4 (fleet_analysis.theorem4_report): constants of the nominal LAUV at h = 1 m, the bound at
    # the x2_bar of the path's first 60 s (1.33 m/s: alpha_bar = -0.52, the sufficient condition does not
    # hold; -0.57 over the whole mission) and the margins alpha_y(t), alpha_z(t) of every vehicle, all finite
    t4 = metrics['theorem4']
    assert t4['available'] is True and t4['x2_bar_source'] == 'path', t4
    figures = [*t4['constants'].values(), t4['x2_bar_mps'], t4['alpha_bar_y'], t4['alpha_bar_z'],
               t4['alpha_y_min'], t4['alpha_z_min']]
    assert all(isinstance(x, float) and math.isfinite(x) for x in figures), t4
    assert t4['sufficient_condition_holds'] is False and t4['alpha_bar_y'] == pytest.approx(-0.52, abs=0.01)
    assert sorted(t4['per_vehicle']) == ['auv0', 'auv1', 'auv2']
    for summary in t4['per_vehicle'].values():
        assert summary['seconds'] == pytest.approx(60.0, abs=0.2)
        assert 0.0 <= summary['alpha_y_positive_fraction'] <= 1.0 and math.isfinite(summary['alpha_z_min'])
    assert 'Theorem 4: does not hold (alpha_bar_y -0.52, alpha_bar_z -0.52 at x2_bar 1.33 m/s)' in result.stdout
    # the margins take x2 = dx1/dt - V_c from the odometry: the x2 the controllers report agrees
    from fleet_analysis.report import load_mission
    from fleet_analysis.theorem4_report import hand_velocity_through_water
    for v in load_mission(out / 'bag').vehicle.values():
        from_odometry = hand_velocity_through_water(v, 1.0, [0.0, 0.25, 0.05])
        k = np.searchsorted(v.t, v.hand_t)
        assert np.allclose(v.t[k], v.hand_t, rtol=0.0, atol=1e-9) and len(k) >= 600
        assert np.max(np.abs(from_odometry[k] - v.hand_velocity_water)) < 1e-9
    counts, last = read_bag(out / 'bag')
    steps = recorded_steps(out / 'bag')
    # What was sent: states k = 0..600 (10 Hz up to the 60 s end time, stamps k / 10 s); in
    # lockstep every state but the last is answered (the simulator waits for each wrench).
    n_states = round(60.0 * 10.0) + 1
    for v in ('auv0', 'auv1', 'auv2'):
        for topic in (f'/{v}/odom', f'/{v}/water_velocity'):
            assert steps[topic] == list(range(n_states)), (topic, counts[topic])
        for topic in (f'/{v}/wrench_cmd', f'/{v}/hand_state', f'/{v}/hand_accel_cmd'):
            assert steps[topic][:n_states - 1] == list(range(n_states - 1)), (topic, counts[topic])
            assert steps[topic][n_states - 1:] in ([], [n_states - 1]), topic
    assert steps['/fleet/status'][:n_states - 1] == list(range(n_states - 1)), counts['/fleet/status']
    assert counts['/obstacles'] >= 1
    status = last['/fleet/status']
    assert list(status.vehicle_names) == ['auv0', 'auv1', 'auv2']
    assert status.formation_error_m == pytest.approx(metrics['formation_error_final_supervisor_m'], abs=1e-9)
    # the errors recomputed from the recorded odometry agree with the supervisor's own
    assert metrics['judge_agreement']['agree'] is True, metrics['judge_agreement']
    assert metrics['judge']['final_vehicles'] == 3
    assert last['/obstacles'].obstacles[0].id == 'cylinder'
    for png in ('trajectories.png', 'timeseries.png'):
        assert (out / png).stat().st_size > 20_000
    assert (out / 'logs' / 'fleet_sim.log').is_file() and (out / 'mission.json').is_file()
    # The simulator sends 13 samples a step, more than Fast DDS's 512 KiB segment holds for a recorder 10
    # steps behind: it got a profile of its own with 1 MiB (fleet_mission.dds_segment); the supervisor did not.
    sim_profile = (out / 'params' / 'fastdds_fleet_sim.xml').read_text()
    assert f'<segment_size>{1024 * 1024}</segment_size>' in sim_profile and 'auv_fleet_loopback_only' in sim_profile
    assert not (out / 'params' / 'fastdds_nsb_supervisor.xml').exists()
    # The report can be recomputed from the bag alone.
    again = fleet_mission('report', out, '--out', tmp_path / 'again')
    assert again.returncode == 0, again.stderr
    recomputed = json.loads((tmp_path / 'again' / 'metrics.json').read_text())
    assert recomputed['min_inter_vehicle_distance_m'] == metrics['min_inter_vehicle_distance_m']


@pytest.mark.parametrize('change,field', [
    ({'vehicles.count': 'three'}, 'vehicles.count'),
    ({'vehicles.count': 0}, 'vehicles.count'),
    ({'vehicles.names': ['auv0', 'auv0', 'auv2']}, 'vehicles.names'),
    ({'vehicles.colour': 'yellow'}, 'vehicles.colour'),
    ({'path': DELETE}, 'path'),
    ({'path.type': 'spline'}, 'path.type'),
    ({'path.length': -100.0}, 'path.length'),
    ({'formation.offsets_path': [[0, 10, 5], [0, -10, 5], [0, 0, 0]]}, 'formation.offsets_path'),
    ({'formation.offsets_path': [[0, 5, 0], [0, 5, 0], [0, -10, 0]]}, 'formation.offsets_path'),
    ({'supervisor.gains.lambda_p2': -0.25}, 'supervisor.gains.lambda_p2'),
    ({'supervisor.u_los_mps': 50.0}, 'supervisor.u_los_mps'),
    ({'environment.current_ned': [0, 0.25]}, 'environment.current_ned'),
    ({'environment.obstacles': [{'id': 'x', 'position_ned': [-5, -115, 0], 'radius_m': 5,
                                 'avoidance_radius_m': 10}]}, 'environment.obstacles[0]'),
    ({'simulation.time_mode': 'fast'}, 'simulation.time_mode'),
    ({'mission.duration_s': DELETE}, 'mission.duration_s'),
])
def test_invalid_scenario_exits_2_naming_the_field_and_starts_nothing(tmp_path, change, field):
    scenario = scenario_copy(tmp_path, **change)
    out = tmp_path / 'run'
    result = fleet_mission('run', scenario, '--out', out, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f'invalid scenario: {field}' in result.stderr, result.stderr
    assert not out.exists(), 'an invalid scenario must not start anything'


def test_killing_a_node_mid_mission_fails_clearly_and_keeps_the_bag(tmp_path, ros_domain, ros_in_test):
    import os
    import signal
    from rosgraph_msgs.msg import Clock
    from faults_helpers import MissionDomain, child_pid_with_arg, finish, fleet_mission_popen
    from harness import make_node, spin_until
    scenario = scenario_copy(tmp_path, **{'mission.duration_s': 400.0})
    out = tmp_path / 'run'
    domain = MissionDomain(ros_domain, tmp_path / 'locks')      # the test joins the mission's graph
    node, executor = make_node(ros_in_test, 'clock_watch')
    clock = []
    node.create_subscription(Clock, '/clock', lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9), 50)
    proc = fleet_mission_popen(scenario, out, env=domain.env)
    try:
        assert spin_until(executor, lambda: clock and clock[-1] >= 3.0, 120, watch=[proc]), proc.poll()
        pid = child_pid_with_arg(proc.pid, str(out / 'params' / 'nsb_supervisor.yaml'))
        assert pid is not None, 'supervisor process not found'
        t_seen = clock[-1]
        os.kill(pid, signal.SIGKILL)
        stdout, stderr = finish(proc, 120)
    finally:
        if proc.poll() is None:
            finish(proc, 1)
        domain.close()
    assert proc.returncode == 1, stdout + stderr
    assert 'nsb_supervisor' in stderr and 'SIGKILL' in stderr, stderr
    mission = json.loads((out / 'mission.json').read_text())
    assert 'nsb_supervisor' in mission['exit_reason']
    # Every state published before the kill is in the bag (the test saw /clock t_seen, which the
    # simulator publishes after that step's odometry).
    steps = recorded_steps(out / 'bag')
    n_seen = round(t_seen * 10.0)
    assert steps['/auv0/odom'][:n_seen + 1] == list(range(n_seen + 1)), steps['/auv0/odom'][-3:]
    metrics = json.loads((out / 'metrics.json').read_text())
    assert t_seen <= metrics['sim_time_s'] < 400
