"""nsb_supervisor: the central NSB supervisor (COLAV > formation keeping > path following).

Subscribes /<v>/odom for every vehicle of the ``vehicles`` parameter and /obstacles; with
``path_velocity: relative`` also /<v>/water_velocity (the velocity through the water, e.g. a DVL's
water track), which the path task (31) then damps instead of the ground velocity.
Publishes /<v>/hand_accel_cmd (geometry_msgs/AccelStamped, mu in world_ned) for every vehicle,
/fleet/status (fleet_msgs/FleetStatus), /fleet/path (nav_msgs/Path, latched),
/fleet/markers (visualization_msgs/MarkerArray, world_ned: each LAUV to scale with its heading,
its name, hand point and hand velocity, formation slot; obstacles with their avoidance radius;
COLAV pairs while active; the path) and /diagnostics.

Updates are driven by state stamps: when every non-stale vehicle's odometry for stamp t is
in (or ``lockstep_wait_s`` of wall time has passed), it computes mu from the states at t and
stamps it t (a vehicle waited for in vain is not waited for again until its odometry comes: one
wait per outage), so the hand-position controllers can answer the simulator in lockstep. In real time
(``time_mode``) the controllers answer with the latest mu, and the update comes
``realtime_update_delay_s`` later, after their answers on a shared machine. Between
updates at ``rate_hz`` it re-sends the held mu with the newer stamp (zero-order hold).
A vehicle whose odometry is older than ``state_timeout_s`` is stale: flagged in status and
diagnostics, left out of formation and path tasks (others keep their slots), still avoided,
and its mu is zero. Nothing non-finite is ever published.
Sources (fleet_common.sources): odometry and /obstacles are expected from
``expected_publishers.state`` (the simulator); another publisher is an ERROR in /diagnostics and
one log line.
"""
from __future__ import annotations

import math
import time
from functools import partial
from typing import Dict, List, Optional

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, Point, TwistStamped
from nav_msgs.msg import Odometry, Path
from visualization_msgs.msg import Marker, MarkerArray

from auv_model.geometry import part_frames, part_poses_ned, parts as hull_parts
from auv_model.kinematics import hand_points_from_odometry
from fleet_common import conversions as cv
from fleet_common import diagnostics as diag
from fleet_common import sources as src
from fleet_common import validation as val
from fleet_common.ros_parameters import declare
from fleet_common.spin import run_nodes
from fleet_common.qos import COMMAND_PUB_QOS, LATCHED_QOS, PUBLISHER_DEPTH, STATE_QOS, STATUS_PUB_QOS
from fleet_common.units import NS_PER_S
from fleet_msgs.msg import FleetStatus, ObstacleTrackArray

from .status import fleet_status, path_message
from .tracks import TrackHistory
from .nsb import NsbSupervisor, supervisor_update_due, supervisor_update_intervals
from .parameters import SUPERVISOR_PARAMETERS, mission_config_from_parameters, path_parameter_specs, validate_parameter


# /fleet/markers: the LAUV to scale (auv_model.geometry) and what the supervisor sees and commands.
HULL_PARTS = hull_parts()
HULL_FRAMES = part_frames(HULL_PARTS)
PART_MARKERS = {'cylinder': Marker.CYLINDER, 'sphere': Marker.SPHERE, 'box': Marker.CUBE}
PART_COLORS = {'hull': (1.0, 0.75, 0.1, 1.0), 'nose': (0.15, 0.15, 0.15, 1.0), 'fin': (0.25, 0.25, 0.25, 1.0)}
STALE_RGBA = (0.5, 0.5, 0.5, 1.0)
SLOT_RGBA = (0.0, 0.8, 0.2, 0.5)
NAME_OFFSET_NED = np.array([0.0, 0.0, -1.5])    # the name 1.5 m above the vehicle
VELOCITY_ARROW_S = 5.0                          # the arrow ends where the hand point is in 5 s
OBSTACLE_HEIGHT_M = 60.0
PATH_MARKER_POINTS = 200
#: The COLAV pairs marker has a segment per pair up to this many per vehicle, the active pairs
#: first when the fleet has more pairs (vehicles kept d_COLAV apart have at most 12 neighbours that
#: close, 6 pairs each): a marker of all n (n - 1) / 2 pairs would be ~1 MB at 200 vehicles.
PAIR_SEGMENTS_PER_VEHICLE = 6


class NsbSupervisorNode(Node):

    def __init__(self, **node_kwargs):
        super().__init__('nsb_supervisor', **node_kwargs)   # node_kwargs: e.g. cli_args in a container
        declare(self, SUPERVISOR_PARAMETERS)
        path_type = self.get_parameter('path.type').value
        self.path_specs = path_parameter_specs(path_type)
        declare(self, self.path_specs)
        values = self._parameter_values()
        self.names, config = mission_config_from_parameters(values)
        self.n = len(self.names)
        self.core = NsbSupervisor(config)
        self.h = values['hand_length_m']
        self.period_ns = int(round(NS_PER_S / values['rate_hz']))
        self.state_timeout_ns = int(values['state_timeout_s'] * NS_PER_S)
        self.lockstep_wait_s = values['lockstep_wait_s']
        self.realtime = values['time_mode'] == 'realtime'
        self.update_delay_s = values['realtime_update_delay_s']
        self.end_time_ns = int(round(values['end_time_s'] * NS_PER_S)) if values['exit_at_end'] else 0
        self.done = False              # the last step is published: fleet_common.spin lets the process exit
        markers_rate = values['markers_rate_hz']
        self.markers_period_ns = int(NS_PER_S / markers_rate) if markers_rate > 0 else None
        self.index = {name: i for i, name in enumerate(self.names)}

        self._init_state()
        self._init_topics(values)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self._publish_path()
        self.get_logger().info(
            f'supervising {self.n} vehicles ({", ".join(self.names)}) on a {path_type} path at '
            f'{values["rate_hz"]:g} Hz, d_COLAV {values["d_colav_m"]:g} m, U_LOS {values["u_los_mps"]:g} m/s')

    def _init_state(self):
        """What the node keeps between messages: the latest state per vehicle, the update's bookkeeping."""
        self.rejections = diag.RejectionCounter(self.get_logger())
        self.stamp_guards = [val.StampGuard() for _ in self.names]
        self.obstacle_stamp_guard = val.StampGuard()
        # Latest accepted state per vehicle: stamp, hand position, ground hand velocity.
        self.stamp_ns = np.full(self.n, -1, dtype=np.int64)
        self.unheard = np.zeros(self.n, bool)    # waited for in vain, no complete state since: no more waits
        self.p_ned = np.zeros((self.n, 3))       # hand positions and velocities (ground-referenced)
        self.v_ned = np.zeros((self.n, 3))
        # The latest odometry per vehicle; hand points are computed for the whole fleet at once.
        self.eta_ned = np.zeros((self.n, 3))
        self.q_ned_body = np.tile([1.0, 0.0, 0.0, 0.0], (self.n, 1))
        self.nu_body = np.zeros((self.n, 3))
        self.omega_body = np.zeros((self.n, 3))
        # path_velocity 'relative': the latest velocity through the water per vehicle (body, as sent).
        self.relative = self.core.config.path_velocity == 'relative'
        self.water_guards = [val.StampGuard() for _ in self.names]
        self.water_stamp_ns = np.full(self.n, -1, dtype=np.int64)
        self.nu_water_body = np.zeros((self.n, 3))
        self.omega_water_body = np.zeros((self.n, 3))
        self.tracks = TrackHistory()
        self.obstacle_ids: List[str] = []      # the tracks of the last update
        self.pending_ns: Optional[int] = None
        self.pending_since = 0.0
        self.last_update_ns: Optional[int] = None
        self.last_sent_ns: Optional[int] = None
        self.held_ns: Optional[int] = None     # real time: the step whose update waits (_update_held)
        self.held_since = 0.0
        self.last_output = None
        self.mu_ned = np.zeros((self.n, 3))
        self.stale = np.zeros(self.n, bool)
        self.last_markers_ns: Optional[int] = None
        self._markers: Optional[cv.MarkerArrayBytes] = None   # built at the first markers
        self._marker_obstacles = 0
        self.updates = 0
        self.diag_cadence = diag.Cadence()
        self.state_waits_expired = 0   # waits that expired: updates made without every vehicle's state
        self.mu_encoders = [cv.VectorPairEncoder(cv.WORLD_FRAME) for _ in self.names]
        self.body_frames = {name: cv.body_frame(name) for name in self.names}

    def _init_topics(self, values):
        """Publishers, subscriptions (per vehicle namespace, in a loop), the wall timer, the source watch."""
        self.mu_pubs = [self.create_publisher(AccelStamped, f'/{name}/hand_accel_cmd', COMMAND_PUB_QOS)
                        for name in self.names]
        for name in self.names:
            # Odometry in and mu out travel serialized (raw): see fleet_common.cdr.
            self.create_subscription(Odometry, f'/{name}/odom',
                                     lambda data, vehicle=name: self._on_odom(vehicle, data), STATE_QOS, raw=True)
        if self.relative:
            for name in self.names:
                self.create_subscription(TwistStamped, f'/{name}/water_velocity',
                                         lambda data, vehicle=name: self._on_water(vehicle, data), STATE_QOS,
                                         raw=True)
        self.create_subscription(ObstacleTrackArray, '/obstacles', self._on_obstacles, LATCHED_QOS)
        self.status_pub = self.create_publisher(FleetStatus, '/fleet/status', STATUS_PUB_QOS)
        self.path_pub = self.create_publisher(Path, '/fleet/path', LATCHED_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, '/fleet/markers', PUBLISHER_DEPTH)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # Wall-clock waits must fire even while sim time stands still (lockstep).
        self.create_timer(0.02, self._on_wall_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.delay_timer = None        # real time: fires realtime_update_delay_s after a step is in
        if self.realtime and self.update_delay_s > 0:
            self._update_delay_timer()
        state_sources = values['expected_publishers.state']
        self.sources = src.SourceWatch({
            **{f'/{name}/odom': src.for_vehicle(state_sources, name) for name in self.names},
            **{f'/{name}/water_velocity': src.for_vehicle(state_sources, name)
               for name in self.names if self.relative},
            '/obstacles': src.for_vehicle(state_sources, '')})
        src.watch_publishers(self, self.sources, values['source_check_period_s'], self._on_unexpected_publishers)

    # ---------------------------------------------------------------- parameters
    def _parameter_values(self) -> Dict[str, object]:
        names = [spec.name for spec in SUPERVISOR_PARAMETERS] + [spec.name for spec in self.path_specs]
        return {name: self.get_parameter(name).value for name in dict.fromkeys(names)}

    def _on_set_parameters(self, params):
        """Gains and mission values can be tuned live; the new set is validated as a whole (and applied by
        _after_set_parameters once accepted). The read-only ones (spec.read_only) ROS refuses itself."""
        specs = {spec.name: spec for spec in SUPERVISOR_PARAMETERS + self.path_specs}
        values = self._parameter_values()
        for param in params:
            if param.name in specs:
                try:
                    validate_parameter(specs[param.name], param.value)
                except ValueError as err:
                    return SetParametersResult(successful=False, reason=str(err))
            values[param.name] = param.value
        try:
            mission_config_from_parameters(values)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params):
        values = self._parameter_values()
        if not any(param.name in values for param in params):
            return                     # e.g. use_sim_time alone: nothing of the mission changed
        _, config = mission_config_from_parameters(values)
        if self.core.initialized:
            # Keep xi and p_v: a retune must not restart the mission.
            xi, p_v = self.core.xi, self.core.p_v_ned.copy()
            self.core = NsbSupervisor(config)
            self.core.initialize(self.p_ned, ~self.stale, xi0=xi)
            self.core.p_v_ned = p_v
        else:
            self.core = NsbSupervisor(config)
        self.h = values['hand_length_m']
        self.period_ns = int(round(NS_PER_S / values['rate_hz']))
        self.state_timeout_ns = int(values['state_timeout_s'] * NS_PER_S)
        self.lockstep_wait_s = values['lockstep_wait_s']
        if values['realtime_update_delay_s'] != self.update_delay_s:
            self.update_delay_s = values['realtime_update_delay_s']
            if self.realtime and self.update_delay_s > 0:
                self._update_delay_timer()

    # ---------------------------------------------------------------- inputs
    def _stamp_status(self, guard: val.StampGuard, topic: str, t_ns: int):
        """The guard's verdict on a stamp: 'ok' or 'reset', or None once a stamp going back is rejected."""
        status, reason = guard.check(t_ns)
        if status == 'reject':
            self.rejections.reject(topic, reason)
            return None
        return status, reason

    def _on_odom(self, vehicle: str, data: bytes):
        i = self.index[vehicle]
        topic = f'/{vehicle}/odom'
        check = partial(val.odometry_problem, self.body_frames[vehicle])
        fields = self.rejections.checked(topic, cv.odometry_from_cdr, data, check)
        stamp = fields and self._stamp_status(self.stamp_guards[i], topic, fields[0])
        if not stamp:
            return
        t_ns, _, _, eta, q, nu, omega = fields
        if stamp[0] == 'reset':
            self._reset_clock(vehicle, stamp[1])
        self.eta_ned[i], self.q_ned_body[i], self.nu_body[i], self.omega_body[i] = eta, q, nu, omega
        self.stamp_ns[i] = t_ns
        self._heard_from(i)
        if self.pending_ns is None or t_ns > self.pending_ns:
            self.pending_ns = t_ns
            self.pending_since = time.monotonic()
        self._maybe_update(waited=False)

    def _on_water(self, vehicle: str, data: bytes):
        """/<v>/water_velocity (path_velocity 'relative'): nu_r and omega in the body frame."""
        i = self.index[vehicle]
        topic = f'/{vehicle}/water_velocity'
        check = partial(val.water_velocity_problem, self.body_frames[vehicle])
        fields = self.rejections.checked(topic, cv.twist_from_cdr, data, check)
        if not (fields and self._stamp_status(self.water_guards[i], topic, fields[0])):
            return                      # (a reset is the odometry's to handle)
        t_ns, _, nu_r, omega = fields
        self.nu_water_body[i], self.omega_water_body[i] = nu_r, omega
        self.water_stamp_ns[i] = t_ns
        self._heard_from(i)
        self._maybe_update(waited=False)

    def _heard_from(self, i: int):
        """Vehicle i's state is complete again (odometry, and water velocity if used, of one stamp)."""
        if not self.relative or self.water_stamp_ns[i] == self.stamp_ns[i]:
            self.unheard[i] = False

    def _on_unexpected_publishers(self, topic: str, nodes):
        expected = ', '.join(sorted(self.sources.expected[topic]))
        self.get_logger().error(f'unexpected publisher {src.describe(topic, nodes)} (expected {expected})')

    def _reset_clock(self, vehicle: str, reason: str):
        """The simulator (or the fleet's clock) restarted: start the mission logic over."""
        self.get_logger().warning(f'/{vehicle}/odom {reason}; restarting the supervisor state on the new clock')
        for guard in self.stamp_guards + self.water_guards + [self.obstacle_stamp_guard]:
            guard.last_ns = None
        self.stamp_ns[:] = -1
        self.water_stamp_ns[:] = -1
        self.unheard[:] = False
        self.pending_ns = self.last_update_ns = self.last_sent_ns = self.held_ns = None
        self.last_markers_ns = None
        self.diag_cadence.restart()
        self.tracks.clear()
        self.core = NsbSupervisor(self.core.config)

    def _on_obstacles(self, msg: ObstacleTrackArray):
        ids, rows = cv.obstacles_to_array(msg)
        problem = val.first_problem(val.check_frame('header.frame_id', msg.header.frame_id, cv.WORLD_FRAME),
                                    val.check_obstacles(ids, rows))
        for k, track in enumerate(msg.obstacles):
            problem = problem or val.check_frame(f'obstacles[{k}].header.frame_id', track.header.frame_id,
                                                 cv.WORLD_FRAME)
        if problem:
            self.rejections.reject('/obstacles', problem)
            return
        t_ns = cv.stamp_to_ns(msg.header.stamp)
        status, reason = self.obstacle_stamp_guard.check(t_ns)
        if status == 'reject':   # a bad stamp would extrapolate the tracks far away: never trust it
            self.rejections.reject('/obstacles', reason)
            return
        self.tracks.add(t_ns, ids, rows)

    def _on_wall_timer(self):
        self._maybe_update(waited=True)

    def _update_delay_timer(self):
        """The one-shot timer of realtime_update_delay_s (a new value replaces the old timer)."""
        if self.delay_timer is not None:
            self.destroy_timer(self.delay_timer)
        self.delay_timer = self.create_timer(self.update_delay_s, self._on_delay_timer,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.delay_timer.cancel()

    def _on_delay_timer(self):
        self.delay_timer.cancel()
        self.held_since = -math.inf            # the wait is over, whatever the clocks' rounding
        self._maybe_update(waited=True)

    # ---------------------------------------------------------------- update
    def _update_held(self, t_ns: int) -> bool:
        """Real time: the controllers answer each state with the latest mu, so the update of a step
        that is in waits realtime_update_delay_s, and they answer first on a shared machine."""
        if self.delay_timer is None or self.update_delay_s <= 0:     # lockstep, or no delay
            return False
        now = time.monotonic()
        if self.held_ns != t_ns:
            self.held_ns, self.held_since = t_ns, now
            self.delay_timer.reset()
            return True
        return now - self.held_since < self.update_delay_s

    def _maybe_update(self, waited: bool):
        t_ns = self.pending_ns
        if t_ns is None or t_ns == self.last_sent_ns:
            return
        fresh = self.stamp_ns == t_ns
        if self.relative:
            fresh &= self.water_stamp_ns == t_ns
        never_seen = self.stamp_ns < 0
        too_old = ~never_seen & (t_ns - self.stamp_ns > self.state_timeout_ns)
        waiting_for = ~fresh & ~too_old & ~self.unheard     # includes vehicles not heard from yet
        stale = too_old | never_seen
        if np.any(waiting_for) and not (waited and time.monotonic() - self.pending_since >= self.lockstep_wait_s):
            return
        if self._update_held(t_ns):
            return
        if np.any(waiting_for):
            self.unheard |= waiting_for        # one wait per outage: not again until they are heard from
            self.state_waits_expired += 1
            self.diag_cadence.extra = True     # this update's diagnostics carry the count (and so the bag)
        self._update(t_ns, stale)

    def _water_hand_velocities(self) -> Optional[np.ndarray]:
        """x2 (17a) per vehicle for the 'relative' path task, else None (not needed)."""
        if not self.relative:
            return None
        _, x2 = hand_points_from_odometry(self.eta_ned, self.q_ned_body, self.nu_water_body,
                                          self.omega_water_body, self.h)
        return x2

    def _update(self, t_ns: int, stale: np.ndarray):
        newly_stale = stale & ~self.stale
        recovered = ~stale & self.stale
        for i in np.flatnonzero(newly_stale):
            self.get_logger().warning(f'{self.names[i]}: no odometry for more than '
                                      f'{self.state_timeout_ns / NS_PER_S:g} s; flagged stale, '
                                      'left out of formation and path following')
        for i in np.flatnonzero(recovered):
            self.get_logger().info(f'{self.names[i]}: odometry is back; rejoining the formation')
        self.stale = stale
        active = ~stale
        self.p_ned, self.v_ned = hand_points_from_odometry(self.eta_ned, self.q_ned_body, self.nu_body,
                                                           self.omega_body, self.h)
        status_due = False
        due = supervisor_update_due(t_ns, self.last_update_ns, self.period_ns)
        if (due or np.any(newly_stale) or np.any(recovered)) and np.any(active):
            dt, elapsed = supervisor_update_intervals(t_ns, self.last_update_ns, self.period_ns)
            self.obstacle_ids, obstacles = self.tracks.at(t_ns)
            output = self.core.step(self.p_ned, self.v_ned, obstacles, dt=dt, active_mask=active, elapsed_s=elapsed,
                                    v_water_ned=self._water_hand_velocities())
            mu = np.where(active[:, None], output.mu_ned, 0.0)
            if np.all(np.isfinite(mu)):
                self.mu_ned = mu
                self.last_output = output
                self.last_update_ns = t_ns
                self.updates += 1
                status_due = True
            else:  # never send NaN on: hold the last command
                self.rejections.reject('nsb core', 'non-finite mu computed; holding the last command')
        elif not np.any(active):
            self.mu_ned = np.zeros((self.n, 3))
        self.last_sent_ns = t_ns
        # mu first: the controllers (and in lockstep the simulator) wait for it; the rest after.
        for i in range(self.n):
            self.mu_pubs[i].publish(self.mu_encoders[i].encode(t_ns, self.mu_ned[i]))
        if self.markers_period_ns and (self.last_markers_ns is None or
                                       t_ns - self.last_markers_ns >= self.markers_period_ns):
            self.last_markers_ns = t_ns
            self._publish_markers(t_ns)
        if self.diag_cadence.due(t_ns):
            self._publish_diagnostics(t_ns)
        # Status last: everything else of this update is already published when it goes out.
        if status_due:
            self._publish_status(t_ns, self.last_output)
        if self.end_time_ns and t_ns >= self.end_time_ns and not self.done:
            self.done = True
            self.get_logger().info(f'end time {t_ns / NS_PER_S:g} s: last update published; exiting')

    # ---------------------------------------------------------------- output
    def _publish_status(self, t_ns: int, out):
        self.status_pub.publish(fleet_status(t_ns, self.names, self.core.config, out, self.p_ned, self.stale,
                                             self.obstacle_ids, self.rejections.total))

    def _publish_path(self):
        self.path_pub.publish(path_message(self.core.config.path))

    def _marker(self, ns: str, ident: int, kind: int, rgba, scale=(1.0, 1.0, 1.0)) -> Marker:
        m = Marker()
        m.header.frame_id = cv.WORLD_FRAME
        m.ns, m.id, m.type, m.action = ns, ident, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        m.scale.x, m.scale.y, m.scale.z = scale
        return m

    def _build_markers(self, n_obstacles: int) -> None:
        """Every marker, typed, once per set of obstacles; afterwards only their bytes are moved
        (MarkerArrayBytes): vehicles as hull parts, name, hand point and velocity, formation slot;
        obstacles and avoidance radii; COLAV pairs (one segment per pair, zero length when
        inactive; at most PAIR_SEGMENTS_PER_VEHICLE per vehicle); the path."""
        markers, self._marker_at = [], {}

        def add(key, marker):
            self._marker_at[key] = len(markers)
            markers.append(marker)

        for i, name in enumerate(self.names):
            for k, part in enumerate(HULL_PARTS):
                add((part.name, i), self._marker(f'vehicle_{part.name}', i, PART_MARKERS[part.kind],
                                                 PART_COLORS[part.material], part.size))
            label = self._marker('vehicle_name', i, Marker.TEXT_VIEW_FACING, (1.0, 1.0, 1.0, 1.0), (0, 0, 1.0))
            label.text = name
            add(('name', i), label)
            add(('hand', i), self._marker('hand_point', i, Marker.SPHERE, (1.0, 0.3, 0.0, 1.0), (0.3,) * 3))
            arrow = self._marker('hand_velocity', i, Marker.ARROW, (1.0, 0.3, 0.0, 0.8), (0.08, 0.2, 0.3))
            arrow.points = [Point(), Point()]
            add(('velocity', i), arrow)
            add(('slot', i), self._marker('formation_slot', i, Marker.SPHERE, SLOT_RGBA, (1.0,) * 3))
        for k in range(n_obstacles):
            add(('obstacle', k), self._marker('obstacles', k, Marker.CYLINDER, (0.6, 0.2, 0.2, 0.9)))
            add(('avoidance', k), self._marker('avoidance_radius', k, Marker.CYLINDER, (1.0, 0.0, 0.0, 0.25)))
        pairs_total = self.n * (self.n - 1) // 2
        self._pair_segments = min(pairs_total, PAIR_SEGMENTS_PER_VEHICLE * self.n)
        self._every_pair = self._pair_segments == pairs_total   # segment k is pair k (np.triu_indices order)
        self._pair_first = np.triu_indices(self.n, 1)[0]         # a of segment k's pair (a, b), a < b
        if self._pair_segments:
            pairs = self._marker('colav_pairs', 0, Marker.LINE_LIST, (1.0, 0.1, 0.1, 1.0), (0.15, 0, 0))
            pairs.points = [Point() for _ in range(2 * self._pair_segments)]
            add(('pairs', 0), pairs)
        path = self._marker('path', 0, Marker.LINE_STRIP, (0.3, 0.6, 1.0, 0.8), (0.1, 0, 0))
        lo, hi = self.core.config.path.xi_search_interval
        path.points = [Point(x=float(x), y=float(y), z=float(z))
                       for x, y, z in self.core.config.path.position(np.linspace(lo, hi, PATH_MARKER_POINTS))]
        add(('path', 0), path)
        self._markers = cv.MarkerArrayBytes(MarkerArray(markers=markers))
        self._marker_obstacles = n_obstacles
        # Every hull part of every vehicle, part by part: one write per publish.
        self._hull_pose_index = self._markers.index('pose', [self._marker_at[part.name, i] for part in HULL_PARTS
                                                             for i in range(self.n)])
        moved = [
            ('hull', 'color'), ('name', 'pose'), ('hand', 'pose'), ('velocity', 'points'), ('slot', 'pose'),
            ('slot', 'color')]
        # (marker key, field) -> where that field is in the bytes, for every vehicle (MarkerArrayBytes.index)
        self._marker_index = {(key, field): self._markers.index(field, [self._marker_at[key, i] for i in range(self.n)])
                              for key, field in moved}

    def _publish_markers(self, t_ns: int):
        """Move the markers to the latest states and publish their bytes."""
        _, rows = self.tracks.at(t_ns)
        if self._markers is None or self._marker_obstacles != len(rows):
            self._build_markers(len(rows))
        mb, at, index, out = self._markers, self._marker_at, self._marker_index, self.last_output
        mb.set_stamp(t_ns)
        mb.set_poses(self._hull_pose_index, *part_poses_ned(HULL_FRAMES, self.eta_ned, self.q_ned_body))
        mb.set_colors(index['hull', 'color'], np.where(self.stale[:, None], STALE_RGBA, PART_COLORS['hull']))
        mb.set_poses(index['name', 'pose'], self.eta_ned + NAME_OFFSET_NED)
        mb.set_poses(index['hand', 'pose'], self.p_ned)
        arrows = np.stack((self.p_ned, self.p_ned + VELOCITY_ARROW_S * self.v_ned), axis=1)
        mb.set_points_of(index['velocity', 'points'], arrows)
        visible = (out.active_mask if out is not None else np.zeros(self.n, bool))[:, None]
        slots = np.where(visible, out.desired_positions_ned, self.p_ned) if out is not None else self.p_ned
        mb.set_poses(index['slot', 'pose'], slots)
        mb.set_colors(index['slot', 'color'], np.where(visible, SLOT_RGBA, (0.0, 0.0, 0.0, 0.0)))
        for k, row in enumerate(rows):
            for key, radius, height in (('obstacle', row[6], OBSTACLE_HEIGHT_M), ('avoidance', row[7], 1.0)):
                mb.set_pose(at[key, k], row[:3])
                mb.set_scale(at[key, k], (2.0 * radius, 2.0 * radius, height))
        if self._pair_segments:
            mb.set_points(at['pairs', 0], self._pair_segment_ends(out).reshape(-1, 3))
        self.markers_pub.publish(mb.data)

    def _pair_segment_ends(self, out) -> np.ndarray:
        """(segments, 2, 3): an active COLAV pair's hand points, a zero-length segment otherwise."""
        pairs = np.sort(np.asarray(out.colav_pairs, int).reshape(-1, 2), axis=1) if out is not None \
            else np.zeros((0, 2), int)
        if self._every_pair:                      # segment k: the k-th pair a < b, at p_a when inactive
            ends = np.repeat(self.p_ned[self._pair_first][:, None, :], 2, axis=1)
            i, j = pairs[:, 0], pairs[:, 1]
            k = i * self.n - i * (i + 1) // 2 + (j - i - 1)
            ends[k, 1] = self.p_ned[j]
            return ends
        shown = pairs[:self._pair_segments]       # the active pairs first, the rest at the first hand point
        ends = np.broadcast_to(self.p_ned[0], (self._pair_segments, 2, 3)).copy()
        ends[:len(shown), 0], ends[:len(shown), 1] = self.p_ned[shown[:, 0]], self.p_ned[shown[:, 1]]
        return ends

    def _publish_diagnostics(self, t_ns: int):
        stale_names = [name for name, s in zip(self.names, self.stale) if s]
        rejected = self.rejections.total
        level = diag.WARN if (stale_names or rejected) else diag.OK
        parts = []
        if stale_names:
            parts.append(f'stale: {", ".join(stale_names)}')
        if rejected:
            parts.append(f'{rejected} rejected messages')
        out = self.last_output
        values = [('updates', self.updates), ('stale vehicles', ','.join(stale_names) or '-'),
                  ('lockstep state waits expired', self.state_waits_expired)]
        if out is not None:
            values += [('xi', f'{out.xi:.3f}'), ('formation error [m]', f'{out.formation_error:.3f}'),
                       ('path error [m]', f'{out.path_error:.3f}'), ('colav active', out.colav_active),
                       ('obstacle avoidance active', out.obstacle_avoidance_active)]
        statuses = [diag.make_status('nsb_supervisor', 'fleet', level, '; '.join(parts) or 'ok',
                                     values + list(self.rejections.key_values()))]
        for i, name in enumerate(self.names):
            statuses.append(diag.make_status(
                f'nsb_supervisor: {name}', name, diag.STALE if self.stale[i] else diag.OK,
                'stale odometry' if self.stale[i] else 'ok',
                [('last odometry stamp [s]', f'{self.stamp_ns[i] / NS_PER_S:.2f}')]))
        statuses.append(diag.sources_status('nsb_supervisor: sources', 'fleet', self.sources))
        self.diag_pub.publish(diag.make_array(cv.ns_to_stamp(t_ns), statuses))


def main(args=None):
    run_nodes('nsb_supervisor', lambda: [NsbSupervisorNode()], args)


if __name__ == '__main__':
    main()
