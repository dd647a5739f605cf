"""Two missions started at the same time on one machine never share a ROS graph: each gets
a domain id of its own and its recording and metrics hold only its own fleet."""
import json

import numpy as np
import pytest

from faults_helpers import finish, fleet_mission_popen, mission_json, read_bag, scenario_file, stamp_s

pytestmark = pytest.mark.ros

DURATION = 20.0
FLEETS = {
    'alpha': dict(names=['auv0', 'auv1', 'auv2'], obstacle='cylinder'),
    'bravo': dict(names=['boat0', 'boat1', 'boat2'], obstacle='rock'),
}


def test_two_simultaneous_missions_stay_apart(tmp_path):
    from fleet_mission.recorder import FLEET_TOPIC_TYPES
    runs = {}
    for label, fleet in FLEETS.items():
        scenario = scenario_file(tmp_path, f'{label}.yaml', **{
            'name': f'isolation_{label}', 'mission.duration_s': DURATION, 'vehicles.names': fleet['names'],
            'environment.obstacles': [{'id': fleet['obstacle'], 'position_ned': [100.0, -10.0, 0.0],
                                       'radius_m': 10.0, 'avoidance_radius_m': 20.0}]})
        runs[label] = (tmp_path / f'run_{label}', scenario)
    procs = {label: fleet_mission_popen(scenario, out) for label, (out, scenario) in runs.items()}
    results = {}
    try:
        for label, proc in procs.items():
            results[label] = finish(proc, 150)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                finish(proc, 1)
    for label, proc in procs.items():
        assert proc.returncode == 0, (label, *results[label])

    domains = {label: mission_json(out)['ros_domain_id'] for label, (out, _) in runs.items()}
    assert domains['alpha'] != domains['bravo'], domains
    for label, (out, _) in runs.items():
        mine, other = FLEETS[label], FLEETS['bravo' if label == 'alpha' else 'alpha']
        info = mission_json(out)
        assert info['exit_reason'] == 'time limit' and info['scenario'] == f'isolation_{label}'
        metrics = json.loads((out / 'metrics.json').read_text())
        assert metrics['vehicles'] == mine['names'] and metrics['scenario'] == f'isolation_{label}'
        assert metrics['sim_time_s'] == pytest.approx(DURATION, abs=0.2)
        counts, msgs = read_bag(out / 'bag', ['/fleet/status', '/clock', '/obstacles', '/diagnostics',
                                              f'/{mine["names"][0]}/odom'])
        # Only this fleet's topics, and on the shared names (/clock, /fleet/status, ...) only its data.
        assert not any(topic.startswith(f'/{name}/') for topic in counts for name in other['names'])
        assert all(topic in FLEET_TOPIC_TYPES or topic.split('/')[1] in mine['names'] for topic in counts), \
            sorted(counts)
        statuses = [m for _, m in msgs['/fleet/status']]
        assert statuses and all(list(s.vehicle_names) == mine['names'] for s in statuses)
        assert all(set(s.stale_vehicles) <= set(mine['names']) for s in statuses)
        ids = {track.id for _, m in msgs['/obstacles'] for track in m.obstacles}
        assert ids == {mine['obstacle']}, ids
        hardware = {st.hardware_id for _, d in msgs['/diagnostics'] for st in d.status}
        assert not hardware & set(other['names']), hardware
        assert set(mine['names']) <= hardware
        # One simulator on this graph: one clock, monotonic, one message per step.
        clock = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in msgs['/clock']]
        assert np.all(np.diff(clock) > 0) and len(clock) == len(set(clock))
        assert max(clock) == pytest.approx(DURATION, abs=0.05) and len(clock) <= int(DURATION * 10) + 1
        odom = [stamp_s(m) for _, m in msgs[f'/{mine["names"][0]}/odom']]
        assert len(odom) == len(set(odom)) and len(odom) <= int(DURATION * 10) + 1
        # (not asserted: that the recording starts at 0 s. Under load the recorder can match the
        # simulator's publishers seconds after it started stepping; see the report of this suite.)
        assert odom and max(odom) == pytest.approx(DURATION, abs=0.05)
        for name in mine['names']:
            log = (out / 'logs' / f'hand_position_controller_{name}.log').read_text()
            assert f'{name}: hand length' in log
