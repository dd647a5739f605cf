"""paper_spiral_acoustic.yaml (DVL/INS navigation, the acoustic link) through the full graph
(fleet_sim, acoustic_link, nsb_topside_supervisor, three controllers, the recorder), cut to 40 s: it
ends, the bag holds what crossed the link, and every true state and every navigation estimate equals
the ROS-free loop over the same link (fleet_mission.acoustic_loop) bit for bit, so a lockstep mission
over the link repeats and the 400 s figures of the loop (src/fleet_mission/test/test_acoustic_mission.py)
are the graph's."""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
ACOUSTIC = REPO / 'config' / 'scenarios' / 'paper_spiral_acoustic.yaml'

pytestmark = pytest.mark.ros

DURATION_S = 40.0


@pytest.fixture(scope='module')
def acoustic_run(tmp_path_factory):
    from fleet_mission.processes import find_executable
    base = tmp_path_factory.mktemp('acoustic')
    data = yaml.safe_load(ACOUSTIC.read_text())
    data['mission']['duration_s'] = DURATION_S
    data['vehicles']['model'] = str(ACOUSTIC.parent / data['vehicles']['model'])
    scenario = base / 'acoustic.yaml'
    scenario.write_text(yaml.safe_dump(data))
    done = subprocess.run([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario),
                           '--out', str(base / 'run'), '--quiet'], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return scenario, base / 'run'


def test_the_graph_over_the_link_is_the_ros_free_loop_bit_for_bit(acoustic_run):
    from fleet_analysis.report import load_mission
    from fleet_mission.acoustic_loop import AcousticClosedLoop
    from fleet_scenario import scenario as scn
    scenario_path, out = acoustic_run
    scenario = scn.load(scenario_path)
    records = AcousticClosedLoop(scenario).run(DURATION_S, keep=True)
    data = load_mission(out / 'bag')
    for i, name in enumerate(scenario.vehicle_names):
        truth, estimate = np.asarray(data.vehicle[name].position), np.asarray(data.estimate[name].position)
        assert len(truth) == len(records), name
        assert np.array_equal(truth, np.array([r.truth[0][i] for r in records])), name
        assert np.array_equal(estimate, np.array([r.eta_ned[i] for r in records])), name
        assert not np.array_equal(truth, estimate), name          # the navigation does err


def test_the_bag_holds_what_crossed_the_link(acoustic_run):
    from rosbags.rosbag2 import Reader
    _, out = acoustic_run
    with Reader(out / 'bag') as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    cycles = DURATION_S / 4.0              # the default TDMA cycle: 3 x 0.5 s + 2.5 s
    assert counts['/topside/plan_request'] == pytest.approx(cycles, abs=1)
    for name in ('auv0', 'auv1', 'auv2'):
        # 10 % of the frames are lost: most reports arrive, never more than one per cycle
        assert 0.5 * cycles <= counts[f'/topside/{name}/report'] <= cycles + 1, name
        assert counts[f'/topside/{name}/hand_accel_plan'] == counts['/topside/plan_request'], name
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['min_inter_vehicle_distance_m'] >= 9.5
