"""fleet_mission run --foxglove: a real Foxglove WebSocket client watches a running mission.

The client (test/foxglove_client, node with Foxglove's own @foxglove/ws-protocol and CDR
decoder, installed by `npm ci` on first use) subscribes to /fleet/status, /tf and the latched
/tf_static and decodes what it receives; a second client subscribes to everything and stops
reading. The mission must end as usual, on its own timeline. A port in use is an error before
anything starts.
"""
import json
import shutil
import socket
import subprocess
import time

import pytest

from faults_helpers import scenario_file
from harness import REPO

CLIENT = REPO / 'test' / 'foxglove_client'


def fleet_mission_argv(*args):
    from fleet_mission.processes import find_executable
    return [find_executable('fleet_mission', 'fleet_mission'), *map(str, args)]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.fixture(scope='module')
def node_client():
    """The client's node_modules (npm ci from the pinned package-lock.json, once)."""
    if shutil.which('node') is None or shutil.which('npm') is None:
        pytest.skip('needs node and npm for the Foxglove WebSocket client (apt-get install nodejs npm)')
    stamp = CLIENT / 'node_modules' / '.package-lock.json'
    if not stamp.is_file() or stamp.stat().st_mtime < (CLIENT / 'package-lock.json').stat().st_mtime:
        out = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund'], cwd=CLIENT, capture_output=True,
                             text=True, timeout=600)
        if out.returncode != 0:
            pytest.skip(f'npm ci could not install the client (it needs the npm registry): {out.stderr[-500:]}')
    return ['node', str(CLIENT / 'client.js')]


@pytest.fixture(scope='module')
def foxglove_sdk():
    try:
        import foxglove  # noqa: F401
    except ImportError:
        pytest.skip('foxglove-sdk is not installed: .venv/bin/pip install -r tools/requirements-viz.txt')


def wait_for_port(port, proc, timeout_s=120.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            with socket.create_connection(('127.0.0.1', port), timeout=0.5):
                return True
        except OSError:
            time.sleep(0.2)
    return False


@pytest.mark.ros
def test_a_foxglove_client_decodes_status_and_tf_while_a_stalled_one_costs_nothing(
        tmp_path, node_client, foxglove_sdk):
    # 60 s of sim time (600 steps of /tf and /fleet/status): a client that joins late still gets 3 of each.
    scenario = scenario_file(tmp_path, 'scenario.yaml', **{'mission.duration_s': 60.0})
    port, out = free_port(), tmp_path / 'run'
    mission = subprocess.Popen(fleet_mission_argv('run', scenario, '--out', out, '--foxglove', port),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stalled = None
    try:
        assert wait_for_port(port, mission), 'the live view never listened: ' + (mission.stdout.read() or '')
        stalled = subprocess.Popen([*node_client, 'stall', f'ws://127.0.0.1:{port}', '60'],
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        decoded = subprocess.run([*node_client, 'decode', f'ws://127.0.0.1:{port}', '3',
                                  '/fleet/status', '/tf', '/tf_static=1'],
                                 capture_output=True, text=True, timeout=180)
        log, _ = mission.communicate(timeout=600)
        stalled_through = stalled.poll() is None      # still connected, not reading, at the end
    finally:
        for proc in (mission, stalled):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
    assert decoded.returncode == 0, decoded.stderr + '\n' + log
    messages = [json.loads(line) for line in decoded.stdout.splitlines()]
    by_topic = {}
    for m in messages:
        by_topic.setdefault(m['topic'], []).append(m)
    assert {t: len(v) for t, v in by_topic.items()} == {'/fleet/status': 3, '/tf': 3, '/tf_static': 1}
    for m in by_topic['/fleet/status']:
        status = m['message']
        assert m['schema'] == 'fleet_msgs/msg/FleetStatus'
        assert status['vehicle_names'] == ['auv0', 'auv1', 'auv2'] and status['header']['frame_id'] == 'world_ned'
        stamp_ns = status['header']['stamp']['sec'] * 10**9 + status['header']['stamp']['nanosec']
        assert int(m['logTime']) == stamp_ns <= 60 * 10**9      # the live view is on sim time too
    for m in by_topic['/tf']:
        frames = [(t['header']['frame_id'], t['child_frame_id']) for t in m['message']['transforms']]
        assert frames == [('world_ned', f'auv{i}/base_link_frd') for i in range(3)]
    # /tf_static was published long before the client joined: the server re-sends it (latched).
    static = by_topic['/tf_static'][0]['message']['transforms']
    assert static[0]['header']['frame_id'] == 'map' and static[0]['child_frame_id'] == 'world_ned'
    # The stalled client neither stopped nor failed the mission, which ended at its time limit.
    assert mission.returncode == 0, log
    outcome = json.loads((out / 'mission.json').read_text())
    assert outcome['exit_reason'] == 'time limit'
    assert outcome['node_exit_codes']['recorder'] == 0, log     # nor held the recorder at its end
    assert stalled_through, stalled.stdout.read()


def test_a_port_in_use_is_an_error_before_anything_starts(tmp_path, foxglove_sdk):
    scenario = scenario_file(tmp_path, 'scenario.yaml', **{'mission.duration_s': 5.0})
    with socket.socket() as busy:
        busy.bind(('127.0.0.1', 0))
        busy.listen()
        port = busy.getsockname()[1]
        result = subprocess.run(fleet_mission_argv('run', scenario, '--out', tmp_path / 'run', '--foxglove', port),
                                capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert f'--foxglove: port {port} on 127.0.0.1 is in use' in result.stderr
    assert not (tmp_path / 'run' / 'logs').exists() and not (tmp_path / 'run' / 'mission.json').exists()


def test_the_live_view_needs_the_recording(tmp_path, foxglove_sdk):
    scenario = scenario_file(tmp_path, 'scenario.yaml', **{'mission.duration_s': 5.0})
    result = subprocess.run(fleet_mission_argv('run', scenario, '--out', tmp_path / 'run', '--no-record',
                                               '--foxglove'), capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and 'drop --no-record' in result.stderr
