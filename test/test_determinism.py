"""Reproducible lockstep missions: the same scenario gives the same recording, run after run and
two at once, and the graph's states equal the ROS-free closed loop of the same code, bit for bit.

One 60 s paper mission is flown four times through the real graph (two in a row, then two at
once); the full 400 s comparison is ``make bench`` (phase ``determinism``)."""
import json
import subprocess

import pytest
import yaml

from faults_helpers import PATIENT_LOCKSTEP, scenario_file

pytestmark = pytest.mark.ros

DURATION_S = 60.0
STEPS = int(DURATION_S * 10) + 1       # the paper scenario's state rate is 10 Hz; t = 0 included


def start_and_wait_for_the_clock(scenario, out, *options):
    """`fleet_mission run` in the background; returns (process, simulator log) once the clock started."""
    import time
    from fleet_mission.processes import find_executable
    proc = subprocess.Popen([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario),
                             '--out', str(out), *options], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    sim_log = out / 'logs' / 'fleet_sim.log'
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (sim_log.exists() and 'starting the clock' in sim_log.read_text()):
        time.sleep(0.05)
    return proc, sim_log


def fly(runs):
    """Start every (scenario, out) at once, wait for all; each must exit 0."""
    from fleet_mission.processes import find_executable
    exe = find_executable('fleet_mission', 'fleet_mission')
    procs = [subprocess.Popen([exe, 'run', str(scenario), '--out', str(out), '--quiet'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for scenario, out in runs]
    outputs = [proc.communicate(timeout=600)[0] for proc in procs]
    for proc, output in zip(procs, outputs):
        assert proc.returncode == 0, output


@pytest.fixture(scope='module')
def missions(tmp_path_factory):
    base = tmp_path_factory.mktemp('determinism')
    scenario = scenario_file(base, **{**PATIENT_LOCKSTEP, 'mission.duration_s': DURATION_S})
    outs = [base / name for name in ('first', 'second', 'together_a', 'together_b')]
    fly([(scenario, outs[0])])
    fly([(scenario, outs[1])])
    fly([(scenario, outs[2]), (scenario, outs[3])])
    return scenario, outs


def test_every_recorded_stream_is_identical_run_after_run_and_two_at_once(missions):
    from fleet_analysis.determinism import first_difference, recorded_streams
    from fleet_analysis.topics import STEPPED_SUFFIXES
    _, outs = missions
    reference = recorded_streams(outs[0] / 'bag')
    assert {len(reference[f'/auv{i}/{s}']) for i in range(3) for s in STEPPED_SUFFIXES} == {STEPS}
    assert len(reference['/fleet/status']) == STEPS
    for out in outs[1:]:
        assert first_difference(reference, recorded_streams(out / 'bag')) is None, out.name


def test_metrics_are_identical_apart_from_wall_clock_fields(missions):
    from fleet_analysis.determinism import RUN_SPECIFIC_METRICS
    _, outs = missions
    metrics = [json.loads((out / 'metrics.json').read_text()) for out in outs]
    assert metrics[0]['deterministic'] is True, metrics[0]['nondeterminism']
    assert metrics[0]['lockstep_timeouts'] == 0 and metrics[0]['seed'] == 0
    assert metrics[0]['sim_time_end_s'] == pytest.approx(DURATION_S)
    for other in metrics[1:]:
        for key in set(metrics[0]) | set(other):
            if key not in RUN_SPECIFIC_METRICS:
                assert other.get(key) == metrics[0].get(key), key


def test_graph_states_equal_the_ros_free_closed_loop_bit_for_bit(missions):
    from fleet_scenario import scenario as scn
    from fleet_mission.closed_loop import ClosedLoop
    from fleet_analysis.determinism import closed_loop_states, first_state_difference, odometry_states, recorded_streams
    scenario, outs = missions
    loop = ClosedLoop(scn.load(scenario))
    core = closed_loop_states(loop.run(DURATION_S, keep=True))
    graph = odometry_states(outs[0] / 'bag', loop.names)
    assert core.shape == (STEPS, 3, 13)
    assert first_state_difference(graph, core) is None
    # ideal navigation: the vehicles' odom is the ground truth, message for message
    streams = recorded_streams(outs[0] / 'bag')
    assert all(streams[f'/{v}/odom'] == streams[f'/{v}/ground_truth/odom'] for v in loop.names)


def test_a_barrier_timeout_makes_the_run_not_deterministic_and_says_who(tmp_path):
    """A controller frozen (SIGSTOP) longer than lockstep_timeout_s: the simulator gives up on it,
    the mission goes on, and metrics.json and the summary say the run is not deterministic.
    (3.5 s: above the controllers' default mu_wait_s, which it must exceed; and with 0.3 s a loaded
    CI machine once stalled the whole graph that long, and the run rightly named all three vehicles,
    so the test could not say who was frozen.)"""
    import os
    import signal
    import time
    from faults_helpers import child_pid_with_arg, finish
    scenario = scenario_file(tmp_path, **{'mission.duration_s': 20.0, 'simulation.lockstep_timeout_s': 3.5})
    out = tmp_path / 'run'
    proc, sim_log = start_and_wait_for_the_clock(scenario, out, '--seed', '7')
    deadline = time.monotonic() + 120
    controller = child_pid_with_arg(proc.pid, '__ns:=/auv1')
    assert controller is not None, 'no controller process for auv1'
    os.kill(controller, signal.SIGSTOP)
    try:
        while time.monotonic() < deadline and 'no command stamped' not in sim_log.read_text():
            time.sleep(0.05)
    finally:
        os.kill(controller, signal.SIGCONT)
    stdout, stderr = finish(proc, 300)
    assert proc.returncode == 0, stdout + stderr
    metrics = json.loads((out / 'metrics.json').read_text())
    # (every assertion says what the run did: this test failed once and left nothing to read)
    verdict = {key: metrics.get(key) for key in ('deterministic', 'lockstep_timeouts', 'lockstep_timeout_vehicles',
                                                 'nondeterminism')}
    assert metrics['deterministic'] is False, verdict
    assert metrics['lockstep_timeouts'] >= 1 and metrics['lockstep_timeout_vehicles'] == ['auv1'], verdict
    assert any('lockstep timeouts' in reason and 'auv1' in reason for reason in metrics['nondeterminism']), verdict
    assert 'NOT deterministic' in stdout and 'auv1' in stdout, stdout
    assert metrics['seed'] == 7
    metadata = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())
    assert metadata['rosbag2_bagfile_information']['custom_data']['seed'] == '7'


def test_a_stalled_recorder_is_waited_for_and_never_loses_silently(tmp_path):
    """The recorder frozen (SIGSTOP) for 1.5 s, less than lockstep_timeout_s: the simulator holds its
    next step (the recorder is in the loop, recorder_max_lag_steps) instead of running ~300 steps past
    a reader that acknowledges nothing (its publishers keep 100, so before the gate 379 steps were
    lost). DDS may still drop the ~9 samples sent while the reader was stopped (3 of 15 tries,
    docs/DESIGN.md 1.5): then the recording says so, stream by stream, and is not deterministic.
    (The 1.5 s are the stimulus; what is asserted is read after the mission ended.)"""
    import os
    import signal
    import time
    from faults_helpers import child_pid_with_arg, finish
    from fleet_analysis.report import load_mission
    # The barrier's timeout (which the recorder wait shares) well above the stall: on a loaded
    # machine the recorder may need a moment more to catch up, and that must not count as expired.
    scenario = scenario_file(tmp_path, **{'mission.duration_s': DURATION_S, 'simulation.lockstep_timeout_s': 10.0})
    out = tmp_path / 'run'
    proc, _ = start_and_wait_for_the_clock(scenario, out, '--quiet')
    recorder = child_pid_with_arg(proc.pid, 'fleet_mission.recorder')
    assert recorder is not None, 'no recorder process'
    # Mid-mission, past the first recorder_max_lag_steps (a stall inside that first window lost the
    # window's last 2 steps in 1 of ~6 tries here: docs/DESIGN.md section 1.5).
    time.sleep(0.4)
    os.kill(recorder, signal.SIGSTOP)
    try:
        time.sleep(1.5)
    finally:
        os.kill(recorder, signal.SIGCONT)
    stdout, stderr = finish(proc, 300)
    assert proc.returncode == 0, stdout + stderr
    metrics = json.loads((out / 'metrics.json').read_text())
    held = load_mission(out / 'bag').diagnostic_values[('fleet_sim: inputs', 'fleet_sim')]
    assert int(held['steps held for the recorder']) >= 1           # the clock waited for the frozen recorder
    missing = {reason.split(':')[0]: int(reason.split(': ')[1].split()[0])
               for reason in metrics['nondeterminism'] if 'steps missing from the recording' in reason}
    # At most what the gate let through while the recorder was stopped (unless its wait expired), and
    # never silently.
    if held['recorder waits expired'] == '0':
        assert all(steps <= 11 for steps in missing.values()), missing
    assert metrics['messages_lost'] >= sum(missing.values()), (metrics['messages_lost'], missing)
    if metrics['messages_lost'] == 0:
        assert not missing and held['recorder waits expired'] == '0', metrics['nondeterminism']
    else:
        assert metrics['deterministic'] is False


def test_the_paper_exact_mode_through_the_graph_equals_its_closed_loop(tmp_path):
    """paper_spiral_exact.yaml at 60 s: the supervisor pairs each vehicle's water_velocity with its
    odometry of the same step, so the water-relative path task (31) flies bit for bit as in the
    closed loop (whose full-length figures test_path_velocity.py checks)."""
    from faults_helpers import paper_data
    from fleet_scenario import scenario as scn
    from fleet_mission.closed_loop import ClosedLoop
    from fleet_analysis.determinism import closed_loop_states, first_state_difference, odometry_states
    from harness import REPO
    exact = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_spiral_exact.yaml').read_text())
    assert (exact['supervisor']['path_velocity'], exact['supervisor']['obstacle_avoidance']['cone_profile']) == \
        ('relative', 'paper')
    data = paper_data(**{'name': exact['name'], 'mission.duration_s': DURATION_S,
                         'supervisor.path_velocity': 'relative',
                         'supervisor.obstacle_avoidance': exact['supervisor']['obstacle_avoidance']})
    scenario = tmp_path / 'exact.yaml'
    scenario.write_text(yaml.safe_dump(data, sort_keys=False))
    fly([(scenario, tmp_path / 'run')])
    metrics = json.loads((tmp_path / 'run' / 'metrics.json').read_text())
    assert metrics['deterministic'] is True, metrics['nondeterminism']
    loop = ClosedLoop(scn.load(scenario))
    assert loop.supervisor.config.path_velocity == 'relative'
    core = closed_loop_states(loop.run(DURATION_S, keep=True))
    assert first_state_difference(odometry_states(tmp_path / 'run' / 'bag', loop.names), core) is None
