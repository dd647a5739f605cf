"""Process layouts and record profiles change how a mission runs, never what it computes.

The 60 s paper mission is flown per node (the reference), grouped (the three controllers in one
process), single (every node and the recorder in one fleet_container, with the in-process
delivery and without it) and with the two smaller record profiles: every stream a run records
is the reference's, bit for bit, and the metrics are the reference's apart from wall-clock
fields and what a profile does not record. ``make bench``
measures what each layout costs."""
import json
import subprocess

import pytest
import yaml

from faults_helpers import PATIENT_LOCKSTEP, scenario_file

pytestmark = pytest.mark.ros

DURATION_S = 60.0
RUNS = {   # name -> scenario changes
    'per_node': {},
    'grouped': {'mission.process_layout': 'grouped', 'vehicles.controllers_per_process': 3},
    'single': {'mission.process_layout': 'single'},
    'single_dds': {'mission.process_layout': 'single', 'mission.in_process_delivery': False},
    'single_states': {'mission.process_layout': 'single', 'mission.record_profile': 'states'},
    'minimal': {'mission.record_profile': 'minimal'},
}


def fly(scenario, out, *options):
    from fleet_mission.processes import find_executable
    done = subprocess.run([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario),
                           '--out', str(out), '--quiet', *options], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp('layouts')
    return {name: fly(scenario_file(base, f'{name}.yaml', **{**PATIENT_LOCKSTEP, 'mission.duration_s': DURATION_S,
                                                             **changes}),
                      base / name)
            for name, changes in RUNS.items()}


def metrics(out):
    return json.loads((out / 'metrics.json').read_text())


@pytest.mark.parametrize('name', ['grouped', 'single', 'single_dds', 'single_states', 'minimal'])
def test_every_stream_a_layout_or_profile_records_is_the_reference_bit_for_bit(runs, name):
    from fleet_analysis.determinism import recorded_streams
    reference = recorded_streams(runs['per_node'] / 'bag')
    streams = recorded_streams(runs[name] / 'bag')
    assert streams, name
    for topic, messages in streams.items():
        assert messages == reference[topic], f'{name}: {topic}'


@pytest.mark.parametrize('name', ['grouped', 'single', 'single_dds'])
def test_layouts_give_the_reference_metrics(runs, name):
    from fleet_analysis.determinism import RUN_SPECIFIC_METRICS
    reference, other = metrics(runs['per_node']), metrics(runs[name])
    assert reference['deterministic'] is True, reference['nondeterminism']
    for key in set(reference) | set(other):
        if key not in RUN_SPECIFIC_METRICS:
            assert other.get(key) == reference.get(key), key


@pytest.mark.parametrize('name, in_process', [('single', True), ('single_dds', False)])
def test_the_single_layout_delivers_in_process_unless_told_not_to(runs, name, in_process):
    manifest = yaml.safe_load((runs[name] / 'params' / 'fleet_container.yaml').read_text())
    assert manifest['in_process'] is in_process
    log = (runs[name] / 'logs' / 'fleet_container.log').read_text()
    line = next((line for line in log.splitlines() if 'in-process delivery:' in line), None)
    if not in_process:
        assert line is None, line
        return
    # 60 s at 10 Hz: each vehicle's odom alone reaches its controller, the supervisor and the bag.
    handed_over = int(line.split('delivery: ')[1].split()[0])
    assert handed_over >= 600 * 3 * 3, line


def test_the_container_says_how_long_destroying_its_nodes_took(runs):
    """The wait at a large mission's end (Fast DDS's teardown) is explained in the log: the
    recorder and the five nodes of the paper mission (simulator, supervisor, three controllers)."""
    log = (runs['single'] / 'logs' / 'fleet_container.log').read_text()
    line = next((line for line in log.splitlines() if 'nodes destroyed in' in line), None)
    assert line is not None and line.startswith('fleet_container: 6 nodes destroyed in '), log[-2000:]
    assert float(line.split(' in ')[1].rstrip(' s')) >= 0.0


def test_each_layout_runs_the_processes_it_names(runs):
    processes = {name: set(json.loads((out / 'mission.json').read_text())['node_exit_codes'])
                 for name, out in runs.items()}
    assert processes['single'] == processes['single_dds'] == {'fleet_container'}
    assert processes['grouped'] == {'recorder', 'nsb_supervisor', 'fleet_sim', 'hand_position_controller_auv0-auv2'}
    assert processes['per_node'] == {'recorder', 'nsb_supervisor', 'fleet_sim', *(
        f'hand_position_controller_auv{i}' for i in range(3))}


@pytest.mark.parametrize('name, absent, present', [
    ('single_states', ['/tf', '/fleet/markers', '/auv0/wrench_cmd', '/auv2/hand_accel_cmd'],
     ['/auv1/odom', '/auv1/water_velocity', '/auv1/hand_state', '/fleet/status', '/tf_static']),
    ('minimal', ['/tf', '/tf_static', '/auv0/hand_state', '/auv0/wrench_cmd', '/fleet/markers'],
     ['/auv2/odom', '/auv2/water_velocity', '/fleet/status', '/obstacles', '/clock']),
])
def test_a_record_profile_records_its_topics_only(runs, name, absent, present):
    counts = metrics(runs[name])['message_counts']
    assert not [t for t in absent if counts.get(t)], counts
    assert all(counts.get(t) for t in present), counts
    assert metrics(runs[name])['missing_topics'] == []
    # The clock started once every link was matched, not after startup_timeout_s without one.
    log = next((runs[name] / 'logs').glob('fleet_[cs]*.log')).read_text()
    assert 'starting the clock' in log and 'starting without' not in log, log[-2000:]


def test_the_states_profile_keeps_the_mission_metrics(runs):
    reference, states = metrics(runs['per_node']), metrics(runs['single_states'])
    for key in ('min_inter_vehicle_distance_m', 'min_inter_vehicle_distance_body_m', 'min_obstacle_clearance_m',
                'formation_error_final_m', 'path_error_final_m', 'thrust_saturated_s', 'deterministic'):
        assert states[key] == reference[key], key


def test_the_minimal_profile_says_what_it_cannot_measure(runs):
    reference, minimal = metrics(runs['per_node']), metrics(runs['minimal'])
    assert minimal['min_inter_vehicle_distance_m'] is None and minimal['thrust_saturated_s']['total'] is None
    assert any('inter-vehicle distance unavailable' in note for note in minimal['notes']), minimal['notes']
    assert minimal['min_obstacle_clearance_m'] == reference['min_obstacle_clearance_body_m']
    assert minimal['formation_error_final_m'] == reference['formation_error_final_m']


# ------------------------------------------------------------------ fleet_container by hand
def container_manifest(tmp_path, duration_s=5.0, **sim_overrides):
    """A manifest of the paper mission's nodes, as a user writes one (exit at the end, no recorder)."""
    from fleet_mission.container import write_manifest
    from fleet_scenario import scenario as scn
    sc = scn.load(scenario_file(tmp_path, **{'mission.duration_s': duration_s}))
    files = {'sup': scn.write_params_file(tmp_path / 'sup.yaml', scn.supervisor_parameters(sc), False),
             'ctrl': scn.write_params_file(tmp_path / 'ctrl.yaml', scn.controller_parameters(sc), False),
             'sim': scn.write_params_file(tmp_path / 'sim.yaml', {**scn.simulator_parameters(sc), **sim_overrides},
                                          False)}
    entries = [{'kind': 'nsb_supervisor', 'ros_args': ['--params-file', str(files['sup'])]}]
    entries += [{'kind': 'hand_position_controller', 'namespace': name,
                 'ros_args': ['--params-file', str(files['ctrl'])]} for name in sc.vehicle_names]
    entries.append({'kind': 'fleet_sim', 'ros_args': ['--params-file', str(files['sim'])]})
    return write_manifest(tmp_path / 'container.yaml', entries)


def test_a_container_started_by_hand_shows_every_node_and_ends_by_itself(tmp_path, procs, ros_in_test):
    from harness import make_node, spin_until
    from nav_msgs.msg import Odometry
    from geometry_msgs.msg import TwistStamped
    from fleet_common.qos import STATE_QOS
    manifest = container_manifest(tmp_path, startup_state_readers=3, startup_water_readers=2)
    observer, executor = make_node(ros_in_test, 'layout_observer')
    # The simulator's clock waits for these readers too (one more per state topic): the container
    # cannot finish before the observer is in its graph.
    for name in ('auv0', 'auv1', 'auv2'):
        observer.create_subscription(Odometry, f'/{name}/odom', lambda _: None, STATE_QOS)
        observer.create_subscription(TwistStamped, f'/{name}/water_velocity', lambda _: None, STATE_QOS)
    proc = procs.start_node('fleet_container', 'fleet_mission', 'fleet_container', args=[str(manifest)])
    expected = {'/nsb_supervisor', '/fleet_sim', '/auv0/hand_position_controller',
                '/auv1/hand_position_controller', '/auv2/hand_position_controller'}

    def seen():
        return {f'{ns.rstrip("/")}/{name}' for name, ns in observer.get_node_names_and_namespaces()}
    assert spin_until(executor, lambda: expected <= seen(), 60, watch=[proc]), (seen(), proc.log_tail())
    assert proc.popen.wait(120) == 0, proc.log_tail()
    assert 'end time 5 s reached' in proc.log_path.read_text()


@pytest.mark.parametrize('change, words', [
    (lambda m: m['nodes'].append({'kind': 'planner'}), ['nodes[5].kind', "'planner'"]),
    (lambda m: m['nodes'][0]['ros_args'].extend(['-p', 'rate_hz:=-3.0']), ['nsb_supervisor', 'rate_hz']),
    (lambda m: m['nodes'][1]['ros_args'].extend(['-p', 'hand_length_m:=0.001']),
     ['auv0/hand_position_controller', 'hand_length_m']),
])
def test_an_invalid_container_exits_2_naming_the_node_and_field(tmp_path, procs, change, words):
    manifest_path = container_manifest(tmp_path)
    manifest = yaml.safe_load(manifest_path.read_text())
    change(manifest)
    manifest_path.write_text(yaml.safe_dump(manifest))
    proc = procs.start_node('fleet_container', 'fleet_mission', 'fleet_container', args=[str(manifest_path)])
    assert proc.popen.wait(60) == 2, proc.log_tail()
    log = proc.log_path.read_text()
    assert 'fleet_container: invalid configuration' in log and all(w in log for w in words), log
