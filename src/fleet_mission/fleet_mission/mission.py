"""One mission through the real multi-process ROS 2 graph: start, follow, end, stop.

``MissionRun`` starts the recorder, the supervisor and the controllers, waits until they are
all in the graph, starts the simulator, follows the mission on /clock and /fleet/status, ends
it and stops every process. ``fleet_mission run`` (cli.py) wraps it with the report and the
summary.

The end of a lockstep mission is exact: the last step is the state stamped ``end_stamp_ns``
(the duration rounded up to a whole state period). Every node computes and publishes that
step; the recorder is started with that end time and the list of streams that carry the
step, writes nothing stamped later, and closes the bag by itself once it holds the last step
of every one of those streams. Only then are the nodes stopped. The start is exact the same
way: the simulator's first state waits until every command, state and recorder link is
matched (``fleet_sim`` ``wait_for_recorder``). In between, the recorder is part of the loop:
the simulator holds its next step while the recorder's /fleet_recorder/progress (the stamp up
to which it holds every stream of ``progress_topics``) is more than ``recorder_max_lag_steps``
behind, so no publisher overwrites a state the recorder has not received. What is recorded therefore never
depends on wall-clock timing; when a wall-clock fallback did fire (a barrier timeout, an
expired wait), the report says so (``deterministic: false``).

Sources: the monitor also reads /diagnostics; a controller with ``strict_sources`` that saw a
foreign publisher on an input says so there (fleet_common.sources ``STRICT_TRIP_KEY``, with the
topic and the node), and ``follow`` ends the mission with that reason (exit code 1). The monitor
and the recorder only subscribe, so they are never a foreign publisher themselves.
"""
from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from fleet_common import sources as src
from fleet_common.units import NS_PER_S

from fleet_scenario import scenario as scn
from fleet_analysis.topics import STEPPED_SUFFIXES, mission_topics
from . import dds_segment as segment
from .container import write_manifest
from .params_files import write_params_files
from .processes import (LOOPBACK_PROFILE, PROFILE_VARIABLES, ManagedProcess, ProcessGroup, reserve_domain_id,
                        ros_environment)
from .timeline import Timeline

#: Per-vehicle topics that carry every lockstep step (stamped with the step's sim time).
STEPPED_VEHICLE_TOPICS = STEPPED_SUFFIXES
#: Scheduling priority of the recorder (a nice value; needs root, else it keeps the default).
RECORDER_NICE = -5
#: The orchestrator stops the nodes itself once the recording is complete (by hand they exit at the end).
STAY_AT_END = ('-p', 'exit_at_end:=false')
#: Per-vehicle streams of the simulator and the controllers: one message every step, so the
#: recorder's progress over them (with /clock and /tf) is what holds the lockstep clock.
PROGRESS_VEHICLE_TOPICS = ('odom', 'ground_truth/odom', 'water_velocity', 'wrench_cmd', 'hand_state')
#: The process of the single layout (mission.process_layout: single), as fleet_mission names it.
CONTAINER = 'fleet_container'
#: Wall time the recorder may take, after the last step, to hold it on every stream.
RECORDER_END_TIMEOUT_S = 10.0


def recorded_topics(scenario: scn.Scenario) -> List[str]:
    """The topics the scenario's mission records (mission.record_profile; over the acoustic link also
    what crossed it: the reports the topside received, its plans and the link's requests)."""
    topics = mission_topics(scenario.vehicle_names, scenario.data['mission']['record_profile'])
    if scenario.data['comms']['mode'] == 'acoustic':
        topics += ['/topside/plan_request'] + [f'/topside/{name}/{suffix}' for name in scenario.vehicle_names
                                               for suffix in ('report', 'hand_accel_plan')]
    return topics


def end_stamp_ns(scenario: scn.Scenario) -> int:
    """Stamp of the mission's last step: the duration rounded up to a whole state period."""
    return scn.last_step_ns(scenario)


def state_period_ns(scenario: scn.Scenario) -> int:
    return int(round(NS_PER_S / scenario.data['simulation']['state_rate_hz']))


def supervisor_updates_at(scenario: scn.Scenario, t_ns: int) -> bool:
    """Whether the supervisor computes (and publishes /fleet/status) at the step stamped t_ns."""
    from nsb_controller.nsb import supervisor_update_due
    period_ns = state_period_ns(scenario)
    sup_period_ns = int(round(NS_PER_S / scenario.data['supervisor']['rate_hz']))
    last = None
    for k in range(t_ns // period_ns + 1):
        if supervisor_update_due(k * period_ns, last, sup_period_ns):
            last = k * period_ns
    return last == t_ns


def end_topics(scenario: scn.Scenario) -> List[str]:
    """The recorded streams that carry the last step: the recording is complete when it holds all of them."""
    topics = ['/clock', '/tf'] + [f'/{name}/{suffix}' for name in scenario.vehicle_names
                                  for suffix in STEPPED_VEHICLE_TOPICS]
    if scenario.data['comms']['mode'] == 'ideal' and supervisor_updates_at(scenario, end_stamp_ns(scenario)):
        topics.append('/fleet/status')
    recorded = set(recorded_topics(scenario))
    return [topic for topic in topics if topic in recorded]


def progress_topics(scenario: scn.Scenario) -> List[str]:
    """The recorded streams whose recording holds the simulator's next step (``--progress-topics``)."""
    recorded = set(recorded_topics(scenario))
    return [topic for topic in ['/clock', '/tf'] + [f'/{name}/{suffix}' for name in scenario.vehicle_names
                                                    for suffix in PROGRESS_VEHICLE_TOPICS]
            if topic in recorded]


def recorder_command(scenario: scn.Scenario, bag_dir: Path, seed: int,
                     foxglove_port: Optional[int] = None) -> List[str]:
    """The recorder process of a mission (``fleet_mission record`` starts the same by hand)."""
    return [sys.executable, '-m', 'fleet_mission.recorder',
            *recorder_arguments(scenario, bag_dir, seed, foxglove_port)]


def recorder_arguments(scenario: scn.Scenario, bag_dir: Path, seed: int,
                       foxglove_port: Optional[int] = None) -> List[str]:
    """The recorder's command line: the profile's topics, the ready handshake, the exact end, the
    metadata the report reads; with ``foxglove_port`` it also serves the live view
    (fleet_mission.live_view)."""
    d = scenario.data
    topics = recorded_topics(scenario)
    return [
        '--out', str(bag_dir),
        '--meta', f'scenario={scenario.name}', f'd_colav_m={d["supervisor"]["d_colav_m"]}', f'seed={seed}',
        f'time_mode={d["simulation"]["time_mode"]}', f'hand_length_m={d["vehicles"]["hand_length_m"]}',
        f'state_rate_hz={d["simulation"]["state_rate_hz"]}', f'record_profile={d["mission"]["record_profile"]}',
        f'process_layout={d["mission"]["process_layout"]}',
        # The mission's own timeline in lockstep (stamps are steps); a real-time mission keeps wall time.
        '--log-time', 'sim' if d['simulation']['time_mode'] == 'lockstep' else 'wall',
        '--topics', *topics,
        '--ready-topics', *[t for t in topics if t != '/fleet/markers'],
        '--end-time', repr(end_stamp_ns(scenario) / NS_PER_S),
        '--end-topics', *end_topics(scenario),
        '--end-timeout', repr(RECORDER_END_TIMEOUT_S),
        *(['--progress-topics', *progress_topics(scenario)] if d['simulation']['time_mode'] == 'lockstep' else []),
        *(['--foxglove', str(foxglove_port)] if foxglove_port is not None else [])]


class Progress:
    """One status line, rewritten in place on a terminal; silent otherwise."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.last = 0.0

    def show(self, text: str, force=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if force or now - self.last > 0.25:
            self.last = now
            sys.stderr.write('\r\033[K' + text)
            sys.stderr.flush()

    def done(self):
        if self.enabled:
            sys.stderr.write('\n')


class Monitor:
    """An rclpy node in the orchestrator: follows /clock and /fleet/status for progress, and
    /diagnostics for a controller's ``strict_sources`` failsafe.

    The subscriptions are raw: the clock is 8 bytes to unpack, a status message is only
    deserialized when the loop looks at it (a few times a second), not at every step, and a
    diagnostics message only when it holds the strict_sources key.
    """

    def __init__(self, env: Dict[str, str], watch_diagnostics: bool = False):
        # The mission's graph and network mode (the nodes' environment, ros_environment).
        for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', *PROFILE_VARIABLES):
            if key in env:
                os.environ[key] = env[key]
            else:
                os.environ.pop(key, None)
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.serialization import deserialize_message
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock
        from fleet_msgs.msg import FleetStatus
        self.rclpy = rclpy
        self._deserialize = lambda data: deserialize_message(data, FleetStatus)
        self._deserialize_diagnostics = lambda data: deserialize_message(data, DiagnosticArray)
        self._trip_data = None
        self.source_trip: Optional[str] = None
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node('fleet_mission_monitor', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time_s = None
        self.timeline = Timeline('wall')     # the wall clock of /clock, for mission.json
        self._status_data = self._status = None
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # Transient local: the simulator's last /clock arrives even if it is matched only after the
        # end (it then publishes nothing more; waiting for the wall timeout would fail the mission).
        self.node.create_subscription(Clock, '/clock', self._on_clock, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
            raw=True)
        self.node.create_subscription(FleetStatus, '/fleet/status', self._on_status, qos, raw=True)
        if watch_diagnostics:      # only a strict_sources mission needs it: the loop has less to take
            self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                          QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE), raw=True)

    def _on_clock(self, data: bytes):
        from fleet_common.cdr import CdrError
        from fleet_common.conversions import clock_from_cdr
        try:
            t_ns = clock_from_cdr(data)
        except CdrError:
            return          # not a Clock: the mission follows the simulator's next one
        self.sim_time_s = t_ns / NS_PER_S
        self.timeline.log_time(t_ns, time.time_ns(), is_clock=True)

    def _on_status(self, data: bytes):
        self._status_data = data

    def _on_diagnostics(self, data: bytes):
        if self.source_trip is None and _TRIP_BYTES in data:
            try:
                array = self._deserialize_diagnostics(data)
            except Exception:  # noqa: BLE001 - not a message: no trip to read
                return
            for status in array.status:
                for kv in status.values:
                    if kv.key == src.STRICT_TRIP_KEY:
                        self.source_trip = kv.value

    @property
    def status(self):
        """The latest /fleet/status (fleet_msgs/FleetStatus), or None."""
        if self._status_data is not None:
            data, self._status_data = self._status_data, None
            try:
                self._status = self._deserialize(data)
            except Exception:  # noqa: BLE001 - a malformed status only costs the progress line
                pass
        return self._status

    def spin(self, timeout_s: float):
        self.executor.spin_once(timeout_sec=timeout_s)

    def node_names(self) -> List[str]:
        return [f'{ns.rstrip("/")}/{name}' for name, ns in self.node.get_node_names_and_namespaces()]

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


_TRIP_BYTES = src.STRICT_TRIP_KEY.encode()


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived while the mission ran. A BaseException, like KeyboardInterrupt:
    the handler raises it wherever the main thread is, and an ``except Exception`` there (a
    malformed status, say) must not swallow it (a test saw a SIGTERM ignored and exit 0 that way)."""


class StopRequest:
    """The signal that asked the mission to stop. ``request`` (the caller's signal handler) raises
    ``Interrupted`` at once; the mission's loops also ``check`` it, because Python drops an exception
    raised inside a finalizer (a CI run lost a SIGTERM in rclpy's ``Future.__del__`` and exited 0)."""

    def __init__(self):
        self.signal: Optional[int] = None

    def request(self, signum: int) -> None:
        self.signal = signum
        raise Interrupted()

    def check(self) -> None:
        if self.signal is not None:
            raise Interrupted()


class MissionFailed(RuntimeError):
    """A node died or the mission could not go on; ``failed`` is the process, if one died."""

    def __init__(self, reason: str, failed: Optional[ManagedProcess] = None):
        super().__init__(reason)
        self.failed = failed


@dataclasses.dataclass
class MissionOutcome:
    exit_reason: str
    failed: Optional[ManagedProcess]
    domain_id: int
    node_exit_codes: Dict[str, Optional[int]]
    node_cpu_time_s: Dict[str, float]
    wall_time_s: float
    clock_timeline: Dict[str, str] = dataclasses.field(default_factory=dict)  # Timeline.custom_data of /clock


def _status_text(status) -> str:
    if status is None:
        return 'xi    -    active: -'
    tasks = [label for flag, label in ((status.colav_active, 'COLAV'),
                                       (status.obstacle_avoidance_active, 'obstacle'),
                                       (status.formation_active, 'formation'),
                                       (status.path_following_active, 'path')) if flag]
    stale = f'  stale: {",".join(status.stale_vehicles)}' if status.stale_vehicles else ''
    return f'xi {status.xi:7.2f}  active: {"+".join(tasks) or "-"}{stale}'


class MissionRun:
    """Start, follow, end and stop one mission; ``execute`` returns how it went.

    Raises ``Interrupted`` (SIGINT/SIGTERM via the caller's handler) and ``MissionFailed``
    from ``follow``; ``execute`` turns both into an outcome after stopping every process.
    """

    def __init__(self, scenario: scn.Scenario, out: Path, record: bool, seed: int, progress: Progress,
                 foxglove_port: Optional[int] = None, network: str = 'local',
                 stop_request: Optional[StopRequest] = None):
        self.scenario = scenario
        self.stop_request = stop_request or StopRequest()
        self.foxglove_port = foxglove_port
        self.out = out
        self.record = record
        self.seed = seed
        self.progress = progress
        mission = scenario.data['mission']
        self.duration_s = mission['duration_s']
        self.end_xi = mission['end_xi']
        self.wall_timeout_s = mission['wall_timeout_s'] or 10.0 * self.duration_s + 120.0
        self.params = self._write_params_files(out / 'params')
        self.reservation = reserve_domain_id()
        self.network = network
        self.layout = mission['process_layout']
        self.group = ProcessGroup(out / 'logs', ros_environment(self.reservation.domain_id,
                                                                localhost_only=network == 'local'))
        self.monitor: Optional[Monitor] = None
        self.wall_start = time.monotonic()
        self.expected_nodes: Dict[str, str] = {}
        self.segments: Dict[str, int] = {}     # process -> its larger shared-memory segment (_plan_segments)

    def _write_params_files(self, params_dir: Path) -> Dict[str, Path]:
        """The nodes' parameter files, as they start a mission by hand (README; params_files); what
        only the orchestrator needs (the recorder handshake) goes on its command line instead."""
        params_dir.mkdir()
        return write_params_files(self.scenario, params_dir, self.seed)

    # ---------------------------------------------------------------- start
    def start(self) -> None:
        self.monitor = Monitor(self.group.env, watch_diagnostics=self.scenario.data['controller']['strict_sources'])
        self.segments = self._plan_segments()
        if self.layout == 'single':
            self._start_container()
            return
        if self.record:
            self._start_recorder()
        if 'link' in self.params:
            self._start_link()
        else:
            self.group.start_node('nsb_supervisor', 'nsb_controller', 'nsb_supervisor',
                                  ['--params-file', str(self.params['supervisor']), *STAY_AT_END],
                                  extra_env=self._segment_env('nsb_supervisor'))
            self.expected_nodes['nsb_supervisor'] = src.SUPERVISOR_NODE
        self._start_controllers()
        self._wait_for_graph()
        self.group.start_node('fleet_sim', 'auv_fleet_sim', 'fleet_sim', self._simulator_args(),
                              extra_env=self._segment_env('fleet_sim'))
        self.progress.show('starting: simulator', force=True)

    def _start_link(self) -> None:
        """comms.mode 'acoustic': the topside supervisor and the acoustic link instead of nsb_supervisor."""
        self.group.start_node('nsb_topside_supervisor', 'nsb_controller', 'nsb_topside_supervisor',
                              ['--params-file', str(self.params['topside']), *STAY_AT_END])
        self.group.start_node('acoustic_link', 'fleet_comms', 'acoustic_link',
                              ['--params-file', str(self.params['link']), *STAY_AT_END])
        self.expected_nodes['nsb_topside_supervisor'] = 'nsb_topside_supervisor'
        self.expected_nodes['acoustic_link'] = scn.LINK_NODE

    def _start_container(self) -> None:
        """mission.process_layout 'single': every node, and the recorder, in one fleet_container
        process on one executor (fleet_mission.container); the same nodes, names and parameters."""
        controller_args = ['--params-file', str(self.params['controller']), *STAY_AT_END]
        supervisor_args = ['--params-file', str(self.params['supervisor']), *STAY_AT_END]
        entries = [{'kind': 'nsb_supervisor', 'ros_args': supervisor_args}]
        entries += [{'kind': 'hand_position_controller', 'namespace': name, 'ros_args': controller_args}
                    for name in self.scenario.vehicle_names]
        entries.append({'kind': 'fleet_sim', 'ros_args': self._simulator_args()})
        recorder = recorder_arguments(self.scenario, self.out / 'bag', self.seed, self.foxglove_port) \
            if self.record else None
        manifest = write_manifest(self.out / 'params' / 'fleet_container.yaml', entries, recorder,
                                  in_process=self.scenario.data['mission']['in_process_delivery'])
        self.group.start_node(CONTAINER, 'fleet_mission', 'fleet_container', args=[str(manifest)])
        if self.record:
            self.expected_nodes['recorder'] = 'fleet_recorder'
        self.expected_nodes['nsb_supervisor'] = src.SUPERVISOR_NODE
        self._expect_controllers(self.scenario.vehicle_names)
        self.expected_nodes['fleet_sim'] = src.SIMULATOR_NODE
        self.progress.show('starting: fleet_container', force=True)
        self._wait_for_graph()

    def _simulator_args(self) -> List[str]:
        sim_args = ['--params-file', str(self.params['fleet_sim']), *STAY_AT_END]
        if self.record:
            sim_args += ['-p', 'wait_for_recorder:=true']
            if '/tf' not in recorded_topics(self.scenario):
                sim_args += ['-p', 'recorder_records_tf:=false']
        return sim_args

    def _start_recorder(self) -> None:
        recorder = self.group.start('recorder', recorder_command(self.scenario, self.out / 'bag', self.seed,
                                                                 self.foxglove_port))
        self.expected_nodes['recorder'] = 'fleet_recorder'
        # Lockstep waits for the recorder (wait_for_recorder); it still gets the CPU first, so that
        # it seldom holds the clock on a crowded machine.
        try:
            os.setpriority(os.PRIO_PROCESS, recorder.pid, RECORDER_NICE)
        except OSError:
            pass        # not root: the default priority

    def _controller_processes(self) -> List[Tuple[str, List[str]]]:
        """(process label, its vehicles) of every controller process."""
        per_process = self.scenario.data['vehicles']['controllers_per_process'] if self.layout == 'grouped' else 1
        names = list(self.scenario.vehicle_names)
        chunks = [names[k:k + per_process] for k in range(0, len(names), per_process)]
        return [('hand_position_controller_' + (c[0] if len(c) == 1 else f'{c[0]}-{c[-1]}'), c) for c in chunks]

    def _start_controllers(self) -> None:
        ros_args = ['--params-file', str(self.params['controller']), *STAY_AT_END]
        for label, chunk in self._controller_processes():
            env = self._segment_env(label)
            if len(chunk) == 1:
                self.group.start_node(label, 'hand_position_ctrl', 'hand_position_controller',
                                      ros_args + ['-r', f'__ns:=/{chunk[0]}'], extra_env=env)
            else:
                self.group.start_node(label, 'hand_position_ctrl', 'hand_position_controller', ros_args,
                                      args=['--vehicles', *chunk], extra_env=env)
            self._expect_controllers(chunk)

    def _plan_segments(self) -> Dict[str, int]:
        """A local mission's processes that send more than Fast DDS's shared-memory segment holds
        while the recorder lags, and the segment each gets (dds_segment), decided before any starts:
        the simulator first (the most streams, and every reader's), then the supervisor, then the
        controllers, each while /dev/shm has twice its size free beyond those before it. None of
        it with another RMW, or multi-host, where the profile is the user's."""
        if self.layout == 'single' or self.group.env.get(PROFILE_VARIABLES[0]) != str(LOOPBACK_PROFILE):
            return {}
        n = len(self.scenario.vehicle_names)
        senders = [('fleet_sim', segment.simulator_samples_per_step(n)),
                   ('nsb_supervisor', segment.supervisor_samples_per_step(n))]
        senders += [(label, segment.controllers_samples_per_step(len(chunk)))
                    for label, chunk in self._controller_processes()]
        lag_steps = self.scenario.data['simulation']['recorder_max_lag_steps'] if self.record else 0
        free, given = segment.shm_free_bytes(), {}
        for name, samples in senders:
            size, short = segment.larger_segment(samples, lag_steps, free, sum(given.values()))
            if short:
                print(f'fleet_mission: warning: {name}: /dev/shm has too little room ({free // segment.MIB} MiB '
                      f'free, {sum(given.values()) // segment.MIB} MiB of it for other processes) for a larger '
                      'shared-memory segment; it keeps Fast DDS\'s 512 KiB, and the recording may lose messages',
                      file=sys.stderr)
            if size is not None:
                given[name] = size
        return given

    def _segment_env(self, name: str) -> Optional[Dict[str, str]]:
        """The environment of process ``name``: params/fastdds_<name>.xml, the loopback profile with
        its planned segment (_plan_segments), or None for the group's profile as it is."""
        size = self.segments.get(name)
        if size is None:
            return None
        profile = segment.profile_with_segment(LOOPBACK_PROFILE, size, self.out / 'params' / f'fastdds_{name}.xml')
        return {variable: str(profile) for variable in PROFILE_VARIABLES}

    def _expect_controllers(self, names: List[str]) -> None:
        """The controller nodes of these vehicles must be in the graph before the clock starts."""
        for name in names:
            self.expected_nodes[f'hand_position_controller {name}'] = src.for_vehicle([src.CONTROLLER_NODE], name)[0]

    def _wait_for_graph(self, timeout_s: float = 60.0) -> None:
        """Every node in the graph before the simulator starts the clock."""
        deadline = time.monotonic() + timeout_s
        while True:
            self._check_processes()
            present = set(self.monitor.node_names())
            missing = [label for label, node in self.expected_nodes.items()
                       if not any(p.endswith(node) for p in present)]
            if not missing:
                return
            if time.monotonic() > deadline:
                raise MissionFailed(f'start-up timeout: {", ".join(missing)} did not appear in the ROS graph')
            self.progress.show(f'starting: waiting for {", ".join(missing)}')
            self.monitor.spin(0.1)

    def _check_processes(self, recorder_may_exit: bool = False) -> None:
        self.stop_request.check()
        for proc in self.group.processes:
            code = proc.poll()
            if code is None or (recorder_may_exit and proc is self._recorder() and code == 0):
                continue
            raise MissionFailed('node failed during start-up' if self.monitor is None else 'node died', proc)

    # ---------------------------------------------------------------- follow and end
    def follow(self) -> str:
        """Until the last step (or end_xi, or the wall timeout); returns the exit reason."""
        sim_wall_start = None
        while True:
            self.monitor.spin(0.05)
            self._check_processes(recorder_may_exit=True)
            if self._recorder_finished():
                # It closes the bag only once it holds the last step: the end, even if this (busy)
                # process has not taken the last /clock yet.
                return 'time limit'
            if self.monitor.source_trip:
                raise MissionFailed(f'strict_sources: {self.monitor.source_trip}')
            t = self.monitor.sim_time_s
            if t is None:
                self._check_wall_timeout()
                continue
            sim_wall_start = sim_wall_start or time.monotonic()
            status = self.monitor.status
            rtf = t / max(1e-6, time.monotonic() - sim_wall_start)
            self.progress.show(f'{self.scenario.name}: t {t:7.1f}/{self.duration_s:g} s  RTF {rtf:5.1f}  '
                               f'{_status_text(status)}')
            if t >= self.duration_s - 1e-9:
                self._await_recorded_end()
                return 'time limit'
            if self.end_xi is not None and status is not None and status.xi >= self.end_xi:
                return 'end_xi reached'
            self._check_wall_timeout()

    def _check_wall_timeout(self) -> None:
        if time.monotonic() - self.wall_start > self.wall_timeout_s:
            raise MissionFailed(f'wall timeout after {self.wall_timeout_s:g} s')

    def _await_recorded_end(self) -> None:
        """The recorder closes the bag by itself once it holds the last step of every stream."""
        recorder = self._recorder()
        if recorder is None:
            return
        self.progress.show(f'{self.scenario.name}: last step; waiting for the recorder', force=True)
        deadline = time.monotonic() + RECORDER_END_TIMEOUT_S + 20.0
        while recorder.poll() is None and time.monotonic() < deadline:
            self._check_processes(recorder_may_exit=True)
            self.monitor.spin(0.05)

    def _recorder_finished(self) -> bool:
        recorder = self._recorder()
        return recorder is not None and recorder.poll() == 0

    def _recorder(self) -> Optional[ManagedProcess]:
        """The process that hosts the recorder (the container in the single layout), or None."""
        if not self.record:
            return None
        host = CONTAINER if self.layout == 'single' else 'recorder'
        return next((p for p in self.group.processes if p.name == host), None)

    def _recorder_stop_timeout_s(self) -> float:
        """How long the recorder's process may take to stop after SIGINT. The container of the single
        layout closes its bag first and then destroys every node; each endpoint costs in proportion
        to those still there (Fast DDS scans them), so 200 vehicles took 25 s on 2 cores
        (2026-12-18: the recorder's node 6.6 s, the other 202 nodes 18.5 s). 0.3 s a vehicle
        leaves room for a VM twice as slow; a healthy container exits long before."""
        if self.layout != 'single':
            return 10.0
        return 10.0 + 0.3 * len(self.scenario.vehicle_names)

    # ---------------------------------------------------------------- stop
    def stop(self) -> MissionOutcome:
        """Stop every node, then the recorder (if it did not finish by itself), and release the domain."""
        cpu_s = {p.name: p.cpu_time_s() for p in self.group.processes}
        recorder = self._recorder()
        for proc in self.group.processes:
            if proc is not recorder and proc.poll() is None:
                self.group.stop(proc, timeout_s=5.0)
        if recorder is not None and recorder.poll() is None:
            time.sleep(0.3)   # an interrupted mission: let the recorder take what is in flight
            self.group.stop(recorder, timeout_s=self._recorder_stop_timeout_s())
        timeline = {}
        if self.monitor is not None:
            timeline = self.monitor.timeline.custom_data()
            self.monitor.close()
        self.reservation.close()
        return MissionOutcome(
            exit_reason='', failed=None, domain_id=self.reservation.domain_id,
            node_exit_codes={p.name: p.poll() for p in self.group.processes},
            node_cpu_time_s={name: round(v, 2) for name, v in cpu_s.items() if v is not None},
            wall_time_s=time.monotonic() - self.wall_start, clock_timeline=timeline)
