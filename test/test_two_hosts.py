"""The fleet split across two machines, on one host: the vehicles' controllers in one network
namespace, topside (simulator, supervisor, recorder) in another, joined by a veth pair with
addresses of its own (fleet_mission.netns: 10.77.0.1/24 topside, 10.77.0.2/24 the vehicles).

DDS between them is what it would be between machines: subnet discovery
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, multicast over the veth) and UDP only
(``dds/udp_only.xml``), so no sample can take shared memory (Fast DDS would wherever it judges two
participants to be on one host; here their addresses differ and it did not: with shared memory
added to the profile, the vehicles' end received the same ~2.3 MB in one run).
A 40 s lockstep paper mission recorded topside equals the single-host ``fleet_mission run`` of the
same scenario and seed bit for bit: every stepped stream and /fleet/status, and the metrics.
That the samples really crossed the veth: every node runs in its own side's namespace
(/proc/<pid>/ns/net), and the vehicles' end of the veth received at least the bytes of every
recorded state and supervisor command and sent at least those of every recorded controller output.
Skipped where network namespaces cannot be created (needs root: CAP_SYS_ADMIN and CAP_NET_ADMIN).
"""
import json
import os
import secrets
import subprocess
import time

import pytest

from faults_helpers import PATIENT_LOCKSTEP, finish, fleet_mission_popen, scenario_file

pytestmark = pytest.mark.ros

DURATION_S = 40.0
STEPS = int(DURATION_S * 10) + 1       # the paper scenario's state rate is 10 Hz; t = 0 included
#: Per-vehicle streams a controller takes from topside, and those it sends there.
TO_VEHICLES = ('odom', 'water_velocity', 'hand_accel_cmd')
FROM_VEHICLES = ('wrench_cmd', 'hand_state')


@pytest.fixture
def link():
    """Topside and vehicle namespaces (names unique to this run), removed after the test."""
    from fleet_mission.netns import NetnsUnavailable, VethLink
    veth = VethLink(f'auvfleet-{os.getpid()}-{secrets.token_hex(2)}')
    try:
        veth.create()
    except NetnsUnavailable as err:
        pytest.skip(f'network namespaces are not available here ({err}); the split across two '
                    'namespaces needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN)')
    try:
        yield veth
    finally:
        veth.close()


@pytest.fixture
def split_procs(tmp_path, link, ros_domain):
    """Processes of both sides: subnet discovery, UDP only; stopped before the namespaces go."""
    from fleet_mission.processes import PROFILE_VARIABLES, UDP_ONLY_PROFILE, ros_environment
    from harness import stopped_process_group
    env = ros_environment(ros_domain, localhost_only=False)
    env.update({variable: str(UDP_ONLY_PROFILE) for variable in PROFILE_VARIABLES})
    with stopped_process_group(tmp_path / 'logs', env) as group:
        yield group


def start_split(procs, link, scenario, params, out):
    """Topside: the recorder (``fleet_mission record``), the supervisor, the simulator waiting for
    it; the vehicles: one controller each. -> {side: [processes]}

    As ``fleet_mission run`` starts them, the nodes stay at the end (``STAY_AT_END``) until the
    recorder holds the last step: over a network the last samples may still need a repair then,
    which a publisher that has exited cannot send."""
    from fleet_mission.mission import STAY_AT_END
    from fleet_mission.netns import in_namespace
    from fleet_mission.processes import find_executable
    topside, vehicles = (in_namespace(end.namespace, []) for end in link.ends)
    started = {'topside': [procs.start('recorder', [*topside, find_executable('fleet_mission', 'fleet_mission'),
                                                    'record', str(scenario), '--out', str(out),
                                                    '--network', 'multi-host'])],
               'vehicles': []}
    started['topside'].append(procs.start_node('nsb_supervisor', 'nsb_controller', 'nsb_supervisor',
                                               ['--params-file', str(params['supervisor']), *STAY_AT_END],
                                               prefix=topside))
    for name in ('auv0', 'auv1', 'auv2'):
        started['vehicles'].append(procs.start_node(
            f'controller_{name}', 'hand_position_ctrl', 'hand_position_controller',
            ['--params-file', str(params['controller']), *STAY_AT_END, '-r', f'__ns:=/{name}'],
            prefix=vehicles))
    started['topside'].append(procs.start_node('fleet_sim', 'auv_fleet_sim', 'fleet_sim',
                                               ['--params-file', str(params['fleet_sim']), *STAY_AT_END,
                                                '-p', 'wait_for_recorder:=true'], prefix=topside))
    return started


def wait_for_the_clock(sim, timeout_s=120.0):
    """Once the simulator starts the clock every node is in the graph (and past ``ip netns exec``)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and sim.poll() is None and 'starting the clock' not in sim.log_path.read_text():
        time.sleep(0.05)
    return 'starting the clock' in sim.log_path.read_text()


def finish_after_the_recorder(procs, started, timeout_s=180.0):
    """Once the recorder closed the bag (by itself, at the last step), stop the nodes as
    ``fleet_mission run`` does. -> {process: exit code}, the recorder's first; None: still running."""
    recorder, *nodes = started['topside'] + started['vehicles']
    try:
        recorder.popen.wait(timeout_s)
    except subprocess.TimeoutExpired:
        pass
    codes = {recorder.name: recorder.poll(), **{p.name: p.poll() for p in nodes}}   # None: alive at the end
    for proc in nodes:
        procs.stop(proc)
    return codes


def recorded_bytes(bag_dir, suffixes):
    """Bytes of every recorded sample of the vehicles' streams ``suffixes`` (serialized CDR)."""
    from rosbags.rosbag2 import Reader
    with Reader(bag_dir) as reader:
        wanted = [c for c in reader.connections if c.topic.rsplit('/', 1)[-1] in suffixes]
        return sum(len(raw) for _, _, raw in reader.messages(connections=wanted))


def udp_errors(link):
    """{namespace: Udp counters of its /proc/net/snmp} (RcvbufErrors: datagrams a full socket dropped)."""
    counters = {}
    for end in link.ends:
        text = subprocess.run(['ip', 'netns', 'exec', end.namespace, 'cat', '/proc/net/snmp'],
                              capture_output=True, text=True, timeout=30).stdout
        names, values = [line.split()[1:] for line in text.splitlines() if line.startswith('Udp:')]
        counters[end.namespace] = {k: int(v) for k, v in zip(names, values) if k.endswith('Errors')}
    return counters


def fleet_mission(*args, timeout=300):
    from fleet_mission.processes import find_executable
    return subprocess.run([find_executable('fleet_mission', 'fleet_mission'), *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def test_a_fleet_split_over_a_veth_flies_the_single_host_mission_bit_for_bit(tmp_path, link, split_procs):
    from fleet_analysis.determinism import RUN_SPECIFIC_METRICS, first_difference, recorded_streams
    from fleet_mission.params_files import write_params_files
    from fleet_scenario import scenario as scn
    scenario = scenario_file(tmp_path, **{**PATIENT_LOCKSTEP, 'mission.duration_s': DURATION_S})
    single = fleet_mission_popen(scenario, tmp_path / 'single')
    stdout, stderr = finish(single, 300)
    assert single.returncode == 0, stdout + stderr
    params = write_params_files(scn.load(scenario), tmp_path / 'params')
    for path in params.values():               # the files fleet_mission run started its nodes with
        assert path.read_text() == (tmp_path / 'single' / 'params' / path.name).read_text(), path.name

    split = tmp_path / 'split'
    started = start_split(split_procs, link, scenario, params, split)
    sim = started['topside'][-1]
    assert wait_for_the_clock(sim), sim.log_tail()
    topside, vehicles = link.ends
    placed = {p.name: link.holds(end, p.pid) for side, end in (('topside', topside), ('vehicles', vehicles))
              for p in started[side]}
    assert all(placed.values()), placed
    codes = finish_after_the_recorder(split_procs, started)
    assert codes == {'recorder': 0, **{name: None for name in codes if name != 'recorder'}}, \
        sim.log_tail() + started['topside'][0].log_tail()
    assert 'starting without' not in sim.log_path.read_text()

    counters, drops = link.statistics(vehicles), udp_errors(link)
    assert counters['rx_bytes'] >= recorded_bytes(split / 'bag', TO_VEHICLES), counters
    assert counters['tx_bytes'] >= recorded_bytes(split / 'bag', FROM_VEHICLES), counters

    reference = recorded_streams(tmp_path / 'single' / 'bag')
    assert {len(reference[f'/auv{i}/{s}']) for i in range(3) for s in (*TO_VEHICLES, *FROM_VEHICLES)} == {STEPS}
    assert first_difference(reference, recorded_streams(split / 'bag')) is None, drops
    report = fleet_mission('report', split)
    assert report.returncode == 0, report.stderr
    by_run, by_split = (json.loads((tmp_path / d / 'metrics.json').read_text()) for d in ('single', 'split'))
    assert by_split['deterministic'] is True, (by_split['nondeterminism'], drops)
    differing = [key for key in set(by_run) | set(by_split)
                 if key not in (*RUN_SPECIFIC_METRICS, 'exit_reason') and by_run.get(key) != by_split.get(key)]
    assert differing == []
