"""Helpers for ROS integration tests: parameter files and an in-test rclpy node that plays
the part of other processes (controllers answering the simulator, odometry sources...)."""
from __future__ import annotations

import contextlib
import time
from pathlib import Path
from typing import Callable, Dict, List

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = Path(__file__).resolve().parent / 'scripts'
NOMINAL = REPO / 'config' / 'vehicles' / 'lauv_nominal.yaml'
VSIM = REPO / 'config' / 'vehicles' / 'lauv_vsim.yaml'


def script(name: str) -> List[str]:
    """argv to run one of test/scripts/ as its own process."""
    import sys
    return [sys.executable, str(SCRIPTS / name)]


def params_file(path: Path, node: str, params: Dict) -> Path:
    path.write_text(yaml.safe_dump({node: {'ros__parameters': params}}, default_flow_style=None))
    return path


@contextlib.contextmanager
def stopped_process_group(log_dir: Path, env: Dict[str, str]):
    """A ProcessGroup whose processes are all stopped when the block ends, pass or fail (and the test
    fails if one outlives the stop)."""
    from fleet_mission.processes import ProcessGroup
    group = ProcessGroup(log_dir, env)
    try:
        yield group
    finally:
        group.stop_all()
        leftovers = [p.name for p in group.processes if p.poll() is None]
        assert not leftovers, f'processes still running after cleanup: {leftovers}'


def spin_until(executor, predicate: Callable[[], bool], timeout_s: float, step_s: float = 0.02,
               watch=()) -> bool:
    """Spin until predicate() holds; give up early when a watched process has died."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if any(proc.poll() is not None for proc in watch):
            return predicate()
        executor.spin_once(timeout_sec=step_s)
    return predicate()


def wait_for(predicate: Callable[[], bool], timeout_s: float, spin: Callable[[], None] = None,
             what: str = 'condition') -> None:
    """Call spin() (if given) until predicate() holds; AssertionError naming ``what`` after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if spin is not None:
            spin()
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')


def children_by_parent() -> Dict[int, List[int]]:
    """{parent pid: [child pids]} of every process, from /proc (a process that exits meanwhile is left out)."""
    children: Dict[int, List[int]] = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / 'stat').read_text().rsplit(')', 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    return children


# The in-process nodes of each test context, destroyed with it (destroy_test_nodes).
_TEST_NODES: Dict[int, list] = {}


def make_node(context, name: str):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    node = rclpy.create_node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    _TEST_NODES.setdefault(id(context), []).append((node, executor))
    return node, executor


def destroy_test_nodes(context) -> None:
    """Destroy the nodes make_node created on this context. Until its nodes are gone a context keeps
    its DDS participant alive; a later test that gets the same domain id would then see this test's
    endpoints in its graph (seen: a finished test's wrench publishers named as unexpected publishers)."""
    for node, executor in _TEST_NODES.pop(id(context), []):
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()


class OdomLog:
    """Collect odometry arrays per vehicle keyed by stamp."""

    def __init__(self):
        self.by_vehicle: Dict[str, Dict[int, tuple]] = {}

    def add(self, vehicle: str, msg):
        from fleet_common import conversions as cv
        self.by_vehicle.setdefault(vehicle, {})[cv.stamp_to_ns(msg.header.stamp)] = cv.odometry_to_arrays(msg)

    def count(self, vehicle: str) -> int:
        return len(self.by_vehicle.get(vehicle, {}))

    def series(self, vehicle: str) -> np.ndarray:
        items = sorted(self.by_vehicle[vehicle].items())
        return np.array([np.concatenate([[t], *arrays]) for t, arrays in items])


def flushed_messages(bag_dir) -> Dict[str, List[bytes]]:
    """{topic: [serialized message]} in the MCAP chunks a recorder has flushed so far: a bag
    still being written (no index or metadata.yaml yet) read from its start."""
    import io
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    try:
        data = (Path(bag_dir) / 'bag.mcap').read_bytes()
    except OSError:
        return {}
    topics, messages = {}, {}
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                messages.setdefault(topics[record.channel_id], []).append(record.data)
    except Exception:  # noqa: BLE001 - the snapshot ends inside a record still being written
        pass
    return messages
