"""Helpers for the reliability tests (bad messages, faults, isolation): parameter files,
a /diagnostics collector, log inspection, the parameter service client, bag reading,
and a copy of the paper scenario with changes."""
from __future__ import annotations

import json
import os
import re
import subprocess
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import yaml

from harness import NOMINAL, REPO, make_node, params_file, spin_until

PAPER = REPO / 'config' / 'scenarios' / 'paper_spiral.yaml'
DT_NS = 100_000_000
DELETE = object()


# ---------------------------------------------------------------------------------------------- parameters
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


def scenario_file(tmp_path: Path, name: str = 'scenario.yaml', **changes) -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(paper_data(**changes), sort_keys=False))
    return path


def supervisor_params(tmp_path: Path, name: str = 'sup.yaml', **extra) -> Path:
    """The paper scenario's supervisor parameters, as test_supervisor_node.py uses them."""
    from fleet_mission import scenario as scn
    sc = scn.load(PAPER)
    params = scn.supervisor_parameters(sc)
    params.update({'lockstep_wait_s': 0.2, 'state_timeout_s': 0.5, **extra})
    return scn.write_params_file(tmp_path / name, params, use_sim_time=False)


def controller_params(tmp_path: Path, name: str = 'ctrl.yaml', **extra) -> Path:
    """As test_controller_node.py: fast mu wait, short mu timeout, failsafe thrust 1.5 N."""
    params = {'vehicle_model_file': str(NOMINAL), 'hand_length_m': 1.0, 'mu_timeout_s': 0.5,
              'mu_wait_s': 0.05, 'failsafe_thrust_n': 1.5, **extra}
    return params_file(tmp_path / name, '/**', params)


def sim_params(tmp_path: Path, names=('auv0', 'auv1'), name: str = 'sim.yaml', **overrides) -> Path:
    """As test_sim_node.py (two vehicles, a moving drifter)."""
    params = {
        'vehicles': list(names), 'vehicle_model_file': str(NOMINAL), 'physics_rate_hz': 100.0,
        'state_rate_hz': 10.0, 'time_mode': 'lockstep', 'current_ned': [0.0, 0.25, 0.05],
        'initial.position_ned': [0.0, 0.0, 10.0, 0.0, 30.0, 12.0][:3 * len(names)],
        'initial.euler_rad': [0.0, 0.0, 0.0, 0.0, 0.0, 0.3][:3 * len(names)],
        'initial.surge_mps': [1.0, 1.2][:len(names)], 'startup_delay_s': 0.2, 'lockstep_timeout_s': 1.0,
        'obstacles.ids': ['drifter'], 'obstacles.position_ned': [50.0, 10.0, 0.0],
        'obstacles.velocity_ned': [0.5, -0.25, 0.0], 'obstacles.radius_m': [5.0],
        'obstacles.avoidance_radius_m': [12.0]}
    params.update(overrides)
    return params_file(tmp_path / name, 'fleet_sim', params)


# ---------------------------------------------------------------------------------------------- observers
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


def set_parameter(context, node, service: str, name: str, value, timeout_s: float = 10.0):
    """Set one parameter through the standard SetParameters service; -> SetParametersResult."""
    import rclpy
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
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            executor.spin_until_future_complete(future, timeout_sec=timeout_s)
        finally:
            executor.remove_node(node)
            executor.shutdown()
        assert future.done(), f'{service}: no answer in {timeout_s} s'
        return future.result().results[0]
    finally:
        node.destroy_client(client)


# ---------------------------------------------------------------------------------------------- bags and runs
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


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def fleet_mission_popen(scenario: Path, out: Path, env=None) -> subprocess.Popen:
    from fleet_mission.processes import find_executable
    return subprocess.Popen([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario),
                             '--out', str(out), '--quiet'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def wait_for_text(path: Path, text: str, timeout_s: float, proc: Optional[subprocess.Popen] = None) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors='replace'):
            return True
        if proc is not None and proc.poll() is not None:
            break
        time.sleep(0.1)
    return path.exists() and text in path.read_text(errors='replace')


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
