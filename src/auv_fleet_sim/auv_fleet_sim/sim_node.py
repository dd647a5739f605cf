"""fleet_sim: one simulator node that owns every vehicle of the fleet.

Publishes (per vehicle ``<v>`` from the ``vehicles`` parameter):
  <v>/odom               nav_msgs/Odometry  what the vehicle's navigation believes (navigation.*): pose in
                         world_ned, twist ground-referenced in <v>/base_link_frd; with navigation.mode 'ideal'
                         the ground truth itself (the same bytes as ground_truth/odom)
  <v>/ground_truth/odom  nav_msgs/Odometry  the simulator's true state, the same encoding (for the recorder)
  <v>/water_velocity  geometry_msgs/TwistStamped  velocity relative to water (DVL water track), body frame;
                      the truth in both navigation modes (the navigation model's errors are on the position,
                      attitude, rates and the ground-referenced velocity of odom)
and /tf (tf2_msgs/TFMessage: world_ned -> <v>/base_link_frd for the whole fleet, one message per
state step), /tf_static (map (ENU) -> world_ned, <v>/base_link_frd -> <v>/base_link (FLU)),
/robot_description (std_msgs/String, latched: the LAUV's URDF, links base_link_frd and base_link,
for viewers that attach it to each vehicle with the frame prefix '<v>/'),
/clock, /obstacles (fleet_msgs/ObstacleTrackArray, latched), /diagnostics.
Subscribes <v>/wrench_cmd (geometry_msgs/WrenchStamped, body FRD).

Time modes:
  lockstep  (default) publish state for step k, wait until every vehicle's command stamped
            t_k arrived, then integrate to k+1. Deterministic and as fast as the graph goes.
            A command missing after ``lockstep_timeout_s`` of wall time is reported and the
            step goes on with that vehicle's last command: the simulator never hangs.
            With ``wait_for_recorder`` the recorder is in the loop too: the next step waits while
            /fleet_recorder/progress is more than ``recorder_max_lag_steps`` behind (the same
            timeout applies; ``recorder waits expired`` in /diagnostics counts it).
  realtime  paced by the wall clock; the latest command of each vehicle is used. The latency
            from a state's stamp (the tick at which sim time reached it) to the receipt of each
            vehicle's command for that stamp is reported in /diagnostics and logged at the end time.
            Once every vehicle has answered a state, the next interval is integrated ahead (taken
            at the tick only if no command changed since) and the rest of that state goes out (the
            truth, obstacles, diagnostics, /tf, /clock): at the tick itself only the odometry and
            water velocities are computed and sent.

Sources (fleet_common.sources): <v>/wrench_cmd is expected from ``expected_publishers.wrench_cmd``
(the vehicle's controller); another publisher is an ERROR in /diagnostics and one log line.
"""
from __future__ import annotations

import collections
import time
from functools import partial
from typing import Dict, Optional

import numpy as np
from rclpy.exceptions import ParameterUninitializedException
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from tf2_msgs.msg import TFMessage

from auv_model.geometry import urdf
from auv_model.lauv import LauvModel
from auv_model.params import load_params
from fleet_common import conversions as cv
from fleet_common import diagnostics as diag
from fleet_common import sources as src
from fleet_common import validation as val
from fleet_common.ros_parameters import declare, set_verdict
from fleet_common.spin import run_nodes
from fleet_common.qos import COMMAND_QOS, LATCHED_QOS, PROGRESS_QOS, STATE_PUB_QOS, TF_QOS, TF_STATIC_QOS
from fleet_msgs.msg import ObstacleTrackArray

from .navigation import DeadReckoning, NavigationConfig, navigation_rng
from .parameters import SIMULATOR_PARAMETERS
from .world import NS_PER_S, FleetWorld, LockstepBarrier, Obstacles, RecorderGate, initial_fleet_state

SPECS = {spec.name: spec for spec in SIMULATOR_PARAMETERS}


def _listed(value, default=()) -> list:
    """An array parameter's value as a list; ``default`` when it is typed and unset (e.g. no obstacles)."""
    return list(default) if value is None else list(value)


def _read_obstacles(values: dict) -> Obstacles:
    """The obstacles.* arrays (unset: no obstacles; velocity unset: at rest), checked for sizes and sense."""
    ids = _listed(values['obstacles.ids'])
    m = len(ids)
    fields = {}
    for name, per in (('obstacles.position_ned', 3), ('obstacles.velocity_ned', 3),
                      ('obstacles.radius_m', 1), ('obstacles.avoidance_radius_m', 1)):
        default = [0.0] * (per * m) if name == 'obstacles.velocity_ned' else ()
        array = np.array(_listed(values[name], default), dtype=float)
        if array.size != per * m:
            raise ValueError(f'parameter {name}: need {per * m} values for {m} obstacles (got {array.size})')
        fields[name] = array.reshape(m, per) if per > 1 else array
    rows = np.column_stack((fields['obstacles.position_ned'], fields['obstacles.velocity_ned'],
                            fields['obstacles.radius_m'], fields['obstacles.avoidance_radius_m'])) \
        if m else np.zeros((0, 8))
    problem = val.check_obstacles(ids, rows)
    if problem:
        raise ValueError(f'parameter {problem}')
    return Obstacles(tuple(ids), rows[:, :3].copy(), rows[:, 3:6].copy(), rows[:, 6].copy(), rows[:, 7].copy())


class FleetSimNode(Node):

    def __init__(self, **node_kwargs):
        super().__init__('fleet_sim', **node_kwargs)   # node_kwargs: e.g. cli_args in a container
        config = self._read_config(declare(self, SIMULATOR_PARAMETERS))
        self.names = config['vehicles']
        model = LauvModel(load_params(config['vehicle_model_file']))
        state = initial_fleet_state(config['initial_position_ned'], config['initial_euler_rad'],
                                    config['initial_surge_mps'])
        self.world = FleetWorld(model, self.names, state, config['current_ned'], config['obstacles'],
                                1.0 / config['physics_rate_hz'], config['actuation'])
        self.state_period_ns = int(round(NS_PER_S / config['state_rate_hz']))
        if self.state_period_ns % self.world.physics_dt_ns:
            raise ValueError('parameter state_rate_hz: the state period must be a whole number of '
                             f'physics steps (physics_rate_hz={config["physics_rate_hz"]})')
        self.time_mode = config['time_mode']
        self.lockstep_timeout_s = config['lockstep_timeout_s']
        self.end_time_ns = int(round(config['end_time_s'] * NS_PER_S))
        self.obstacle_period_ns = int(round(config['obstacle_period_s'] * NS_PER_S))
        self.thrust_limit_n = model.params.thrust_max_n
        self.moment_limit_nm = float(np.max(model.fin_moment_limits(np.array([3.0]))))

        self.rejections = diag.RejectionCounter(self.get_logger())
        self.late_commands = {name: 0 for name in self.names}
        self.last_command_ns = {name: None for name in self.names}
        self.unresponsive = set()
        self.muted = set(self._array('faults.mute_odometry'))
        self.seed = config['seed']
        self.rng = np.random.default_rng(self.seed)   # the one source of randomness of the simulation
        # The navigation draws from a stream of its own of the seed: the draws of self.rng stay as they are.
        self.navigation = DeadReckoning(config['navigation'], len(self.names), navigation_rng(self.seed),
                                        self.state_period_ns / NS_PER_S)

        self._init_topics()
        self.steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        wrench_sources = self._array('expected_publishers.wrench_cmd')
        self.sources = src.SourceWatch({f'/{name}/wrench_cmd': src.for_vehicle(wrench_sources, name)
                                        for name in self.names})
        src.watch_publishers(self, self.sources, config['source_check_period_s'], self._on_unexpected_publishers)
        self.barrier = LockstepBarrier(self.names)
        self.step_opened_wall = time.monotonic()
        self.last_obstacle_ns = None
        self.held = None                      # what the last state step has not sent yet (_publish_held)
        self.diag_cadence = diag.Cadence()
        self.finished = False
        self.exit_at_end = config['exit_at_end']
        self.done = False     # the end is complete and exit_at_end: fleet_common.spin lets the process exit
        self.steps = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._init_startup(config)
        self._init_time_mode(config)
        self.get_logger().info(
            f'simulating {len(self.names)} vehicles ({", ".join(self.names)}) in {self.time_mode} mode, '
            f'physics {config["physics_rate_hz"]:g} Hz, state {config["state_rate_hz"]:g} Hz, '
            f'model {model.params.name}, actuation {config["actuation"]}')

    def _init_topics(self):
        """Publishers and subscriptions, per vehicle namespace, built in a loop."""
        # /clock keeps its last samples for late joiners (transient local; volatile readers, e.g.
        # use_sim_time nodes, are unaffected): an observer that matches the simulator only after
        # end_time_s (discovery can take seconds on a loaded machine) still learns the end.
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.obstacle_pub = self.create_publisher(ObstacleTrackArray, '/obstacles', LATCHED_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Ground truth on /tf for every vehicle (muted odometry included: TF is the simulator's
        # truth, not what the fleet receives), serialized like the state.
        self.tf_pub = self.create_publisher(TFMessage, '/tf', TF_QOS)
        self.tf_encoder = cv.TransformsEncoder(cv.WORLD_FRAME, [cv.body_frame(name) for name in self.names])
        self.tf_static_pub = self.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        self.tf_static_pub.publish(cv.static_transforms(self.world.t_ns, self.names))
        self.description_pub = self.create_publisher(String, '/robot_description', LATCHED_QOS)
        self.description_pub.publish(String(data=urdf()))
        # State goes out and commands come in serialized (raw): see fleet_common.cdr.
        self.odom_pubs, self.water_pubs, self.wrench_subs = [], [], []
        self.odom_encoders = [cv.OdometryEncoder(name) for name in self.names]
        self.truth_encoders = [cv.OdometryEncoder(name) for name in self.names]
        self.water_encoders = [cv.VectorPairEncoder(cv.body_frame(name)) for name in self.names]
        self.body_frames = [cv.body_frame(name) for name in self.names]
        # Ground truth: the same encoding and QoS as odom; only the recorder reads it (see _init_startup).
        self.truth_pubs = []
        for index, name in enumerate(self.names):
            self.odom_pubs.append(self.create_publisher(Odometry, f'/{name}/odom', STATE_PUB_QOS))
            self.truth_pubs.append(self.create_publisher(Odometry, f'/{name}/ground_truth/odom', STATE_PUB_QOS))
            self.water_pubs.append(self.create_publisher(TwistStamped, f'/{name}/water_velocity', STATE_PUB_QOS))
            self.wrench_subs.append(self.create_subscription(
                WrenchStamped, f'/{name}/wrench_cmd', lambda data, i=index: self._on_wrench(i, data),
                COMMAND_QOS, raw=True))

    def _init_time_mode(self, config):
        """The timers of the time mode: lockstep (start checks, barrier timeout) or real time (the tick)."""
        if self.time_mode == 'lockstep':
            self.create_timer(0.02, self._check_lockstep_timeout, clock=self.steady_clock)
            self.end_logged = False
            self._start_timer = self.create_timer(config['startup_delay_s'], self._start_lockstep,
                                                  clock=self.steady_clock)
        else:
            self.wall_start = None
            # Sim time reaches a state's stamp at the tick that publishes it: stamp -> tick wall time
            # for the last few states, and stamp -> command received [ms] (first per vehicle and stamp).
            self.tick_wall_of_stamp = collections.OrderedDict()
            self.command_latency_ms = collections.deque(maxlen=100_000)
            # One tick per state period: rcl timers keep absolute deadlines, so states go out on time.
            self.create_timer(self.state_period_ns / NS_PER_S, self._realtime_tick, clock=self.steady_clock)

    def _init_startup(self, config):
        """What the first state waits for (both time modes): matched links, and the recorder."""
        self.created_wall = time.monotonic()
        self.startup_timeout_s = config['startup_timeout_s']
        # The recorder reads every state topic too: one more matched reader each, on our side
        # of the match as well (its ready message only says that its readers matched).
        extra = 1 if config['wait_for_recorder'] else 0
        self.startup_state_readers = config['startup_state_readers'] + extra
        self.startup_water_readers = config['startup_water_readers'] + extra
        # Ground truth is read by a recorder (every record profile keeps <v>/ground_truth/odom,
        # fleet_analysis.topics) and by the acoustic link (startup_truth_readers).
        self.startup_truth_readers = config['startup_truth_readers'] + extra
        self.wait_for_recorder = config['wait_for_recorder']
        # The fleet streams every record profile takes, and /tf if this one does (see _startup_missing).
        self.recorder_pubs = {'/clock': self.clock_pub, '/diagnostics': self.diag_pub,
                              **({'/tf': self.tf_pub} if config['recorder_records_tf'] else {})}
        self.recorder_ready = not self.wait_for_recorder
        if self.wait_for_recorder:
            self.create_subscription(String, '/fleet_recorder/ready', self._on_recorder_ready, LATCHED_QOS)
        # In lockstep the recorder may also hold the clock (see RecorderGate).
        lag = config['recorder_max_lag_steps'] if self.time_mode == 'lockstep' and self.wait_for_recorder else 0
        self.recorder_gate = RecorderGate(lag, self.state_period_ns)
        self.held_for_recorder_wall = None    # wall time the open step began to wait for the recorder
        self.recorder_holds = 0               # steps that waited for the recorder (not an error)
        if self.recorder_gate.enabled:
            self.create_subscription(ClockMsg, '/fleet_recorder/progress', self._on_recorder_progress, PROGRESS_QOS,
                                     raw=True)

    # ---------------------------------------------------------------- parameters
    def _array(self, name, default=()):
        try:
            value = self.get_parameter(name).value
        except ParameterUninitializedException:   # typed, never set: e.g. no obstacles
            value = None
        return list(default) if value is None else list(value)

    def _read_config(self, values: dict) -> dict:
        """The declared values (types, ranges and choices already checked) -> the world's configuration."""
        g = values.__getitem__
        vehicles = list(g('vehicles'))
        n = len(vehicles)
        if n == 0 or len(set(vehicles)) != n or not all(vehicles):
            raise ValueError(f'parameter vehicles: need unique, non-empty names (got {vehicles})')
        if not g('vehicle_model_file'):
            raise ValueError('parameter vehicle_model_file: path to a config/vehicles/*.yaml is required')

        def sized(name, per_vehicle):
            array = np.array(_listed(g(name)), dtype=float)
            if array.size != per_vehicle * n or not np.all(np.isfinite(array)):
                raise ValueError(f'parameter {name}: need {per_vehicle * n} finite values for {n} vehicles '
                                 f'(got {array.size})')
            return array.reshape(n, per_vehicle) if per_vehicle > 1 else array

        current = np.array(g('current_ned'), dtype=float)
        if current.shape != (3,) or not np.all(np.isfinite(current)):
            raise ValueError(f'parameter current_ned: need 3 finite values (got {list(current)})')
        return dict(
            vehicles=vehicles, vehicle_model_file=g('vehicle_model_file'), actuation=g('actuation'),
            physics_rate_hz=g('physics_rate_hz'), state_rate_hz=g('state_rate_hz'), time_mode=g('time_mode'),
            lockstep_timeout_s=g('lockstep_timeout_s'), startup_delay_s=g('startup_delay_s'),
            startup_timeout_s=g('startup_timeout_s'), startup_state_readers=max(1, int(g('startup_state_readers'))),
            startup_water_readers=max(0, int(g('startup_water_readers'))),
            startup_truth_readers=max(0, int(g('startup_truth_readers'))),
            wait_for_recorder=bool(g('wait_for_recorder')), recorder_records_tf=bool(g('recorder_records_tf')),
            seed=int(g('seed')),
            recorder_max_lag_steps=int(g('recorder_max_lag_steps')),
            exit_at_end=bool(g('exit_at_end')),
            end_time_s=max(0.0, g('end_time_s')), current_ned=current,
            initial_position_ned=sized('initial.position_ned', 3), initial_euler_rad=sized('initial.euler_rad', 3),
            initial_surge_mps=sized('initial.surge_mps', 1), obstacles=_read_obstacles(values),
            obstacle_period_s=g('obstacle_period_s'), source_check_period_s=g('source_check_period_s'),
            navigation=NavigationConfig.from_parameters(values))

    def _on_set_parameters(self, params):
        """Validate only; _after_set_parameters applies the set once it is accepted. The world is built at
        start-up: only the lockstep timeout and the muted vehicles may change while running."""
        return set_verdict(SPECS, params, 'the simulator', self._unknown_muted)

    def _unknown_muted(self, param) -> Optional[str]:
        if param.name == 'faults.mute_odometry':
            unknown = sorted(set(_listed(param.value)) - set(self.names))
            if unknown:
                return f'faults.mute_odometry: unknown vehicles {unknown}'
        return None

    def _after_set_parameters(self, params):
        for param in params:
            if param.name == 'lockstep_timeout_s':
                self.lockstep_timeout_s = param.value
            elif param.name == 'faults.mute_odometry':
                self.muted = set(_listed(param.value))
                self.get_logger().warning(f'fault injection: odometry muted for {sorted(self.muted) or "nobody"}')

    # ---------------------------------------------------------------- commands
    def _on_unexpected_publishers(self, topic: str, nodes):
        expected = ', '.join(sorted(self.sources.expected[topic]))
        self.get_logger().error(f'unexpected publisher {src.describe(topic, nodes)} (expected {expected})')

    def _wrench_problem(self, index: int, t_ns: int, frame_id: str, force, torque):
        return val.first_problem(
            val.check_frame('header.frame_id', frame_id, self.body_frames[index]),
            val.check_stamp(t_ns, self.last_command_ns[self.names[index]], self.world.t_ns + self.state_period_ns),
            val.check_wrench(force, torque, self.thrust_limit_n, self.moment_limit_nm))

    def _on_wrench(self, index: int, data: bytes):
        name = self.names[index]
        topic = f'/{name}/wrench_cmd'
        fields = self.rejections.checked(topic, cv.wrench_from_cdr, data, partial(self._wrench_problem, index))
        if fields is None:
            return
        stamp_ns, _, force, torque = fields
        if name in self.unresponsive:
            self.unresponsive.discard(name)   # it answers again: wait for it from the next step on
            self.get_logger().info(f'{name}: commands are back')
        if self.time_mode == 'lockstep' and stamp_ns != self.barrier.step_ns:
            # Late reply to an earlier step (after a timeout): too late to use, not an error of the sender.
            return
        if self.time_mode == 'realtime' and stamp_ns != self.last_command_ns[name]:
            self._record_command_latency(stamp_ns)
        self.last_command_ns[name] = stamp_ns
        self.world.hold_command(index, cv.tau_from_wrench(force, torque))
        if self.barrier.arrive(name, stamp_ns) and self.barrier.complete:
            if self.time_mode == 'lockstep':
                self._step_lockstep()
            else:
                self._after_realtime_answers()

    # ---------------------------------------------------------------- lockstep
    def _ready_to_start(self) -> bool:
        """Every link of the first step is matched (or startup_timeout_s passed: a warning), so no first
        state, command or recorded message is lost to discovery; logs the start once."""
        waited = time.monotonic() - self.created_wall
        missing = self._startup_missing()
        if missing and waited < self.startup_timeout_s:
            return False
        if missing:
            self.get_logger().warning(f'starting without {"; ".join(missing)} after {waited:.1f} s')
        else:
            self.get_logger().info(f'every vehicle has a matched command publisher and {self.startup_state_readers} '
                                   f'state reader(s){", the recorder is ready" if self.wait_for_recorder else ""} '
                                   f'after {waited:.1f} s: starting the clock')
        return True

    def _start_lockstep(self):
        if not self._ready_to_start():
            return
        self._start_timer.cancel()
        self.destroy_timer(self._start_timer)
        self._publish_state()

    def _startup_missing(self):
        """What the first lockstep step still waits for, one phrase per vehicle (and the recorder)."""
        missing = []
        for i, name in enumerate(self.names):
            lacks = [what for what, ok in (
                ('command publisher', self.wrench_subs[i].get_publisher_count() > 0),
                ('odometry readers', self.odom_pubs[i].get_subscription_count() >= self.startup_state_readers),
                ('water velocity readers', self.water_pubs[i].get_subscription_count() >= self.startup_water_readers),
                ('ground truth readers', self.truth_pubs[i].get_subscription_count() >= self.startup_truth_readers))
                if not ok]
            if lacks:
                missing.append(f'{name}: {", ".join(lacks)}')
        if not self.recorder_ready:
            missing.append('the recorder')
        elif self.wait_for_recorder and min(pub.get_subscription_count() for pub in self.recorder_pubs.values()) < 1:
            missing.append(f'the recorder on {", ".join(self.recorder_pubs)}')
        return missing

    def _on_recorder_ready(self, msg: String):
        if not self.recorder_ready:
            self.get_logger().info(f'recorder: {msg.data}')
        self.recorder_ready = True

    def _on_recorder_progress(self, data: bytes):
        progress_ns = self.rejections.decoded('/fleet_recorder/progress', cv.clock_from_cdr, data)
        if progress_ns is None:
            return
        self.recorder_gate.on_progress(progress_ns)
        if self.held_for_recorder_wall is not None:
            self._step_lockstep()

    def _step_lockstep(self):
        if self.finished:
            self._finish_lockstep()
            return
        if not self.recorder_gate.allows(self.world.t_ns + self.state_period_ns):
            if self.held_for_recorder_wall is None:
                self.held_for_recorder_wall = time.monotonic()
                self.recorder_holds += 1
            return
        self.held_for_recorder_wall = None
        self.world.advance(self.state_period_ns)
        self.steps += 1
        self._publish_state()

    def _finish_lockstep(self):
        """The last step (stamped end_time_s) is answered, or given up on: the mission's end, once."""
        if self.end_logged:
            return
        self.end_logged = True
        missing = self.barrier.missing()
        answered = 'every vehicle answered' if not missing else f'no answer from {", ".join(missing)}'
        self.get_logger().info(f'end time {self.world.t_s:g} s reached, last step complete ({answered}); '
                               + ('exiting' if self.exit_at_end else 'holding the final state'))
        self.done = self.exit_at_end

    def _check_lockstep_timeout(self):
        if self.barrier.step_ns is None or (self.finished and self.end_logged):
            return
        if self.held_for_recorder_wall is not None:
            self._check_recorder_wait()
            return
        if time.monotonic() - self.step_opened_wall < self.lockstep_timeout_s:
            return
        if self.barrier.complete:
            if self.barrier.awaited == 0:   # nobody answers at all: keep time going, slowly
                self._step_lockstep()
            return
        missing = self.barrier.missing()
        for name in missing:
            self.late_commands[name] += 1
        # Do not wait for them again until they answer: one timeout per outage, not per step.
        self.unresponsive.update(missing)
        self.diag_cadence.extra = True     # the next state carries the count to /diagnostics (and the bag)
        self.get_logger().warning(
            f'no command stamped {self.world.t_s:.2f} s from {", ".join(missing)} within '
            f'{self.lockstep_timeout_s:g} s; holding their last command until they answer again')
        self._step_lockstep()

    def _check_recorder_wait(self):
        waited = time.monotonic() - self.held_for_recorder_wall
        if waited < self.lockstep_timeout_s:
            return
        self.recorder_gate.give_up()
        self.diag_cadence.extra = True
        self.get_logger().warning(
            f'the recorder is still more than {self.recorder_gate.max_lag_ns // self.state_period_ns} steps '
            f'behind after {waited:.1f} s; stepping on without it until it catches up (the recording may miss steps)')
        self._step_lockstep()

    # ---------------------------------------------------------------- real time
    def _realtime_tick(self):
        now = time.monotonic()
        self._publish_held()                       # a vehicle did not answer the last state in time
        if self.wall_start is None:
            if not self._ready_to_start():
                return
            self.wall_start = now
            self._publish_realtime_state(now)
            return
        # One step per tick; after a stall longer than a period, catch up with the wall clock.
        due_steps = max(self.steps + 1, int((now - self.wall_start) * NS_PER_S // self.state_period_ns))
        while self.steps < due_steps and not self.finished:
            self.world.advance(self.state_period_ns)
            self.steps += 1
            if self.steps < due_steps:
                continue
            self._publish_realtime_state(now)

    def _after_realtime_answers(self):
        """Every vehicle answered the last state: now send what the tick held back (truth,
        diagnostics, /tf, /clock) and do what the next tick would do before it could publish
        (integrate the next interval, exact unless a command changes before the tick), so neither
        delays a state or its answers."""
        self._publish_held()
        if not self.finished:
            self.world.precompute(self.state_period_ns)

    def _publish_realtime_state(self, tick_wall: float):
        self.tick_wall_of_stamp[self.world.t_ns] = tick_wall
        while len(self.tick_wall_of_stamp) > 64:       # answers older than 6 s are not latency
            self.tick_wall_of_stamp.popitem(last=False)
        self._publish_state()

    def _record_command_latency(self, stamp_ns: int):
        tick_wall = self.tick_wall_of_stamp.get(stamp_ns)
        if tick_wall is not None:                      # answers a state we published
            self.command_latency_ms.append((time.monotonic() - tick_wall) * 1e3)

    def command_latency_summary(self):
        """Real time: (p50, p99, count) of state stamp -> command received [ms], or None."""
        if self.time_mode != 'realtime' or not self.command_latency_ms:
            return None
        p50, p99 = np.percentile(np.fromiter(self.command_latency_ms, float), [50, 99])
        return float(p50), float(p99), len(self.command_latency_ms)

    # ---------------------------------------------------------------- output
    def _publish_state(self):
        world = self.world
        t_ns = world.t_ns
        eta, q, nu, omega = world.odometry_arrays()
        eta_est, q_est, nu_est, omega_est = self.navigation.step(t_ns, eta, q, nu, omega)
        if self.end_time_ns and t_ns >= self.end_time_ns:
            self.finished = True
        # Real time: the barrier only tells when every answer is in (muted vehicles give none).
        self.barrier.open(t_ns, skip=self.unresponsive if self.time_mode == 'lockstep' else self.muted)
        self.step_opened_wall = time.monotonic()
        odometry = self._send_loop_inputs(t_ns, eta_est, q_est, nu_est, omega_est)
        # Then what nobody in the loop waits for: each vehicle's truth (muted ones too; ideal
        # navigation: the odometry's own bytes), the obstacles, diagnostics, /tf, and /clock last,
        # when everything else of step k is out. In real time all of it waits for the answers.
        same = odometry if self.navigation.ideal else {}
        first = [(self.truth_pubs[i], same.get(i) or self.truth_encoders[i].encode(t_ns, eta[i], q[i], nu[i],
                                                                                   omega[i]))
                 for i in range(len(self.names))]
        if self.last_obstacle_ns is None or t_ns - self.last_obstacle_ns >= self.obstacle_period_ns:
            self.last_obstacle_ns = t_ns
            first.append((self.obstacle_pub, cv.array_to_obstacles(t_ns, world.obstacles.ids, world.obstacle_rows())))
        diagnostics = cv.ns_to_stamp(t_ns) if self.diag_cadence.due(t_ns, force=self.finished) else None
        last = [(self.tf_pub, self.tf_encoder.encode(t_ns, eta, q)), (self.clock_pub, cv.clock_cdr(t_ns))]
        self.held = (first, diagnostics, last)
        if self.time_mode == 'lockstep' or self.finished:
            self._publish_held()
        if self.finished and self.time_mode == 'realtime':
            self.get_logger().info(f'end time {t_ns / NS_PER_S:g} s reached; '
                                   + ('exiting' if self.exit_at_end else 'holding the final state'))
            self.done = self.exit_at_end
            latency = self.command_latency_summary()
            if latency:
                self.get_logger().info('real time: state stamp -> command received: p50 %.3f ms, p99 %.3f ms '
                                       'over %d commands' % latency)

    def _send_loop_inputs(self, t_ns: int, eta, q, nu, omega) -> Dict[int, bytes]:
        """What the loop waits on: lockstep, every odometry first (the supervisor needs all of them
        before any controller can answer); real time, each vehicle's odometry and water velocity
        together, so its controller answers at once. -> the odometry bytes by vehicle index."""
        nu_r, omega_r = self.world.water_velocity_arrays()
        live = [i for i, name in enumerate(self.names) if name not in self.muted]
        odometry = {i: self.odom_encoders[i].encode(t_ns, eta[i], q[i], nu[i], omega[i]) for i in live}
        water = {i: self.water_encoders[i].encode(t_ns, nu_r[i], omega_r[i]) for i in live}
        if self.time_mode == 'realtime':
            sends = [pair for i in live for pair in ((self.odom_pubs[i], odometry[i]), (self.water_pubs[i], water[i]))]
        else:
            sends = [(self.odom_pubs[i], odometry[i]) for i in live] + [(self.water_pubs[i], water[i]) for i in live]
        for publisher, data in sends:
            publisher.publish(data)
        return odometry

    def _publish_held(self):
        """The truth, diagnostics, /tf and /clock of the last state, if not out yet."""
        if self.held is None:
            return
        (first, diagnostics_stamp, last), self.held = self.held, None
        for publisher, data in first:
            publisher.publish(data)
        if diagnostics_stamp is not None:
            self._publish_diagnostics(diagnostics_stamp)
        for publisher, data in last:
            publisher.publish(data)

    def _latency_key_values(self):
        latency = self.command_latency_summary()
        if latency is None:
            return []
        return [('command latency p50 [ms]', f'{latency[0]:.2f}'), ('command latency p99 [ms]', f'{latency[1]:.2f}')]

    def _publish_diagnostics(self, stamp):
        stats = self.world.stats
        statuses = []
        for i, name in enumerate(self.names):
            level = diag.WARN if self.late_commands[name] else diag.OK
            message = f'{self.late_commands[name]} late commands' if self.late_commands[name] else 'ok'
            statuses.append(diag.make_status(
                f'fleet_sim: {name} actuators', name, level, message, [
                    ('commands', stats.updates[i]),
                    ('thrust saturated', stats.saturated[i, 0]),
                    ('pitch moment saturated', stats.saturated[i, 1]),
                    ('yaw moment saturated', stats.saturated[i, 2]),
                    ('saturated time [s]', f'{stats.saturated_time_s[i]:.2f}'),
                    ('max excess thrust [N]', f'{stats.max_excess[i, 0]:.3g}'),
                    ('max excess moments [N m]', f'{max(stats.max_excess[i, 1:]):.3g}'),
                    ('late commands', self.late_commands[name])]))
        rejected = self.rejections.total
        statuses.append(diag.make_status(
            'fleet_sim: inputs', 'fleet_sim', diag.WARN if rejected else diag.OK,
            f'{rejected} rejected messages' if rejected else 'ok',
            [('sim time [s]', f'{self.world.t_s:.2f}'), ('time mode', self.time_mode),
             ('steps held for the recorder', self.recorder_holds),
             ('recorder waits expired', self.recorder_gate.expired),
             *self._latency_key_values(), *self.rejections.key_values()]))
        statuses.append(diag.sources_status('fleet_sim: sources', 'fleet_sim', self.sources))
        self.diag_pub.publish(diag.make_array(stamp, statuses))


def main(args=None):
    run_nodes('fleet_sim', lambda: [FleetSimNode()], args)


if __name__ == '__main__':
    main()
