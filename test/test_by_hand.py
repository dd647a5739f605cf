"""The by-hand workflow: the parameter files a mission leaves in runs/<name>/params/ start the
nodes as the README says, they run to the end time with no start-up wait and exit by themselves
(``exit_at_end``), ``fleet_mission record`` records them as ``run`` would, and ``fleet_mission
report`` turns that recording into the same metrics as ``fleet_mission run``."""
import json
import subprocess
import time

import pytest

from faults_helpers import PATIENT_LOCKSTEP, scenario_file

pytestmark = pytest.mark.ros


def fleet_mission(*args, timeout=300):
    from fleet_mission.processes import find_executable
    return subprocess.run([find_executable('fleet_mission', 'fleet_mission'), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def start_nodes_by_hand(procs, params, sim_extra=()):
    """The README's commands, one process per node (ros2 run <pkg> <exe> = the executable on PATH)."""
    started = [
        procs.start_node('nsb_supervisor', 'nsb_controller', 'nsb_supervisor',
                         ['--params-file', str(params / 'nsb_supervisor.yaml')]),
        procs.start_node('controller_auv0', 'hand_position_ctrl', 'hand_position_controller',
                         ['--params-file', str(params / 'hand_position_controller.yaml'), '-r', '__ns:=/auv0']),
        procs.start_node('controllers_auv1_auv2', 'hand_position_ctrl', 'hand_position_controller',
                         ['--params-file', str(params / 'hand_position_controller.yaml')],
                         args=['--vehicles', 'auv1', 'auv2'])]
    sim = procs.start_node('fleet_sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(params / 'fleet_sim.yaml'), *sim_extra])
    return started + [sim]


def wait_all_exit(processes, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(p.poll() is None for p in processes):
        time.sleep(0.1)
    return {p.name: p.poll() for p in processes}


def test_nodes_started_by_hand_run_to_the_end_time_and_exit(tmp_path, procs):
    scenario = scenario_file(tmp_path, **{'mission.duration_s': 5.0})
    result = fleet_mission('run', scenario, '--out', tmp_path / 'run', '--no-record', '--quiet')
    assert result.returncode == 0, result.stderr
    nodes = start_nodes_by_hand(procs, tmp_path / 'run' / 'params')
    exits = wait_all_exit(nodes, 120)
    sim_log = nodes[-1].log_path.read_text()
    assert exits == {p.name: 0 for p in nodes}, sim_log
    assert 'starting the clock' in sim_log and 'starting without' not in sim_log, sim_log
    assert 'end time 5 s reached, last step complete (every vehicle answered); exiting' in sim_log
    assert 'no command stamped' not in sim_log


def test_recorded_by_hand_the_report_equals_fleet_mission_run(tmp_path, procs):
    from fleet_analysis.determinism import RUN_SPECIFIC_METRICS
    scenario = scenario_file(tmp_path, **{**PATIENT_LOCKSTEP, 'mission.duration_s': 20.0})
    result = fleet_mission('run', scenario, '--out', tmp_path / 'run', '--quiet')
    assert result.returncode == 0, result.stderr
    hand = tmp_path / 'by_hand'
    recorder = procs.start('recorder', [*_fleet_mission_argv(), 'record', str(scenario), '--out', str(hand)])
    nodes = start_nodes_by_hand(procs, tmp_path / 'run' / 'params', ['-p', 'wait_for_recorder:=true'])
    exits = wait_all_exit([recorder, *nodes], 180)
    assert exits == {p.name: 0 for p in [recorder, *nodes]}, recorder.log_tail() + nodes[-1].log_tail()
    report = fleet_mission('report', hand)
    assert report.returncode == 0, report.stderr
    by_run = json.loads((tmp_path / 'run' / 'metrics.json').read_text())
    by_hand = json.loads((hand / 'metrics.json').read_text())
    assert by_hand['deterministic'] is True, by_hand['nondeterminism']
    differing = [key for key in set(by_run) | set(by_hand)
                 if key not in (*RUN_SPECIFIC_METRICS, 'exit_reason') and by_run.get(key) != by_hand.get(key)]
    assert differing == []


def _fleet_mission_argv():
    from fleet_mission.processes import find_executable
    return [find_executable('fleet_mission', 'fleet_mission')]
