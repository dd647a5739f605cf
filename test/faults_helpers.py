"""Helpers for the reliability tests (bad messages, faults, isolation): parameter files,
a /diagnostics collector, log inspection, the parameter service client, bag reading,
and a copy of the paper scenario with changes."""
from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path
from typing import Dict, List, Optional

import yaml

from harness import NOMINAL, REPO, make_node, params_file, spin_until

PAPER = REPO / 'config' / 'scenarios' / 'paper_spiral.yaml'
DT_NS = 100_000_000
DELETE = object()
#: Lockstep waits that no stall of a shared machine outlasts, for the tests that judge a run by its
#: bits: a wait that expires makes the run depend on timing (docs/DESIGN.md 1.5). The defaults were
#: 0.3 / 0.5 / 2 s when one expired in a fault-free run on a loaded 2-core VM; they are 2 / 3 / 5 s now,
#: and these are longer still. They cost nothing unless something fails. The nodes' order is kept:
#: the supervisor gives up first, then the controllers, then the simulator.
PATIENT_LOCKSTEP = {'supervisor.lockstep_wait_s': 5.0, 'controller.mu_wait_s': 7.5,
                    'simulation.lockstep_timeout_s': 10.0}
#: Short lockstep waits, in the same order, for the fault tests that time an outage in wall time: the
#: simulator's first wait for a muted vehicle's command (once per outage) then stops sim time for
#: 0.5 s, not the default 5 s.
QUICK_LOCKSTEP = {'supervisor.lockstep_wait_s': 0.2, 'controller.mu_wait_s': 0.35,
                  'simulation.lockstep_timeout_s': 0.5}


# ------------------------------------------------------------------------------------------ parameters
def paper_data(**changes) -> dict:
    """paper_spiral.yaml as a dict with an absolute vehicles.model and dotted-key changes."""
    data = yaml.safe_load(PAPER.read_text())
    data['vehicles']['model'] = str(REPO / 'config' / 'vehicles' / 'lauv_nominal.yaml')
    for dotted, value in changes.items():
        node = data
        *parents, leaf = dotted.split('.')
        for key in parents:
            node = node.setdefault(key, {})
        if value is DELETE:
            node.pop(leaf)
        else:
            node[leaf] = value
    return data


def scenario_file(tmp_path: Path, file_name: str = 'scenario.yaml', **changes) -> Path:
    path = tmp_path / file_name
    path.write_text(yaml.safe_dump(paper_data(**changes), sort_keys=False))
    return path


def supervisor_params(tmp_path: Path, name: str = 'sup.yaml', **extra) -> Path:
    """The paper scenario's supervisor parameters, as test_supervisor_node.py uses them."""
    from fleet_scenario import scenario as scn
    sc = scn.load(PAPER)
    params = scn.supervisor_parameters(sc)
    params.update({'lockstep_wait_s': 0.2, 'state_timeout_s': 0.5, **extra})
    return scn.write_params_file(tmp_path / name, params, use_sim_time=False)


def controller_params(tmp_path: Path, name: str = 'ctrl.yaml', **extra) -> Path:
    """As test_controller_node.py: mu sent with a state is always waited for (long mu wait),
    short mu timeout, failsafe thrust 1.5 N."""
    params = {'vehicle_model_file': str(NOMINAL), 'hand_length_m': 1.0, 'mu_timeout_s': 0.5,
              'mu_wait_s': 10.0, 'failsafe_thrust_n': 1.5, **extra}
    return params_file(tmp_path / name, '/**', params)


def sim_params(tmp_path: Path, names=('auv0', 'auv1'), name: str = 'sim.yaml', **overrides) -> Path:
    """As test_sim_node.py (two vehicles, a moving drifter)."""
    params = {
        'vehicles': list(names), 'vehicle_model_file': str(NOMINAL), 'physics_rate_hz': 100.0,
        'state_rate_hz': 10.0, 'time_mode': 'lockstep', 'current_ned': [0.0, 0.25, 0.05],
        'initial.position_ned': [0.0, 0.0, 10.0, 0.0, 30.0, 12.0][:3 * len(names)],
        'initial.euler_rad': [0.0, 0.0, 0.0, 0.0, 0.0, 0.3][:3 * len(names)],
        'initial.surge_mps': [1.0, 1.2][:len(names)], 'startup_delay_s': 0.2, 'lockstep_timeout_s': 1.0,
        'startup_state_readers': 1, 'startup_water_readers': 0,   # the test's own node reads odometry only
        'exit_at_end': False,                                      # hold the final state, as in fleet_mission
        'obstacles.ids': ['drifter'], 'obstacles.position_ned': [50.0, 10.0, 0.0],
        'obstacles.velocity_ned': [0.5, -0.25, 0.0], 'obstacles.radius_m': [5.0],
        'obstacles.avoidance_radius_m': [12.0]}
    params.update(overrides)
    return params_file(tmp_path / name, 'fleet_sim', params)


# ------------------------------------------------------------------------------------------ observers
class Diagnostics:
    """Latest key/value map per DiagnosticStatus name seen on /diagnostics."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        self.latest: Dict[str, Dict[str, str]] = {}
        self.messages = 0
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 50)

    def _on(self, msg):
        self.messages += 1
        for status in msg.status:
            self.latest[status.name] = {kv.key: kv.value for kv in status.values}

    def value(self, status: str, key: str, default=None):
        return self.latest.get(status, {}).get(key, default)

    def rejected(self, status: str, topic: str) -> int:
        return int(self.value(status, f'rejected {topic}', 0))


def warning_lines(log_path: Path, text: str) -> List[str]:
    return [line for line in log_path.read_text(errors='replace').splitlines()
            if 'WARN' in line and text in line]


def set_parameter(executor, node, service: str, name: str, value, timeout_s: float = 10.0):
    """Set one parameter through the standard SetParameters service, spinning `executor` (the
    one `node` is in); -> SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = node.create_client(SetParameters, service)
    try:
        assert client.wait_for_service(timeout_sec=timeout_s), f'{service} not available'
        request = SetParameters.Request()
        if isinstance(value, list) and not value:
            param = Parameter(name, Parameter.Type.STRING_ARRAY, [])
        else:
            param = Parameter(name, value=value)
        request.parameters = [param.to_parameter_msg()]
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        assert future.done(), f'{service}: no answer in {timeout_s} s'
        return future.result().results[0]
    finally:
        node.destroy_client(client)


def get_parameter(executor, node, service: str, name: str, timeout_s: float = 10.0):
    """Read one parameter through the standard GetParameters service (`service` ends in
    /get_parameters); -> its Python value."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    client = node.create_client(GetParameters, service)
    try:
        assert client.wait_for_service(timeout_sec=timeout_s), f'{service} not available'
        future = client.call_async(GetParameters.Request(names=[name]))
        executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        assert future.done(), f'{service}: no answer in {timeout_s} s'
        (value,) = future.result().values
        return parameter_value_to_python(value)
    finally:
        node.destroy_client(client)


# ------------------------------------------------------------------------------------------ bags and runs
def read_bag(bag_dir: Path, topics=None):
    """-> ({topic: count}, {topic: [(log_time_ns, decoded message)]} for the asked topics)."""
    from rosbags.rosbag2 import Reader
    from fleet_mission.recorder import build_typestore
    store = build_typestore()
    counts: Dict[str, int] = {}
    decoded: Dict[str, list] = {t: [] for t in (topics or [])}
    with Reader(bag_dir) as reader:
        for connection, log_ns, raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic in decoded:
                decoded[connection.topic].append((log_ns, store.deserialize_cdr(raw, connection.msgtype)))
    return counts, decoded


def recorded_steps(bag_dir):
    """{topic: sorted step numbers (stamp / 0.1 s) of its messages} for the stamped topics; a
    repeated stamp appears twice."""
    from rosbags.rosbag2 import Reader
    from fleet_mission.recorder import build_typestore
    store = build_typestore()
    steps = {}
    with Reader(bag_dir) as reader:
        for connection, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, connection.msgtype)
            stamp = getattr(getattr(msg, 'header', None), 'stamp', None)
            if stamp is not None:
                steps.setdefault(connection.topic, []).append(round((stamp.sec * 10**9 + stamp.nanosec) / 1e8))
    return {topic: sorted(values) for topic, values in steps.items()}


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def fleet_mission_popen(scenario: Path, out: Path, env=None) -> subprocess.Popen:
    from fleet_mission.processes import find_executable
    return subprocess.Popen([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario),
                             '--out', str(out), '--quiet'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def finish(proc: subprocess.Popen, timeout_s: float):
    """communicate() with a `fleet_mission run`; past the timeout, Ctrl-C it (it then stops its
    nodes and writes what it has), and only then kill it. -> (stdout, stderr)"""
    import signal
    try:
        return proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            stdout, stderr = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
        return stdout, stderr + f'\n[test] fleet_mission run did not finish within {timeout_s} s; interrupted'


def child_pid_with_arg(parent_pid: int, needle: str) -> Optional[int]:
    """The pid of a direct child of parent_pid whose command line contains needle (via /proc)."""
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
            ppid = int(stat.rsplit(')', 1)[1].split()[1])
            if ppid != parent_pid:
                continue
            cmdline = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except (OSError, ValueError, IndexError):
            continue
        if needle in cmdline:
            return int(entry.name)
    return None


def mission_json(out: Path) -> dict:
    return json.loads((out / 'mission.json').read_text())


# ------------------------------------------------------------------------------------------ a mission on a known domain
class MissionDomain:
    """Make `fleet_mission run` use a given (already reserved) ROS domain id, so that the test
    process can join the mission's graph: the orchestrator reserves ids with lock files in
    AUV_FLEET_LOCK_DIR; in a private lock folder every other id is held here."""

    def __init__(self, domain_id: int, lock_dir: Path):
        import fcntl
        from fleet_mission.processes import DOMAIN_ID_RANGE
        lock_dir.mkdir(parents=True, exist_ok=True)
        self._files = []
        for other in DOMAIN_ID_RANGE:
            if other == domain_id:
                continue
            handle = open(lock_dir / f'domain-{other}.lock', 'w')
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            self._files.append(handle)
        self.env = dict(os.environ, AUV_FLEET_LOCK_DIR=str(lock_dir))

    def close(self):
        for handle in self._files:
            handle.close()
        self._files = []


# ------------------------------------------------------------------------------------------ the graph, assembled here
class Graph:
    """Recorder, supervisor, one controller process per vehicle and the simulator, started
    with `procs` and the parameters fleet_scenario.scenario generates (as `fleet_mission run`
    does), plus an in-test node following /clock (tests may subscribe more with .node)."""

    def __init__(self, procs, context, tmp_path: Path, **changes):
        from fleet_scenario import scenario as scn
        self.procs = procs
        self.scenario = scn.load(scenario_file(tmp_path, **changes))
        self.names = list(self.scenario.vehicle_names)
        params = tmp_path / 'params'
        params.mkdir()
        self.sim_params = scn.write_params_file(params / 'fleet_sim.yaml', scn.simulator_parameters(self.scenario),
                                                False)
        self.ctrl_params = scn.write_params_file(params / 'hand_position_controller.yaml',
                                                 scn.controller_parameters(self.scenario), True)
        self.sup_params = scn.write_params_file(params / 'nsb_supervisor.yaml',
                                                scn.supervisor_parameters(self.scenario), True)
        self.bag = tmp_path / 'bag'
        self.node, self.executor = make_node(context, 'fault_watcher')
        self.clock: List[float] = []
        self.clock_sent_ns: List[int] = []      # wall time each /clock was published (DDS source time)
        from rosgraph_msgs.msg import Clock
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.node.create_subscription(Clock, '/clock', self._on_clock,
                                      QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        self.recorder = self.supervisor = self.sim = None
        self.controllers: Dict[str, object] = {}

    def _on_clock(self, msg, info):
        self.clock.append(msg.clock.sec + msg.clock.nanosec * 1e-9)
        self.clock_sent_ns.append(info['source_timestamp'])

    @property
    def processes(self):
        return [p for p in [self.recorder, self.supervisor, *self.controllers.values(), self.sim] if p]

    def start(self):
        import sys
        from fleet_analysis.topics import mission_topics as vehicle_topics
        self.recorder = self.procs.start('recorder', [sys.executable, '-m', 'fleet_mission.recorder', '--out',
                                                      str(self.bag), '--topics', *vehicle_topics(self.names)])
        self.supervisor = self.procs.start_node('nsb_supervisor', 'nsb_controller', 'nsb_supervisor',
                                                ['--params-file', str(self.sup_params)])
        for name in self.names:
            self.controllers[name] = self.procs.start_node(
                f'hand_position_controller_{name}', 'hand_position_ctrl', 'hand_position_controller',
                ['--params-file', str(self.ctrl_params), '-r', f'__ns:=/{name}'])
        expected = ['/fleet_recorder', '/nsb_supervisor'] + [f'/{n}/hand_position_controller' for n in self.names]

        def present():
            names = {f'{ns.rstrip("/")}/{n}' for n, ns in self.node.get_node_names_and_namespaces()}
            return all(e in names for e in expected)
        assert spin_until(self.executor, present, 60, step_s=0.1, watch=self.processes), \
            '\n'.join(p.log_tail() for p in self.processes)
        self.sim = self.start_sim('fleet_sim')

    def start_sim(self, name: str):
        self.sim = self.procs.start_node(name, 'auv_fleet_sim', 'fleet_sim', ['--params-file', str(self.sim_params)])
        return self.sim

    def spin_until(self, predicate, timeout_s: float) -> bool:
        alive = [p for p in self.processes if p.poll() is None]   # a process dying meanwhile ends the wait
        return spin_until(self.executor, predicate, timeout_s, step_s=0.05, watch=alive)

    def run_for(self, seconds: float, timeout_s: float = 60.0) -> bool:
        """Until `seconds` of sim time passed from the newest /clock seen (or the first one to come).
        Pacing is relative on purpose: discovery of a just started simulator can take seconds of
        wall time on a loaded machine, so the first clock value seen here may be well past 0."""
        if not self.clock and not self.spin_until(lambda: self.clock, timeout_s):
            return False
        start = self.clock[-1]
        return self.spin_until(lambda: self.clock[-1] >= start + seconds, timeout_s)

    def dead(self):
        """{name: exit code} of the processes that are no longer running."""
        return {p.name: p.poll() for p in self.processes if p.poll() is not None}

    def stop_recorder(self, timeout_s: float = 30.0):
        """Stop everything else, then the recorder (it closes the bag) once its flushed chunks
        hold the newest /clock this test saw: what came before it is recorded too (what is still
        in flight when a recorder stops would be lost)."""
        for proc in self.processes:
            if proc is not self.recorder and proc.poll() is None:
                self.procs.stop(proc)
        if self.clock:
            from harness import flushed_messages
            from fleet_mission.recorder import build_typestore
            store = build_typestore()
            last_ms = round(self.clock[-1] * 1e3)

            def recorded():
                clocks = (store.deserialize_cdr(data, 'rosgraph_msgs/msg/Clock').clock
                          for data in flushed_messages(self.bag).get('/clock', []))
                return any(round(c.sec * 1e3 + c.nanosec * 1e-6) == last_ms for c in clocks)
            deadline = time.monotonic() + timeout_s
            while not recorded():
                assert time.monotonic() < deadline and self.recorder.poll() is None, \
                    f'/clock {last_ms} ms not recorded within {timeout_s} s: {self.recorder.log_tail()}'
                time.sleep(0.1)
        self.procs.stop(self.recorder, timeout_s=10.0)
