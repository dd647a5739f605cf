"""fleet_container: every node of a mission in one process, on one executor.

What a ROS 2 component container is for C++ nodes, for the suite's Python nodes: the same node
classes, names, namespaces, parameters and topics as ``ros2 run`` gives them one process each,
so the ros2 CLI and the bag cannot tell the layouts apart, but one DDS participant for all of
them (rmw_fastrtps creates one per process) and one executor: a message between two nodes of
the process is delivered inside Fast DDS, without a socket or a shared-memory segment, and no
process waits for the kernel to wake it for each delivery. With ``in_process`` (the default), a
message between two nodes of the process does not even go through Fast DDS: it is handed over as
its bytes (``in_process_bus``), as rclcpp's intra-process communication does for C++ components,
and goes over DDS only when a reader outside the process (``ros2 topic echo``) is matched.

The process is described by a manifest (YAML), the way a launch file describes many::

    nodes:                       # created in this order
      - kind: nsb_supervisor
        ros_args: [--params-file, params/nsb_supervisor.yaml]
      - kind: hand_position_controller
        namespace: auv0
        ros_args: [--params-file, params/hand_position_controller.yaml]
      - kind: fleet_sim
        ros_args: [--params-file, params/fleet_sim.yaml]
    recorder: [--out, bag, --all-vehicle-topics, auv0]   # optional: the recorder's command line
    in_process: true             # optional (default true): deliver between the nodes in process

``fleet_mission run`` writes one for ``mission.process_layout: single``. The process ends on
Ctrl-C / SIGTERM, when the recorder (if any) has closed its bag, or, without a recorder, when
every node that ends by itself (``exit_at_end``) is done. Exit code 2: an invalid manifest or
node configuration, named on one line of stderr.
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import yaml

#: The node classes a container can host: kind (the executable's name) -> (module, class).
NODE_KINDS: Dict[str, Tuple[str, str]] = {
    'fleet_sim': ('auv_fleet_sim.sim_node', 'FleetSimNode'),
    'nsb_supervisor': ('nsb_controller.supervisor_node', 'NsbSupervisorNode'),
    'hand_position_controller': ('hand_position_ctrl.controller_node', 'HandPositionControllerNode'),
}
_NODE_KEYS = {'kind', 'namespace', 'ros_args'}
#: In-process delivery priority of each kind (in_process_bus: 0 first): the loop's nodes, then the
#: supervisor (in real time its update comes realtime_update_delay_s later; in lockstep the order
#: changes nothing it computes), then the recorder, which only reads along.
DELIVERY_PRIORITY: Dict[str, int] = {'fleet_sim': 0, 'hand_position_controller': 0, 'nsb_supervisor': 1}
RECORDER_PRIORITY = 2


class ManifestError(ValueError):
    """A manifest that cannot describe a container (the message names the entry and the field)."""


def read_manifest(path: Path) -> Dict[str, Any]:
    """The manifest of ``path``, checked: every entry's kind known, its fields and types right."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ManifestError(f'{path}: {err}') from err
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), list) or not data['nodes']:
        raise ManifestError(f'{path}: nodes: a non-empty list of nodes is required')
    unknown = set(data) - {'nodes', 'recorder', 'in_process'}
    if unknown:
        raise ManifestError(f'{path}: unknown key(s) {sorted(unknown)} (known: nodes, recorder, in_process)')
    if not isinstance(data.get('in_process', True), bool):
        raise ManifestError(f'{path}: in_process: true (the default) or false')
    for index, entry in enumerate(data['nodes']):
        _check_entry(f'{path}: nodes[{index}]', entry)
    recorder = data.get('recorder')
    if recorder is not None and not _strings(recorder):
        raise ManifestError(f'{path}: recorder: the recorder command line, a list of strings')
    return data


def _check_entry(where: str, entry: Any) -> None:
    if not isinstance(entry, dict):
        raise ManifestError(f'{where}: a mapping with kind, and optionally namespace and ros_args')
    if entry.get('kind') not in NODE_KINDS:
        raise ManifestError(f'{where}.kind: {entry.get("kind")!r} is not one of {sorted(NODE_KINDS)}')
    unknown = set(entry) - _NODE_KEYS
    if unknown:
        raise ManifestError(f'{where}: unknown key(s) {sorted(unknown)} (known: {sorted(_NODE_KEYS)})')
    if not isinstance(entry.get('namespace', ''), str):
        raise ManifestError(f'{where}.namespace: a string (the vehicle name)')
    if not _strings(entry.get('ros_args', [])):
        raise ManifestError(f'{where}.ros_args: a list of strings (what follows --ros-args)')


def _strings(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(item, str) for item in value)


def write_manifest(path: Path, nodes: Sequence[Mapping[str, Any]],
                   recorder: Optional[Sequence[str]] = None, in_process: Optional[bool] = None) -> Path:
    """A manifest file for these node entries (and the recorder's command line and the
    ``in_process`` choice, if given)."""
    data: Dict[str, Any] = {'nodes': [dict(entry) for entry in nodes]}
    if recorder is not None:
        data['recorder'] = list(recorder)
    if in_process is not None:
        data['in_process'] = in_process
    path = Path(path)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    read_manifest(path)      # what we write, we can read
    return path


def create_node(entry: Mapping[str, Any], bus=None):
    """One node of a manifest entry: its class (its in-process form on ``bus``, if given), with the
    entry's ROS arguments as node-local ones."""
    module_name, class_name = NODE_KINDS[entry['kind']]
    node_class = getattr(importlib.import_module(module_name), class_name)
    if bus is not None:
        from .in_process_nodes import in_process_class
        node_class = in_process_class(node_class, bus, DELIVERY_PRIORITY[entry['kind']])
    cli_args = ['--ros-args', *entry.get('ros_args', [])]
    if entry['kind'] == 'hand_position_controller':   # the container gives them one wall timer
        return node_class(entry.get('namespace') or None, wall_timer=False, cli_args=cli_args)
    if entry.get('namespace'):
        cli_args += ['-r', f'__ns:=/{entry["namespace"].strip("/")}']
    return node_class(cli_args=cli_args)


def _label(entry: Mapping[str, Any]) -> str:
    return f'{entry["namespace"]}/{entry["kind"]}' if entry.get('namespace') else entry['kind']


def create_nodes(manifest: Mapping[str, Any], bus=None) -> Tuple[List[Any], Any, Any]:
    """(nodes, recorder or None, live view or None), the recorder first so it sees every stream;
    with ``bus``, every node's in-process form on it."""
    from . import recorder as rec
    recorder = live = None
    if manifest.get('recorder') is not None:
        args = rec.parse_command_line(manifest['recorder'])
        if Path(args.out).exists():
            raise ManifestError(f'recorder: {args.out} exists already; a bag directory must be new')
        recorder_class = None
        if bus is not None:
            from .in_process_nodes import in_process_class
            recorder_class = in_process_class(rec.BagRecorder, bus, RECORDER_PRIORITY)
        recorder, live = rec.recorder_from_args(args, node_class=recorder_class)
    from rclpy.exceptions import ParameterException
    from fleet_common.spin import describe_parameter_error
    nodes = []
    try:
        for entry in manifest['nodes']:
            try:
                nodes.append(create_node(entry, bus))
            except (ValueError, OSError, ParameterException) as err:
                raise ManifestError(f'{_label(entry)}: {describe_parameter_error(err)}') from err
        from hand_position_ctrl.controller_node import share_wall_timer
        share_wall_timer(node for node, entry in zip(nodes, manifest['nodes'])
                         if entry['kind'] == 'hand_position_controller')
    except BaseException:
        destroy(nodes, recorder, live)
        raise
    return nodes, recorder, live


def destroy(nodes: Sequence[Any], recorder, live) -> None:
    """Destroy the recorder first (it closes its bag), then the nodes, then the live view. Nothing
    spins any more, so the recorder would take nothing from the nodes' end; and destroying 200
    nodes takes 20-30 s on 2 cores (Fast DDS scans the process's endpoints for each one it
    removes), about as long as fleet_mission waits for the container before SIGKILL: the bag
    must be closed before that. The time is printed: the wait at the end is explained."""
    started = time.monotonic()
    if recorder is not None:
        recorder.destroy_node()
    for node in nodes:
        node.destroy_node()
    print(f'fleet_container: {len(nodes) + (recorder is not None)} nodes destroyed in '
          f'{time.monotonic() - started:.1f} s', flush=True)
    if live is not None:
        live.close()


def _finished(nodes: Sequence[Any], recorder) -> bool:
    """The recorder has closed its bag; without one, every node that ends by itself is done."""
    if recorder is not None:
        return recorder.end_finished
    return all(getattr(node, 'done', False) for node in nodes)


def spin(nodes: Sequence[Any], recorder, stop: Dict[str, Any], bus=None) -> None:
    """Every node on one executor until a signal, the end (``_finished``) or rclpy shutdown; then
    what the in-process ``bus`` (if any) carried, on stdout."""
    import rclpy
    from fleet_common.spin import make_executor, profiled, spin_until
    executor = make_executor()
    every = [*([recorder] if recorder is not None else []), *nodes]
    for node in every:
        executor.add_node(node)
    try:
        with profiled(every):
            spin_until(executor, lambda: stop['signal'] is not None or not rclpy.ok() or _finished(nodes, recorder))
    finally:
        executor.shutdown()
        if bus is not None:
            print(f'fleet_container: {bus.summary()}', flush=True)


def main(argv: Optional[Sequence[str]] = None) -> int:
    import rclpy
    from .in_process_bus import InProcessBus
    from .in_process_nodes import start_delivery
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    full_argv = list(sys.argv if argv is None else ['fleet_container', *argv])
    parser = argparse.ArgumentParser(prog='fleet_container', description=__doc__.split('\n\n')[0])
    parser.add_argument('manifest', help='the YAML manifest of the nodes to host (see the module help)')
    options = parser.parse_args(remove_ros_args(full_argv)[1:])
    stop: Dict[str, Any] = {'signal': None}

    def request_stop(signum, _frame):
        stop['signal'] = signum

    # Our own handlers, as the recorder's: a signal ends the spin loop, never a bag write.
    rclpy.init(args=full_argv, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    code = 0
    try:
        manifest = read_manifest(Path(options.manifest))
        bus = InProcessBus() if manifest.get('in_process', True) else None
        nodes, recorder, live = create_nodes(manifest, bus)
        if bus is not None:
            start_delivery(bus, recorder if recorder is not None else nodes[0])
        try:
            spin(nodes, recorder, stop, bus)
        finally:
            destroy(nodes, recorder, live)
    except ManifestError as err:
        print(f'fleet_container: invalid configuration: {err}', file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


if __name__ == '__main__':
    sys.exit(main())
