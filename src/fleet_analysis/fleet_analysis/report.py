"""Mission metrics and figures computed from a recorded rosbag2 bag (docs/DESIGN.md section 6).

ROS-free: reads any rosbag2 bag (MCAP or sqlite3) with ``rosbags``; message definitions
come from the bag itself (the recorder stores them), so no workspace is needed.

    load_mission(bag_dir) -> MissionData
    compute_metrics(data, d_colav_m=None, scenario_name=None, exit_reason=None,
                    scenario=None) -> dict
    plot_trajectories(data, path_png)             (draw_trajectories(data) -> Figure)
    plot_timeseries(data, path_png, d_colav_m=None)  (draw_timeseries(data, d_colav_m) -> Figure)
    write_report(bag_dir, out_dir, ...) -> dict   (metrics.json, trajectories.png, timeseries.png)

Each PNG gets a ``<name>.figure.json`` next to it (describe_figure: title, size, panels).
formation_error_final_m and path_error_final_m are recomputed from the odometry and the
scenario (fleet_analysis.independent_metrics); the supervisor's own figures from /fleet/status
are beside them (*_supervisor_m) and judge_agreement says whether the two agree.

Ground truth and navigation: when the bag has ``/<v>/ground_truth/odom``, every metric is taken
on it (``MissionData.vehicle``: the true odometry, and the hand points of hand_state moved by the
navigation error to where the true hand points were), and ``MissionData.estimate`` keeps what the
vehicles believed (``/<v>/odom``, hand_state as reported): the navigation errors
(``navigation_error``) and the final errors as the estimates see them (``*_final_estimate_m``)
come from it, and judge_agreement compares the supervisor with the estimates it was given. A bag
without ground truth (recorded before it existed) has only odom, which then was the truth.

Time axes: sim time in seconds from the header stamps; wall time from the bag's log
times (receive time at the recorder), or, for a bag on sim time (custom_data ``log_time:
sim``), from the recorder's ``wall_time_s`` and ``real_time_factor``. Frames: NED (x north, y east, z down).

What is read: a recording holds everything that was on the wire; only the messages the nodes
would accept, on the simulator's timeline, go into the metrics and figures (fleet_analysis.recorded:
the rule, and what it cannot tell). The others are counted per topic (``rejected_recorded``).

Command line: ``python -m fleet_analysis.report BAG_DIR [--out DIR] [--d-colav M]``.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from auv_model.kinematics import unit_quaternions
from auv_model.lauv import euler_from_quat
from fleet_common import sources
from fleet_common import validation

from . import determinism, recorded, topics

#: Time after which the "settled" extras are taken (transients of the first 30 s excluded).
SETTLE_S = 30.0
#: Markers on the trajectory plot every this many sim seconds.
MARKER_PERIOD_S = 50.0
#: Samples of two vehicles further apart than this are not aligned (a vehicle went silent).
ALIGN_MAX_GAP_S = 1.0

ODOM_TYPE = 'nav_msgs/msg/Odometry'
TRUTH_SUFFIX = 'ground_truth/odom'
HAND_TYPE = 'fleet_msgs/msg/HandState'
STATUS_TYPE = 'fleet_msgs/msg/FleetStatus'
OBSTACLES_TYPE = 'fleet_msgs/msg/ObstacleTrackArray'
PATH_TYPE = 'nav_msgs/msg/Path'
STATUS_TOPIC = '/fleet/status'
OBSTACLES_TOPIC = '/obstacles'
PATH_TOPIC = '/fleet/path'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
DIAGNOSTICS_TOPIC = '/diagnostics'


class BagError(RuntimeError):
    """The folder is not a readable rosbag2 bag."""


# ---------------------------------------------------------------------------------------
# Data
# ---------------------------------------------------------------------------------------

def _empty(*shape, dtype=float) -> np.ndarray:
    return np.zeros((0, *shape), dtype=dtype)


@dataclasses.dataclass
class VehicleData:
    """One vehicle's series; every time is sim time [s] from the header stamps."""

    name: str
    t: np.ndarray = dataclasses.field(default_factory=lambda: _empty())            # odom
    position: np.ndarray = dataclasses.field(default_factory=lambda: _empty(3))    # body origin, NED
    quaternion: np.ndarray = dataclasses.field(default_factory=lambda: _empty(4))  # x, y, z, w
    velocity: np.ndarray = dataclasses.field(default_factory=lambda: _empty(3))    # body frame u, v, w
    angular_rate: np.ndarray = dataclasses.field(default_factory=lambda: _empty(3))  # p, q, r
    hand_t: np.ndarray = dataclasses.field(default_factory=lambda: _empty())      # hand_state
    hand_position: np.ndarray = dataclasses.field(default_factory=lambda: _empty(3))
    hand_velocity_water: np.ndarray = dataclasses.field(default_factory=lambda: _empty(3))  # x2, NED
    thrust_n: np.ndarray = dataclasses.field(default_factory=lambda: _empty())
    saturated: np.ndarray = dataclasses.field(default_factory=lambda: _empty(3, dtype=bool))
    failsafe: np.ndarray = dataclasses.field(default_factory=lambda: _empty(dtype=bool))

    def euler(self) -> np.ndarray:
        """(N, 3) roll, pitch, yaw [rad] (ZYX) of the body-to-NED orientation."""
        return quaternion_to_euler(self.quaternion)

    def trajectory(self) -> Tuple[np.ndarray, np.ndarray, str]:
        """The hand trajectory if recorded, else the body origin: (t, positions, label)."""
        if len(self.hand_t):
            return self.hand_t, self.hand_position, 'hand'
        return self.t, self.position, 'body'


@dataclasses.dataclass
class StatusData:
    t: np.ndarray
    xi: np.ndarray
    path_error_m: np.ndarray
    formation_error_m: np.ndarray
    min_inter_vehicle_distance_m: np.ndarray
    barycenter: np.ndarray
    path_point: np.ndarray
    colav_active: np.ndarray
    formation_active: np.ndarray
    path_following_active: np.ndarray
    obstacle_avoidance_active: np.ndarray
    avoided_obstacle_id: List[str]
    vehicle_names: List[str]
    stale_vehicles: List[str]
    rejected_messages: Optional[int]
    stale_mask: Optional[np.ndarray] = None     # (N, len(vehicle_names)) stale at each sample

    def __len__(self) -> int:
        return len(self.t)


@dataclasses.dataclass
class ObstacleData:
    """Every estimate of one obstacle track (constant-velocity model between them)."""

    id: str
    stamp: np.ndarray          # (K,) sim time of each estimate
    position: np.ndarray       # (K, 3) a point on the axis at the stamp
    velocity: np.ndarray       # (K, 3)
    radius_m: np.ndarray       # (K,)
    avoidance_radius_m: np.ndarray

    def _index(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.stamp, t, side='right') - 1, 0, len(self.stamp) - 1)

    def position_at(self, t) -> np.ndarray:
        """Axis point at sim time(s) t from the latest estimate not after t (or the first)."""
        t = np.asarray(t, dtype=float)
        k = self._index(t)
        return self.position[k] + self.velocity[k] * (t - self.stamp[k])[..., None]

    def radius_at(self, t) -> np.ndarray:
        return self.radius_m[self._index(np.asarray(t, dtype=float))]

    @property
    def moving(self) -> bool:
        return bool(np.any(np.abs(self.velocity[:, :2]) > 1e-9))


@dataclasses.dataclass
class MissionData:
    bag_dir: Path
    vehicles: List[str]
    vehicle: Dict[str, VehicleData]
    status: Optional[StatusData]
    obstacles: Dict[str, ObstacleData]
    path: Optional[np.ndarray]                   # (P, 3) desired path from /fleet/path
    message_counts: Dict[str, int]
    topic_types: Dict[str, str]
    log_span_ns: Optional[Tuple[int, int]]       # first, last log time of any message
    state_log_span_ns: Optional[Tuple[int, int]]  # of the stamped state messages
    sim_span_s: Optional[Tuple[float, float]]    # first, last header stamp of state messages
    custom_data: Dict[str, str]
    storage: Optional[str]
    notes: List[str] = dataclasses.field(default_factory=list)
    # What the vehicles' navigation believed (/<v>/odom, hand_state as reported) when ``vehicle`` is
    # the ground truth (/<v>/ground_truth/odom); None for a bag without ground truth.
    estimate: Optional[Dict[str, VehicleData]] = None
    # The last key-values of each /diagnostics status, by (status name, hardware id).
    diagnostic_values: Dict[Tuple[str, str], Dict[str, str]] = dataclasses.field(default_factory=dict)
    # Recorded messages left out (fleet_analysis.recorded), per topic, and the last reason of each.
    rejected_recorded: Dict[str, int] = dataclasses.field(default_factory=dict)
    rejection_reasons: Dict[str, str] = dataclasses.field(default_factory=dict)


def quaternion_to_euler(q: np.ndarray) -> np.ndarray:
    """ROS order (x, y, z, w) -> roll, pitch, yaw [rad], ZYX convention."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    if not len(q):
        return _empty(3)
    return np.stack(euler_from_quat(unit_quaternions(q[:, [3, 0, 1, 2]])), axis=1)   # the model's (w, x, y, z)


# ---------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------

def _sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _xyz(v) -> Tuple[float, float, float]:
    return (v.x, v.y, v.z)


def _vehicle_of(topic: str, suffix: str) -> Optional[str]:
    """The vehicle of '/<vehicle>/<suffix>' (the suffix may have a '/'), else None."""
    vehicle, _, rest = topic.strip('/').partition('/')
    return vehicle if vehicle and rest == suffix else None


def _sorted_by_time(t: List[float], *columns):
    order = np.argsort(np.asarray(t, dtype=float), kind='stable')
    return [np.asarray(t, dtype=float)[order]] + [np.asarray(c)[order] for c in columns]


def load_mission(bag_dir) -> MissionData:
    """Read a mission's bag into numpy arrays. Raises BagError if it cannot be read."""
    bag_dir = Path(bag_dir)
    reader = _open_reader(bag_dir)
    rejections = recorded.Rejections()
    try:
        storage, custom = _bag_info(bag_dir)
        raw = _read_messages(reader, recorded.Timeline(custom), rejections)
    finally:
        reader.close()
    status_msgs, obstacle_msgs = _on_timeline(raw, custom, rejections)
    kept_log = [raw.state_log_ns[id(m)] for m in itertools.chain(status_msgs, *raw.odom.values(),
                                                                 *raw.hand.values())]
    vehicle = _vehicle_data(raw.odom, raw.hand)
    estimate, truth_notes = None, []
    if raw.truth:
        estimate = vehicle
        vehicle = _vehicle_data(raw.truth, {})
        truth_notes = true_hand_points(vehicle, estimate, custom)
    status = _status_data(status_msgs) if status_msgs else None
    names: List[str] = list(status.vehicle_names) if status is not None else []
    names += sorted(n for n in vehicle if n not in names)
    for name in names:
        vehicle.setdefault(name, VehicleData(name))
    path = None
    if raw.path is not None and len(raw.path.poses):
        path = np.array([_xyz(p.pose.position) for p in raw.path.poses], dtype=float)
    return MissionData(
        bag_dir=bag_dir, vehicles=names, vehicle=vehicle, status=status, obstacles=_obstacle_data(obstacle_msgs),
        path=path, message_counts=raw.counts, topic_types=raw.types,
        log_span_ns=None if raw.log_lo is None else (int(raw.log_lo), int(raw.log_hi)),
        state_log_span_ns=(int(min(kept_log)), int(max(kept_log))) if kept_log else None,
        sim_span_s=_sim_span(vehicle, status), custom_data={str(k): str(v) for k, v in custom.items()},
        storage=storage, notes=rejections.notes() + truth_notes, estimate=estimate,
        diagnostic_values=raw.diagnostic_values,
        rejected_recorded=dict(rejections.counts), rejection_reasons=dict(rejections.reasons))


def _open_reader(bag_dir: Path):
    from .bag_reader import BagReader
    if not (bag_dir / 'metadata.yaml').is_file():
        raise BagError(f'{bag_dir} is not a rosbag2 bag (no metadata.yaml); if the recorder '
                       'was killed, try `ros2 bag reindex` or `mcap recover` first')
    try:
        reader = BagReader(bag_dir)
        reader.open()
    except Exception as err:
        raise BagError(f'cannot open {bag_dir}: {err}') from err
    return reader


@dataclasses.dataclass
class _RawMission:
    """The accepted messages of a bag, by kind, before they become arrays."""
    odom: Dict[str, list] = dataclasses.field(default_factory=dict)
    truth: Dict[str, list] = dataclasses.field(default_factory=dict)     # ground_truth/odom
    hand: Dict[str, list] = dataclasses.field(default_factory=dict)
    status: list = dataclasses.field(default_factory=list)
    obstacles: list = dataclasses.field(default_factory=list)
    path: object = None
    diagnostic_values: Dict[Tuple[str, str], Dict[str, str]] = dataclasses.field(default_factory=dict)
    counts: Dict[str, int] = dataclasses.field(default_factory=dict)
    types: Dict[str, str] = dataclasses.field(default_factory=dict)
    log_lo: Optional[int] = None
    log_hi: Optional[int] = None
    state_log_ns: Dict[int, int] = dataclasses.field(default_factory=dict)   # id(state message) -> log time

    def add(self, what: str, vehicle: Optional[str], msg, log_ns: int) -> None:
        if what in ('odom', 'hand', 'status'):
            self.state_log_ns[id(msg)] = log_ns
        if what == 'odom':
            self.odom.setdefault(vehicle, []).append(msg)
        elif what == 'truth':
            self.truth.setdefault(vehicle, []).append(msg)
        elif what == 'hand':
            self.hand.setdefault(vehicle, []).append(msg)
        elif what == 'status':
            self.status.append(msg)
        elif what == 'obstacles':
            self.obstacles.append(msg)
        elif what == 'path':
            self.path = msg
        elif what == 'diagnostics':
            for status in msg.status:
                self.diagnostic_values[(status.name, status.hardware_id)] = {kv.key: kv.value for kv in status.values}


def _message_kind(topic: str, msgtype: str) -> Optional[Tuple[str, Optional[str]]]:
    """(kind, vehicle) of a topic the report reads, None for the others."""
    if msgtype == ODOM_TYPE and _vehicle_of(topic, 'odom'):
        return 'odom', _vehicle_of(topic, 'odom')
    if msgtype == ODOM_TYPE and _vehicle_of(topic, TRUTH_SUFFIX):
        return 'truth', _vehicle_of(topic, TRUTH_SUFFIX)
    if msgtype == HAND_TYPE and _vehicle_of(topic, 'hand_state'):
        return 'hand', _vehicle_of(topic, 'hand_state')
    fleet = {(STATUS_TOPIC, STATUS_TYPE): 'status', (OBSTACLES_TOPIC, OBSTACLES_TYPE): 'obstacles',
             (PATH_TOPIC, PATH_TYPE): 'path', (DIAGNOSTICS_TOPIC, DIAGNOSTICS_TYPE): 'diagnostics'}
    kind = fleet.get((topic, msgtype))
    return (kind, None) if kind else None


def _read_messages(reader, timeline: recorded.Timeline, rejections: recorded.Rejections) -> _RawMission:
    """Every message counted; those the report reads checked (recorded) and collected."""
    raw = _RawMission()
    wanted = {}
    for conn in reader.connections:
        raw.types[conn.topic] = conn.msgtype
        raw.counts.setdefault(conn.topic, 0)
        kind = _message_kind(conn.topic, conn.msgtype)
        if kind is not None:
            wanted[conn.id] = kind
    last_odometry: Dict[str, tuple] = {}
    for conn, log_ns, data in reader.messages():
        raw.counts[conn.topic] = raw.counts.get(conn.topic, 0) + 1
        raw.log_lo = log_ns if raw.log_lo is None else min(raw.log_lo, log_ns)
        raw.log_hi = log_ns if raw.log_hi is None else max(raw.log_hi, log_ns)
        kind = wanted.get(conn.id)
        if kind is None:
            continue
        msg = _accepted(reader, conn, data, kind[0], kind[1], timeline, rejections, last_odometry)
        if msg is not None:
            raw.add(kind[0], kind[1], msg, log_ns)
    return raw


def _vehicle_data(odom: Dict[str, list], hand: Dict[str, list]) -> Dict[str, VehicleData]:
    vehicle: Dict[str, VehicleData] = {}
    for name in set(odom) | set(hand):
        v = VehicleData(name)
        if odom.get(name):
            msgs = odom[name]
            (v.t, v.position, v.quaternion, v.velocity, v.angular_rate) = _sorted_by_time(
                [_sec(m.header.stamp) for m in msgs],
                [_xyz(m.pose.pose.position) for m in msgs],
                [(m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                  m.pose.pose.orientation.z, m.pose.pose.orientation.w) for m in msgs],
                [_xyz(m.twist.twist.linear) for m in msgs],
                [_xyz(m.twist.twist.angular) for m in msgs])
        if hand.get(name):
            msgs = hand[name]
            (v.hand_t, v.hand_position, v.hand_velocity_water, v.thrust_n, v.saturated,
             v.failsafe) = _sorted_by_time(
                [_sec(m.header.stamp) for m in msgs],
                [_xyz(m.position_ned) for m in msgs],
                [_xyz(m.velocity_water_ned) for m in msgs],
                [m.thrust_n for m in msgs],
                [[bool(b) for b in m.saturated] for m in msgs],
                [bool(m.failsafe) for m in msgs])
            v.saturated = v.saturated.astype(bool).reshape(-1, 3)
            v.failsafe = v.failsafe.astype(bool)
        vehicle[name] = v
    return vehicle


def _obstacle_data(obstacle_msgs: list) -> Dict[str, ObstacleData]:
    rows: Dict[str, list] = {}
    for msg in obstacle_msgs:
        for track in msg.obstacles:
            rows.setdefault(track.id, []).append(track)
    obstacles = {}
    for oid, tracks in rows.items():
        stamp, pos, vel, rad, arad = _sorted_by_time(
            [_sec(t.header.stamp) for t in tracks], [_xyz(t.position_ned) for t in tracks],
            [_xyz(t.velocity_ned) for t in tracks], [t.radius_m for t in tracks],
            [t.avoidance_radius_m for t in tracks])
        obstacles[oid] = ObstacleData(oid, stamp, pos.reshape(-1, 3), vel.reshape(-1, 3), rad, arad)
    return obstacles


def _sim_span(vehicle: Dict[str, VehicleData], status: Optional[StatusData]):
    """(first, last) sim time [s] of the state streams, None without any."""
    stamps = [a for v in vehicle.values() for a in (v.t, v.hand_t) if len(a)]
    if status is not None:
        stamps.append(status.t)
    if not stamps:
        return None
    return float(min(a[0] for a in stamps)), float(max(a[-1] for a in stamps))


#: The nodes' checks of each kind of recorded message (fleet_analysis.recorded).
_CHECKS = {'odom': recorded.odometry_problem, 'truth': recorded.odometry_problem,
           'hand': lambda msg, _: recorded.hand_state_problem(msg),
           'status': lambda msg, _: recorded.status_problem(msg),
           'obstacles': lambda msg, _: recorded.obstacles_problem(msg)}


def _deserialized(reader, conn, raw: bytes, what: str, vehicle: Optional[str], last_odometry: dict):
    """The message of ``raw``. A vehicle's odometry and ground truth are the same bytes under ideal
    navigation (the simulator sends one buffer on both): the second is not deserialized again."""
    if what not in ('odom', 'truth'):
        return reader.deserialize(raw, conn.msgtype)
    last = last_odometry.get(vehicle)
    if last is not None and last[0] == raw:
        return last[1]
    msg = reader.deserialize(raw, conn.msgtype)
    last_odometry[vehicle] = (raw, msg)
    return msg


def _accepted(reader, conn, raw, what: str, vehicle: Optional[str], timeline: recorded.Timeline,
              rejections: recorded.Rejections, last_odometry: dict):
    """The deserialized message if the nodes would accept it, on the simulator's timeline; else None
    (counted in ``rejections``)."""
    try:
        msg = _deserialized(reader, conn, raw, what, vehicle, last_odometry)
    except Exception as err:  # noqa: BLE001 - bytes that are not a message of the type
        rejections.add(conn.topic, f'not a well-formed {conn.msgtype}: {type(err).__name__}')
        return None
    check = _CHECKS.get(what)
    problem = check(msg, vehicle) if check else None
    if problem is None and check:
        problem = timeline.problem(recorded.stamp_ns(msg.header))
    if problem:
        rejections.add(conn.topic, problem)
        return None
    return msg


def _on_timeline(raw: _RawMission, custom: Dict[str, str], rejections: recorded.Rejections):
    """One track per vehicle (in place) and one status and obstacle list per step."""
    hand_speed = recorded.hand_speed_bound_mps(custom)
    for suffix, series in (('odom', raw.odom), (TRUTH_SUFFIX, raw.truth)):
        for name in series:
            series[name] = recorded.keep_on_track(f'/{name}/{suffix}', series[name],
                                                  lambda m: _xyz(m.pose.pose.position), validation.MAX_SPEED_MPS,
                                                  rejections)
    for name in raw.hand:
        raw.hand[name] = recorded.keep_on_track(f'/{name}/hand_state', raw.hand[name],
                                                lambda m: _xyz(m.position_ned), hand_speed, rejections)
    return (recorded.first_per_stamp(STATUS_TOPIC, raw.status, rejections),
            recorded.first_per_stamp(OBSTACLES_TOPIC, raw.obstacles, rejections))


def _odometry_hand_points(v: VehicleData, t: np.ndarray, h: float) -> Tuple[np.ndarray, np.ndarray]:
    """Hand points (16) of a vehicle's odometry at the stamps t: (points, valid)."""
    from auv_model.lauv import rotation_matrices
    pose, valid = align(t, v.t, np.column_stack((v.position, v.quaternion)))
    pose[~valid] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    rotation = rotation_matrices(unit_quaternions(pose[:, [6, 3, 4, 5]]))
    return pose[:, :3] + h * rotation[:, :, 0], valid


def true_hand_points(truth: Dict[str, VehicleData], estimate: Dict[str, VehicleData],
                     custom: Dict[str, str]) -> List[str]:
    """Each vehicle's hand_state as the truth saw it (into ``truth``): the reported hand point (the
    controller's, from the estimate) plus x1(ground truth) - x1(odom) at its stamp (exactly 0 with ideal
    navigation; 0 where either odometry is unknown at the stamp). Notes on what could not be done."""
    try:
        h = float(custom['hand_length_m'])
    except (KeyError, ValueError):
        h = 0.0
    notes = [] if 'hand_length_m' in custom else [
        'no hand_length_m in the bag: the true hand points are moved by the body origin\'s navigation error only']
    for name, seen in estimate.items():
        v = truth.setdefault(name, VehicleData(name))
        for field in ('hand_t', 'hand_position', 'hand_velocity_water', 'thrust_n', 'saturated', 'failsafe'):
            setattr(v, field, getattr(seen, field))
        if not len(seen.hand_t):
            continue
        true_x1, known = _odometry_hand_points(v, seen.hand_t, h)
        seen_x1, seen_known = _odometry_hand_points(seen, seen.hand_t, h)
        error = np.where((known & seen_known)[:, None], true_x1 - seen_x1, 0.0)
        v.hand_position = seen.hand_position + error
    return notes


def trust_metrics(data: MissionData) -> dict:
    """``rejected_recorded`` ({topic: recorded messages left out}) and ``unexpected_publishers``
    ({topic: foreign nodes the nodes saw publishing on it}, from /diagnostics)."""
    return {'rejected_recorded': dict(sorted(data.rejected_recorded.items())),
            'unexpected_publishers': sources.unexpected_in(data.diagnostic_values)}


def _bag_info(bag_dir: Path) -> Tuple[Optional[str], Dict[str, str]]:
    """Storage identifier and custom_data of metadata.yaml."""
    from ruamel.yaml import YAML
    try:
        info = YAML(typ='safe').load((bag_dir / 'metadata.yaml').read_text())
        info = info['rosbag2_bagfile_information']
        return str(info.get('storage_identifier')), dict(info.get('custom_data') or {})
    except Exception:
        return None, {}


def _status_data(msgs) -> StatusData:
    msgs = sorted(msgs, key=lambda m: _sec(m.header.stamp))
    names: List[str] = []
    for m in reversed(msgs):
        if len(m.vehicle_names):
            names = [str(n) for n in m.vehicle_names]
            break
    stale = sorted({str(n) for m in msgs for n in m.stale_vehicles})

    def arr(fn, dtype=float):
        return np.array([fn(m) for m in msgs], dtype=dtype)

    return StatusData(
        t=arr(lambda m: _sec(m.header.stamp)), xi=arr(lambda m: m.xi),
        path_error_m=arr(lambda m: m.path_error_m),
        formation_error_m=arr(lambda m: m.formation_error_m),
        min_inter_vehicle_distance_m=arr(lambda m: m.min_inter_vehicle_distance_m),
        barycenter=arr(lambda m: _xyz(m.barycenter_ned)).reshape(-1, 3),
        path_point=arr(lambda m: _xyz(m.path_point_ned)).reshape(-1, 3),
        colav_active=arr(lambda m: m.colav_active, bool),
        formation_active=arr(lambda m: m.formation_active, bool),
        path_following_active=arr(lambda m: m.path_following_active, bool),
        obstacle_avoidance_active=arr(lambda m: m.obstacle_avoidance_active, bool),
        avoided_obstacle_id=[str(m.avoided_obstacle_id) for m in msgs],
        vehicle_names=names, stale_vehicles=stale,
        rejected_messages=int(msgs[-1].rejected_messages),
        stale_mask=np.array([[n in set(m.stale_vehicles) for n in names] for m in msgs],
                            dtype=bool).reshape(len(msgs), len(names)))


# ---------------------------------------------------------------------------------------
# Series helpers
# ---------------------------------------------------------------------------------------

def hold_durations(t: np.ndarray) -> np.ndarray:
    """How long each sample holds (zero-order hold until the next sample).

    The last sample holds 0 s; a gap longer than 5 nominal periods (a silent publisher)
    only counts one nominal period.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t))
    dt = np.diff(t)
    positive = dt[dt > 0]
    nominal = float(np.median(positive)) if len(positive) else 0.0
    dt = np.where(dt > 5 * nominal + 1e-9, nominal, dt)
    return np.append(np.maximum(dt, 0.0), 0.0)


def active_seconds(t: np.ndarray, flags: np.ndarray, hold: Optional[np.ndarray] = None) -> float:
    """Seconds ``flags`` holds; ``hold``: ``hold_durations(t)`` if the caller has it already."""
    hold = hold_durations(t) if hold is None else hold
    return float(np.sum(hold[np.asarray(flags, dtype=bool)]))


def active_intervals(t: np.ndarray, flags: np.ndarray) -> List[List[float]]:
    """[[t_start, t_end], ...] of the runs where ``flags`` holds (same hold rule)."""
    t = np.asarray(t, dtype=float)
    flags = np.asarray(flags, dtype=bool)
    hold = hold_durations(t)
    intervals: List[List[float]] = []
    for k in np.flatnonzero(flags):
        start, end = float(t[k]), float(t[k] + hold[k])
        if intervals and start <= intervals[-1][1] + 1e-9:
            intervals[-1][1] = max(intervals[-1][1], end)
        else:
            intervals.append([start, end])
    return intervals


def align(t_ref: np.ndarray, t: np.ndarray, values: np.ndarray,
          max_gap_s: float = ALIGN_MAX_GAP_S) -> Tuple[np.ndarray, np.ndarray]:
    """``values`` (sampled at ``t``) at the times ``t_ref``: (values, valid mask).

    Equal stamps give the sample itself; otherwise linear interpolation between two
    samples at most ``max_gap_s`` apart; nothing outside ``t``'s range.
    """
    t_ref = np.asarray(t_ref, dtype=float)
    values = np.asarray(values, dtype=float).reshape(len(t), -1)
    out = np.full((len(t_ref), values.shape[1]), np.nan)
    if not len(t) or not len(t_ref):
        return out, np.zeros(len(t_ref), dtype=bool)
    hi = np.clip(np.searchsorted(t, t_ref, side='left'), 0, len(t) - 1)
    lo = np.clip(hi - 1, 0, len(t) - 1)
    exact = np.isclose(t[hi], t_ref, rtol=0, atol=1e-6)
    bracket = (t_ref >= t[0]) & (t_ref <= t[-1]) & ((t[hi] - t[lo]) <= max_gap_s)
    valid = exact | bracket
    for c in range(values.shape[1]):
        out[:, c] = np.interp(t_ref, t, values[:, c])
    out[~valid] = np.nan
    return out, valid


def _positions(data: MissionData, use_hand: bool) -> List[Tuple[str, np.ndarray, np.ndarray]]:
    """(name, t, position) of each vehicle with samples: hand points (16a) or body origins."""
    tracks = []
    for name in data.vehicles:
        v = data.vehicle[name]
        t, p = (v.hand_t, v.hand_position) if use_hand else (v.t, v.position)
        if len(t):
            tracks.append((name, t, p))
    return tracks


def pair_distances(data: MissionData, use_hand: bool = True
                   ) -> Dict[Tuple[str, str], Tuple[np.ndarray, np.ndarray]]:
    """Distance series of every vehicle pair: {(a, b): (t, d)}, b aligned on a's stamps (``align``).

    Each vehicle is aligned once per distinct set of reference stamps (one set when the
    simulator stamps every vehicle alike), and each vehicle's distances to all later ones
    come from one array operation: 200 vehicles are 19 900 pairs."""
    tracks = _positions(data, use_hand)
    aligned: Dict[Tuple[bytes, int], Tuple[np.ndarray, np.ndarray]] = {}
    result = {}
    for i, (a, ta, pa) in enumerate(tracks[:-1]):
        key = np.asarray(ta, dtype=float).tobytes()
        for j in range(i + 1, len(tracks)):
            if (key, j) not in aligned:
                aligned[(key, j)] = align(ta, tracks[j][1], tracks[j][2])
        later = [aligned[(key, j)] for j in range(i + 1, len(tracks))]
        diff = np.asarray(pa, dtype=float)[:, None, :] - np.stack([at for at, _ in later], axis=1)
        d = np.linalg.norm(diff, axis=2)
        for m, (_, valid) in enumerate(later):
            if valid.all():
                result[(a, tracks[i + 1 + m][0])] = (ta, d[:, m])
            elif valid.any():
                result[(a, tracks[i + 1 + m][0])] = (ta[valid], d[valid, m])
    return result


def closest_pair_series(data: MissionData, use_hand: bool = True, chunk: int = 32
                        ) -> Tuple[np.ndarray, np.ndarray]:
    """(t, d): the smallest distance between two vehicles at each stamp of any vehicle (every
    vehicle aligned to it, as pair_distances aligns a pair), for fleets too large to draw each pair;
    stamps with fewer than two vehicles are left out. Stamps are taken ``chunk`` at a time."""
    series = [(t, p) for _, t, p in _positions(data, use_hand)]
    if len(series) < 2:
        return np.zeros(0), np.zeros(0)
    t_ref = np.unique(np.concatenate([t for t, _ in series]))
    points = np.full((len(t_ref), len(series), 3), np.nan)
    for k, (t, p) in enumerate(series):
        at, valid = align(t_ref, t, p)
        points[valid, k] = at[valid]
    ii, jj = np.triu_indices(len(series), 1)
    closest = np.full(len(t_ref), np.nan)
    for start in range(0, len(t_ref), chunk):
        block = points[start:start + chunk]
        diff = block[:, ii] - block[:, jj]
        d = np.sqrt(np.einsum('tpk,tpk->tp', diff, diff))
        known = np.isfinite(d)
        low = np.min(np.where(known, d, np.inf), axis=1)
        closest[start:start + chunk] = np.where(known.any(axis=1), low, np.nan)
    keep = np.isfinite(closest)
    return t_ref[keep], closest[keep]


def obstacle_clearances(data: MissionData, use_hand: bool
                        ) -> Dict[Tuple[str, str], Tuple[np.ndarray, np.ndarray]]:
    """{(vehicle, obstacle): (t, clearance)}: horizontal distance to the axis minus the radius."""
    result = {}
    for name, t, p in _positions(data, use_hand):
        for oid, obstacle in data.obstacles.items():
            centre = obstacle.position_at(t)
            horizontal = np.hypot(p[:, 0] - centre[:, 0], p[:, 1] - centre[:, 1])
            result[(name, oid)] = (t, horizontal - obstacle.radius_at(t))
    return result


# ---------------------------------------------------------------------------------------
# Metrics
# ---------------------------------------------------------------------------------------

def _num(x) -> Optional[float]:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _max_abs(a: np.ndarray) -> Optional[float]:
    a = np.asarray(a, dtype=float)
    return _num(np.max(np.abs(a))) if a.size else None


def json_safe(obj):
    """Plain JSON types only; NaN and infinities become None."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _num(obj)
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def _per_vehicle_seconds(data: MissionData, column) -> dict:
    per = {}
    for name in data.vehicles:
        v = data.vehicle[name]
        if len(v.hand_t):
            per[name] = active_seconds(v.hand_t, column(v))
    return {'per_vehicle': per, 'total': sum(per.values()) if per else None,
            'max': max(per.values()) if per else None}


def _min_over(series: dict):
    """(min value, key, time) over {key: (t, values)}."""
    best = (None, None, None)
    for key, (t, values) in series.items():
        if not len(values):
            continue
        k = int(np.argmin(values))
        if best[0] is None or values[k] < best[0]:
            best = (float(values[k]), key, float(t[k]))
    return best


def _int_or_none(text: Optional[str]) -> Optional[int]:
    try:
        return int(text)
    except (TypeError, ValueError):
        return None


def determinism_metrics(data: MissionData) -> dict:
    """``deterministic`` and why not, from the nodes' fallback counts, the recorder's end and the
    stepped streams' message counts (fleet_analysis.determinism)."""
    custom = data.custom_data
    end_complete = {'true': True, 'false': False}.get(custom.get('end_complete', ''))
    gaps = {}
    try:
        steps = int(round(float(custom['end_time_s']) * float(custom['state_rate_hz']))) + 1
    except (KeyError, ValueError):
        steps = None
    if steps is not None:
        recorded = set(_profile_topics(data))
        stepped = [f'/{v}/{suffix}' for v in data.vehicles for suffix in topics.STEPPED_SUFFIXES
                   if f'/{v}/{suffix}' in recorded]
        gaps = determinism.missing_steps(data.message_counts, stepped, steps)
    return determinism.verdict(custom.get('time_mode'), end_complete, custom.get('end_missing', '').split(),
                               determinism.fallback_counts(data.diagnostic_values), gaps,
                               lost=_int_or_none(custom.get('messages_lost')) or 0)


def _wall_clock(data: MissionData, key: str, from_log_times: Optional[float]) -> Optional[float]:
    """A wall-clock figure of the recording: from the recorder's metadata when the bag is on sim
    time (its log times are then no wall clock: None if the metadata lacks it, e.g. a recovered
    bag), else ``from_log_times``."""
    if data.custom_data.get('log_time') != 'sim':
        return from_log_times
    try:
        return float(data.custom_data[key])
    except (KeyError, ValueError):
        return None


def compute_metrics(data: MissionData, d_colav_m: Optional[float] = None,
                    scenario_name: Optional[str] = None,
                    exit_reason: Optional[str] = None,
                    scenario: Optional[dict] = None) -> dict:
    """docs/DESIGN.md section 6.1 metrics; what the bag cannot tell is None.

    ``scenario``: the mission's scenario mapping; with it the formation and path errors are
    recomputed from the odometry (fleet_analysis.independent_metrics), else they are None, and
    the ``theorem4`` block (fleet_analysis.theorem4_report) has its margins, else a reason."""
    if d_colav_m is None and 'd_colav_m' in data.custom_data:
        try:
            d_colav_m = float(data.custom_data['d_colav_m'])
        except ValueError:
            pass
    m: dict = {
        'scenario': scenario_name or data.custom_data.get('scenario'),
        'exit_reason': exit_reason,
        'bag': str(data.bag_dir),
        'storage': data.storage,
        'vehicles': list(data.vehicles),
        'd_colav_m': d_colav_m,
    }
    notes = list(data.notes)
    for family in (_time_metrics, _status_metrics, _distance_metrics, _obstacle_metrics,
                   _attitude_metrics, _actuator_metrics, _navigation_metrics, _bag_metrics):
        family(data, m, notes)
    from .independent_metrics import judge_metrics
    judged, judge_notes = judge_metrics(data, scenario, SETTLE_S, estimate=data.estimate)
    m.update(judged)
    notes += judge_notes
    from .theorem4_report import theorem4_metrics
    m['theorem4'] = theorem4_metrics(data, scenario, _scenario_dirs(data))
    m['notes'] = notes
    return json_safe(m)


def _scenario_dirs(data: MissionData) -> List[Path]:
    """Where a run's scenario copy may name its vehicle files relative to: the run folder."""
    return [Path(data.bag_dir).resolve().parent]


def _settle_time(data: MissionData) -> Optional[float]:
    return data.sim_span_s[0] + SETTLE_S if data.sim_span_s else None


def _time_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    sim_span = data.sim_span_s
    m['sim_time_s'] = sim_span[1] - sim_span[0] if sim_span else None
    m['sim_time_start_s'] = sim_span[0] if sim_span else None
    m['sim_time_end_s'] = sim_span[1] if sim_span else None
    m['wall_time_s'] = _wall_clock(data, 'wall_time_s', (data.log_span_ns[1] - data.log_span_ns[0]) * 1e-9
                                   if data.log_span_ns else None)
    # Real-time factor over the stamped state messages (sim span / wall span of the same
    # messages), so latched messages received before the simulation starts do not count.
    rtf = None
    if sim_span and data.state_log_span_ns:
        wall = (data.state_log_span_ns[1] - data.state_log_span_ns[0]) * 1e-9
        rtf = (sim_span[1] - sim_span[0]) / wall if wall > 0 else None
    m['real_time_factor'] = _wall_clock(data, 'real_time_factor', rtf)


_STATUS_KEYS = ('formation_error_max_m', 'path_error_max_m', 'formation_error_max_after_30s_m',
                'path_error_max_after_30s_m', 'xi_final', 'min_inter_vehicle_distance_status_m',
                'colav_active_s', 'obstacle_avoidance_active_s', 'formation_active_s',
                'path_following_active_s', 'colav_intervals', 'obstacle_avoidance_intervals',
                'formation_intervals', 'path_following_intervals', 'avoided_obstacles',
                'stale_vehicles', 'rejected_messages')


def _status_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """What the supervisor said in /fleet/status: its own errors, tasks, health."""
    st = data.status
    if st is None or not len(st):
        notes.append('no /fleet/status messages: the supervisor\'s errors and task metrics unavailable')
        m.update({key: None for key in _STATUS_KEYS})
        return
    m['formation_error_max_m'] = _num(np.max(st.formation_error_m))
    m['path_error_max_m'] = _num(np.max(st.path_error_m))
    late = st.t >= _settle_time(data)
    m['formation_error_max_after_30s_m'] = (
        _num(np.max(st.formation_error_m[late])) if late.any() else None)
    m['path_error_max_after_30s_m'] = _num(np.max(st.path_error_m[late])) if late.any() else None
    m['xi_final'] = _num(st.xi[-1])
    m['min_inter_vehicle_distance_status_m'] = _num(np.min(st.min_inter_vehicle_distance_m))
    for key, flags in (('colav', st.colav_active),
                       ('obstacle_avoidance', st.obstacle_avoidance_active),
                       ('formation', st.formation_active),
                       ('path_following', st.path_following_active)):
        m[f'{key}_active_s'] = active_seconds(st.t, flags)
        m[f'{key}_intervals'] = active_intervals(st.t, flags)
    m['avoided_obstacles'] = sorted({i for i in st.avoided_obstacle_id if i})
    m['stale_vehicles'] = st.stale_vehicles
    m['rejected_messages'] = st.rejected_messages


def _distance_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """Inter-vehicle distances (hand points, aligned by stamp)."""
    pairs = pair_distances(data, use_hand=True)
    value, key, t_min = _min_over(pairs)
    m['min_inter_vehicle_distance_m'] = value
    m['min_inter_vehicle_distance_pair'] = list(key) if key else None
    m['min_inter_vehicle_distance_time_s'] = t_min
    m['min_inter_vehicle_distance_per_pair_m'] = {
        f'{a}-{b}': float(np.min(d)) for (a, b), (_, d) in pairs.items()}
    m['min_inter_vehicle_distance_body_m'] = _min_over(pair_distances(data, use_hand=False))[0]
    d_colav_m = m['d_colav_m']
    if d_colav_m is not None and pairs:
        holds: Dict[int, np.ndarray] = {}   # pair_distances shares a vehicle's stamps among its pairs
        below = {}
        for (a, b), (t, d) in pairs.items():
            hold = holds.get(id(t))
            if hold is None:
                hold = holds[id(t)] = hold_durations(t)
            below[f'{a}-{b}'] = active_seconds(t, d < d_colav_m, hold)
        m['below_d_colav_s'] = below
        m['below_d_colav_max_s'] = max(below.values())
    else:
        m['below_d_colav_s'] = m['below_d_colav_max_s'] = None
    if len(data.vehicles) >= 2 and not pairs:
        notes.append('no aligned hand positions of two vehicles: inter-vehicle distance unavailable')


def _obstacle_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """Obstacle clearance (horizontal, to the physical surface)."""
    if not data.obstacles:
        for key in ('min_obstacle_clearance_m', 'min_obstacle_clearance_body_m',
                    'min_obstacle_clearance_hand_m', 'min_obstacle_clearance_vehicle',
                    'min_obstacle_clearance_obstacle', 'min_obstacle_clearance_time_s'):
            m[key] = None
        m['obstacles'] = {}
        return
    body = _min_over(obstacle_clearances(data, use_hand=False))
    hand = _min_over(obstacle_clearances(data, use_hand=True))
    m['min_obstacle_clearance_body_m'] = body[0]
    m['min_obstacle_clearance_hand_m'] = hand[0]
    candidates = [c for c in (body, hand) if c[0] is not None]
    best = min(candidates, key=lambda c: c[0]) if candidates else (None, None, None)
    m['min_obstacle_clearance_m'] = best[0]
    m['min_obstacle_clearance_vehicle'] = best[1][0] if best[1] else None
    m['min_obstacle_clearance_obstacle'] = best[1][1] if best[1] else None
    m['min_obstacle_clearance_time_s'] = best[2]
    m['obstacles'] = {
        oid: {'position_ned': o.position[-1].tolist(), 'velocity_ned': o.velocity[-1].tolist(),
              'radius_m': float(o.radius_m[-1]),
              'avoidance_radius_m': float(o.avoidance_radius_m[-1])}
        for oid, o in data.obstacles.items()}


_ATTITUDE_KEYS = ('max_angular_rates_rad_s', 'max_angular_rate_rad_s',
                  'max_angular_rates_after_30s_rad_s', 'max_angular_rate_after_30s_rad_s',
                  'max_roll_deg', 'max_pitch_deg', 'max_pitch_deg_per_vehicle')


def _attitude_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """Attitude and angular rates (odometry)."""
    with_odom = [n for n in data.vehicles if len(data.vehicle[n].t)]
    if not with_odom:
        notes.append('no odometry: attitude and angular-rate metrics unavailable')
        m.update({key: None for key in _ATTITUDE_KEYS})
        return
    w = np.concatenate([data.vehicle[n].angular_rate for n in with_odom])
    tt = np.concatenate([data.vehicle[n].t for n in with_odom])
    m['max_angular_rates_rad_s'] = {c: _max_abs(w[:, i]) for i, c in enumerate('pqr')}
    m['max_angular_rate_rad_s'] = _max_abs(w)
    late = tt >= _settle_time(data)
    m['max_angular_rates_after_30s_rad_s'] = (
        {c: _max_abs(w[late, i]) for i, c in enumerate('pqr')} if late.any() else None)
    m['max_angular_rate_after_30s_rad_s'] = _max_abs(w[late]) if late.any() else None
    euler = {n: data.vehicle[n].euler() for n in with_odom}
    every = np.concatenate(list(euler.values()))
    m['max_roll_deg'] = _num(np.degrees(np.max(np.abs(every[:, 0]))))
    m['max_pitch_deg'] = _num(np.degrees(np.max(np.abs(every[:, 1]))))
    m['max_pitch_deg_per_vehicle'] = {n: _num(np.degrees(np.max(np.abs(e[:, 1]))))
                                      for n, e in euler.items()}


def _actuator_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """Actuator saturation and failsafe (hand_state)."""
    m['thrust_saturated_s'] = _per_vehicle_seconds(data, lambda v: v.saturated[:, 0])
    m['pitch_moment_saturated_s'] = _per_vehicle_seconds(data, lambda v: v.saturated[:, 1])
    m['yaw_moment_saturated_s'] = _per_vehicle_seconds(data, lambda v: v.saturated[:, 2])
    m['moment_saturated_s'] = _per_vehicle_seconds(
        data, lambda v: v.saturated[:, 1] | v.saturated[:, 2])
    m['failsafe_s'] = _per_vehicle_seconds(data, lambda v: v.failsafe)
    m['seed'] = _int_or_none(data.custom_data.get('seed'))
    m.update(determinism_metrics(data))
    m.update(trust_metrics(data))


def navigation_errors(truth: VehicleData, seen: VehicleData) -> Optional[dict]:
    """One vehicle's navigation error (odom against ground truth at the truth's stamps): max and final of
    the horizontal and 3D position error [m]; None without both series."""
    if not len(truth.t) or not len(seen.t):
        return None
    at, valid = align(truth.t, seen.t, seen.position)
    if not valid.any():
        return None
    error = at[valid] - truth.position[valid]
    horizontal, full = np.hypot(error[:, 0], error[:, 1]), np.linalg.norm(error, axis=1)
    return {'max_horizontal_m': _num(np.max(horizontal)), 'final_horizontal_m': _num(horizontal[-1]),
            'max_3d_m': _num(np.max(full)), 'final_3d_m': _num(full[-1]), 'samples': int(valid.sum())}


def _navigation_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """How far each vehicle's own navigation (odom) was from the truth (ground_truth/odom)."""
    per = {}
    if data.estimate is not None:
        per = {name: navigation_errors(data.vehicle[name], data.estimate[name]) for name in data.vehicles
               if name in data.estimate}
        per = {name: e for name, e in per.items() if e is not None}
    else:
        notes.append('no ground_truth/odom in the bag: odom is taken as the truth, navigation error unknown')
    m['navigation_error'] = per or None
    for key in ('max_horizontal_m', 'final_horizontal_m', 'max_3d_m', 'final_3d_m'):
        m[f'navigation_error_{key}'] = max(e[key] for e in per.values()) if per else None


def _bag_metrics(data: MissionData, m: dict, notes: List[str]) -> None:
    """What the bag holds."""
    m['message_counts'] = dict(sorted(data.message_counts.items()))
    m['messages_lost'] = _int_or_none(data.custom_data.get('messages_lost'))
    expected = [STATUS_TOPIC, OBSTACLES_TOPIC, PATH_TOPIC]
    expected += [f'/{n}/{s}' for n in data.vehicles for s in ('odom', 'hand_state')]
    recorded = set(_profile_topics(data))
    m['record_profile'] = _record_profile(data)
    m['missing_topics'] = [t for t in expected if t in recorded and not data.message_counts.get(t)]


def _record_profile(data: MissionData) -> str:
    """The bag's record profile (its metadata; a bag of another recorder: 'all')."""
    profile = data.custom_data.get('record_profile', 'all')
    return profile if profile in topics.RECORD_PROFILE_TOPICS else 'all'


def _profile_topics(data: MissionData) -> List[str]:
    return topics.mission_topics(data.vehicles, _record_profile(data))


# ---------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------

#: Smallest depth variation [m] (of the trajectories or the desired path) that gets a depth panel.
DEPTH_VIEW_MIN_M = 1.0
#: Errors are drawn on a log axis; smaller values are drawn on this floor [m] (numerically zero).
ERROR_FLOOR_M = 1e-4
#: Curves closer than this share of a panel's value range coincide on the page: one line, one
#: legend entry naming all of them (otherwise the last drawn hides the others).
COINCIDE_SHARE = 0.002
#: Line style of the k-th curve of a panel (a curve partly on top of another still shows both).
LINE_STYLES = ('-', '--', '-.', ':', (0, (8, 2, 1, 2, 1, 2)))
#: More vehicles than this: one legend entry for the fleet instead of one per vehicle (a legend of
#: hundreds of names covers the panel), no formation polygon, and the inter-vehicle panel draws the
#: closest pair at each stamp instead of all n (n - 1) / 2 pairs.
LEGEND_MAX_VEHICLES = 10


def _figure(width, height):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height), layout='constrained')
    FigureCanvasAgg(fig)
    return fig


def _colors(n):
    from matplotlib import colormaps
    cmap = colormaps['tab10']
    return [cmap(i % 10) for i in range(max(n, 1))]


def describe_figure(fig) -> dict:
    """What a figure shows, independent of the data: title, size and every panel's title, axis
    labels and scales. Written next to each PNG (``<name>.figure.json``) so that copies of the
    figures (the README's) can be checked against what the report draws now."""
    width, height = (fig.get_size_inches() * fig.dpi).round().astype(int).tolist()
    panels = [{'title': ax.get_title(loc='left') or ax.get_title(), 'xlabel': ax.get_xlabel(),
               'ylabel': ax.get_ylabel(), 'xscale': ax.get_xscale(), 'yscale': ax.get_yscale()}
              for ax in fig.axes if ax.get_visible()]
    return {'title': fig.get_suptitle(), 'size_px': [width, height], 'panels': panels}


def _save(fig, path_png, dpi=110) -> Path:
    path_png = Path(path_png)
    path_png.parent.mkdir(parents=True, exist_ok=True)
    fig.set_dpi(dpi)
    fig.savefig(path_png, dpi=dpi)
    sidecar = path_png.with_name(path_png.stem + '.figure.json')
    sidecar.write_text(json.dumps(describe_figure(fig), indent=2) + '\n')
    return path_png


def _title(data: MissionData, what: str) -> str:
    name = data.custom_data.get('scenario')
    return f'{what}{" - " + name if name else ""}'


def _depth_span(data: MissionData) -> float:
    spans = [np.ptp(data.vehicle[n].trajectory()[1][:, 2]) for n in data.vehicles
             if len(data.vehicle[n].trajectory()[0])]
    if data.path is not None and len(data.path):
        spans.append(np.ptp(data.path[:, 2]))
    return float(max(spans)) if spans else 0.0


def _position_at(t, p, tm) -> Optional[np.ndarray]:
    """Position at tm; the last sample when tm is at most ALIGN_MAX_GAP_S past the end (a last
    message not recorded must not drop a vehicle's marker)."""
    if not len(t) or tm < t[0] - 1e-6 or tm > t[-1] + ALIGN_MAX_GAP_S:
        return None
    if tm >= t[-1]:
        return p[-1]
    return align(np.array([tm]), t, p, max_gap_s=np.inf)[0][0]


def plot_trajectories(data: MissionData, path_png) -> Path:
    """trajectories.png (and its description, trajectories.figure.json)."""
    return _save(draw_trajectories(data), path_png)


def draw_trajectories(data: MissionData):
    """North-east plot (Fig. 5 style, x axis East = y_NED, y axis North = x_NED); below it the
    depth over sim time when the mission is three-dimensional."""
    three_d = _depth_span(data) > DEPTH_VIEW_MIN_M
    fig = _figure(8, 11 if three_d else 8.4)
    if three_d:
        ax, ax_depth = fig.subplots(2, 1, height_ratios=[3.0, 1.1])
    else:
        ax, ax_depth = fig.add_subplot(1, 1, 1), None
    colors = _colors(len(data.vehicles))
    extent = []   # north-east points the view must show: trajectories and obstacle circles
    drawn = _draw_paths(ax, data, colors, extent)
    span = data.sim_span_s
    marker_times = list(np.arange(span[0], span[1] - 1e-6, MARKER_PERIOD_S)) if span else []
    labels = _draw_formation_markers(ax, data, colors, marker_times)
    drawn = _draw_obstacles(ax, data, marker_times, extent) or drawn
    _legend_north_east(ax, data, marker_times)
    if not drawn:
        ax.text(0.5, 0.5, 'no trajectory data in the bag', ha='center', va='center',
                transform=ax.transAxes)
    ax.set_xlabel('East  (y_NED) [m]')
    ax.set_ylabel('North  (x_NED) [m]')
    centre = _frame_north_east(ax, extent)
    ax.grid(True, alpha=0.3)
    ax.set_title('(a) north-east plane', fontsize=10, loc='left')
    if ax_depth is not None:
        _draw_depth(ax_depth, data, colors)
    fig.suptitle(_title(data, 'Trajectories'))
    _place_time_labels(fig, ax, labels, centre)
    return fig


def _draw_paths(ax, data: MissionData, colors, extent) -> bool:
    """Desired path, barycenter and every vehicle's trajectory (open circle: start)."""
    drawn = False
    st = data.status if data.status is not None and len(data.status) else None
    if data.path is not None:
        ax.plot(data.path[:, 1], data.path[:, 0], 'k--', lw=1.2, label='desired path (/fleet/path)')
        drawn = True
    elif st is not None:
        ax.plot(st.path_point[:, 1], st.path_point[:, 0], 'k--', lw=1.2,
                label='desired path (path point p_p)')
        drawn = True
    if st is not None:
        ax.plot(st.barycenter[:, 1], st.barycenter[:, 0], ':', color='0.4', lw=1.0, label='barycenter p_b')
    many, labelled = len(data.vehicles) > LEGEND_MAX_VEHICLES, False
    for color, name in zip(colors, data.vehicles):
        t, p, kind = data.vehicle[name].trajectory()
        if not len(t):
            continue
        extent.append(p[:, :2])
        label = f'{name} ({kind})' if not many else \
            '_nolegend_' if labelled else f'{len(data.vehicles)} vehicles ({kind}), one line each'
        ax.plot(p[:, 1], p[:, 0], '-', color=color, lw=0.8 if many else 1.5, label=label)
        ax.plot(p[0, 1], p[0, 0], 'o', color=color, ms=3 if many else 5, mfc='white')
        drawn = labelled = True
    return drawn


def _draw_formation_markers(ax, data: MissionData, colors, marker_times) -> list:
    """Squares every MARKER_PERIOD_S and diamonds at each vehicle's last sample, joined into the
    formation polygon; returns the time labels to place: [(text, points)]."""
    labels = []
    t_end = data.sim_span_s[1] if data.sim_span_s else None
    instants = [(tm, 's') for tm in marker_times] + ([(t_end, 'D')] if t_end is not None else [])
    for tm, marker in instants:
        points = []
        for color, name in zip(colors, data.vehicles):
            t, p, _ = data.vehicle[name].trajectory()
            at = p[-1] if (marker == 'D' and len(t)) else _position_at(t, p, tm)
            if at is None:
                continue
            points.append(at)
            ax.plot(at[1], at[0], marker, color=color, ms=6.5 if marker == 'D' else 6, mec='k', mew=0.6,
                    zorder=4)
        if 2 <= len(points) <= LEGEND_MAX_VEHICLES:      # a large fleet's polygon is a scribble
            poly = np.array(points + [points[0]])
            ax.plot(poly[:, 1], poly[:, 0], '-', color='0.55', lw=0.7, zorder=3)
        if points:
            text = f'{tm - data.sim_span_s[0]:.0f} s' + (' (end)' if marker == 'D' else '')
            labels.append((text, np.array(points)))
    return labels


def _draw_obstacles(ax, data: MissionData, marker_times, extent) -> bool:
    """Each obstacle with its avoidance radius; a moving one at every marker time, each ghost
    labelled with its time, and where it was at the closest approach."""
    from matplotlib.patches import Circle
    for oid, obstacle in data.obstacles.items():
        moving = obstacle.moving and len(marker_times) > 1
        times = marker_times if moving else [obstacle.stamp[-1]]
        t0 = data.sim_span_s[0] if data.sim_span_s else 0.0
        for k, tm in enumerate(times):
            centre = obstacle.position_at(tm)
            r, ra = float(obstacle.radius_at(tm)), float(obstacle.avoidance_radius_m[obstacle._index(tm)])
            alpha = 0.25 + 0.55 * k / max(len(times) - 1, 1) if moving else 0.8
            ax.add_patch(Circle((centre[1], centre[0]), r, color='tab:gray', alpha=alpha, lw=0))
            ax.add_patch(Circle((centre[1], centre[0]), ra, fill=False, ls='--', color='tab:red',
                                lw=1.0, alpha=alpha))
            extent.append(np.array([[centre[0] - ra, centre[1] - ra], [centre[0] + ra, centre[1] + ra]]))
            if moving:   # under the disc: the closest-approach circle may lie over the centre
                ax.annotate(f'{tm - t0:.0f} s', (centre[1], centre[0] - r), textcoords='offset points',
                            xytext=(0, -2), ha='center', va='top', fontsize=7, color='0.15')
        if moving:
            track = obstacle.position_at(np.array(times))
            ax.plot(track[:, 1], track[:, 0], '-', color='tab:gray', lw=0.8)
            _draw_closest_approach(ax, data, oid, obstacle, t0)
        centre = obstacle.position_at(times[-1])
        ra = float(obstacle.avoidance_radius_m[-1])
        ax.annotate(oid, (centre[1], centre[0] + ra), ha='center', va='bottom', fontsize=8)
    return bool(data.obstacles)


def _draw_closest_approach(ax, data: MissionData, oid: str, obstacle: ObstacleData, t0: float) -> None:
    """The moving obstacle where it was when a vehicle (hand or body point, as in the metric
    min_obstacle_clearance_m) came closest, joined to that point."""
    from matplotlib.patches import Circle
    best = (None, None, None, None)
    for use_hand, point in ((False, 'body'), (True, 'hand')):
        series = {k: v for k, v in obstacle_clearances(data, use_hand=use_hand).items() if k[1] == oid}
        clearance, key, tm = _min_over(series)
        if clearance is not None and (best[0] is None or clearance < best[0]):
            best = (clearance, key[0], tm, point)
    clearance, name, tm, point = best
    if clearance is None:
        return
    centre = obstacle.position_at(tm)
    ax.add_patch(Circle((centre[1], centre[0]), float(obstacle.radius_at(tm)), fill=False, color='k',
                        lw=1.2, zorder=5))
    v = data.vehicle[name]
    at = _position_at(*((v.hand_t, v.hand_position) if point == 'hand' else (v.t, v.position)), tm)
    if at is not None:
        ax.plot([centre[1], at[1]], [centre[0], at[0]], '-', color='k', lw=0.8, zorder=5)
    ra = float(obstacle.avoidance_radius_m[obstacle._index(tm)])
    ax.annotate(f'closest: {name} {point}, {tm - t0:.0f} s, clearance {clearance:.1f} m',
                (centre[1], centre[0] - ra), textcoords='offset points', xytext=(0, -4), ha='center',
                va='top', fontsize=7.5, zorder=6,
                bbox={'boxstyle': 'round,pad=0.2', 'fc': 'white', 'ec': '0.6', 'alpha': 0.9})


def _legend_north_east(ax, data: MissionData, marker_times) -> None:
    from matplotlib.lines import Line2D
    handles, labels = ax.get_legend_handles_labels()
    if data.obstacles:
        handles += [Line2D([], [], marker='o', ls='', color='tab:gray', ms=10),
                    Line2D([], [], ls='--', color='tab:red')]
        labels += ['obstacle (physical radius)', 'obstacle avoidance radius r_o']
        if any(o.moving for o in data.obstacles.values()) and len(marker_times) > 1:
            handles.append(Line2D([], [], marker='o', ls='', mfc='none', mec='k', ms=10))
            labels.append('moving obstacle at the closest approach')
    if marker_times:
        handles.append(Line2D([], [], marker='s', ls='', color='w', mec='k'))
        labels.append(f'vehicle positions every {MARKER_PERIOD_S:.0f} s')
    if data.sim_span_s:
        handles.append(Line2D([], [], marker='D', ls='', color='w', mec='k'))
        labels.append('final positions')
    if handles:
        ax.legend(handles, labels, loc='best', fontsize=8)


def _frame_north_east(ax, extent) -> np.ndarray:
    """Frame what was flown, not the whole desired path (a straight line runs for kilometres);
    returns the centre of the view (north, east)."""
    if not extent:
        ax.set_aspect('equal', adjustable='datalim')
        return np.zeros(2)
    points = np.vstack(extent)
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float(np.max(hi - lo)) / 2.0, 10.0) * 1.1 + 10.0
    ax.set_xlim(centre[1] - half, centre[1] + half)
    ax.set_ylim(centre[0] - half, centre[0] + half)
    ax.set_aspect('equal', adjustable='box')
    return centre


def _place_time_labels(fig, ax, labels, centre) -> None:
    """Each time label outside its formation polygon, away from the centre of the view; where it
    would overlap the legend or a label already placed (loops pass the same places), turned
    aside or pushed further out."""
    if not labels:
        return
    fig.draw_without_rendering()           # final layout, so that text extents are on-page
    renderer = fig.canvas.get_renderer()
    legend = ax.get_legend()
    placed = [legend.get_window_extent(renderer)] if legend is not None else []
    from matplotlib.transforms import Bbox
    for _, points in labels:               # the markers themselves (about 7 px across)
        for x, y in ax.transData.transform(points[:, [1, 0]]):
            placed.append(Bbox([[x - 4.0, y - 4.0], [x + 4.0, y + 4.0]]))
    inside = ax.get_window_extent(renderer)
    for text, points in labels:
        far = points[int(np.argmax(np.linalg.norm(points[:, :2] - centre, axis=1)))]
        u = np.array([far[1] - centre[1], far[0] - centre[0]])          # east, north
        u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-9 else np.array([1.0, 1.0]) / math.sqrt(2)
        candidates = [(10.0 + 12.0 * step, angle) for step in range(4) for angle in (0, 40, -40, 80, -80)]
        for k, (distance, angle) in enumerate(candidates):
            a = math.radians(angle)
            d = np.array([u[0] * math.cos(a) - u[1] * math.sin(a), u[0] * math.sin(a) + u[1] * math.cos(a)])
            ha = 'left' if d[0] > 0.3 else 'right' if d[0] < -0.3 else 'center'
            va = 'bottom' if d[1] > 0.3 else 'top' if d[1] < -0.3 else 'center'
            artist = ax.annotate(text, (far[1], far[0]), textcoords='offset points', xytext=distance * d,
                                 ha=ha, va=va, fontsize=8, color='0.25', zorder=6)
            box = artist.get_window_extent(renderer).expanded(1.05, 1.15)
            free = not any(box.overlaps(other) for other in placed) and \
                inside.contains(box.x0, box.y0) and inside.contains(box.x1, box.y1)
            if free or k == len(candidates) - 1:
                placed.append(box)
                break
            artist.remove()


def _draw_depth(ax, data: MissionData, colors) -> None:
    """Depth over sim time (down is down on the page), with the desired path point."""
    st = data.status if data.status is not None and len(data.status) else None
    curves = []
    for color, name in zip(colors, data.vehicles):
        t, p, kind = data.vehicle[name].trajectory()
        if len(t):
            curves.append((name, t, p[:, 2], color))
    _plot_vehicle_curves(ax, curves, lw=1.3)
    if st is not None:
        ax.plot(st.t, st.path_point[:, 2], 'k--', lw=1.0, label='desired path point p_p')
    ax.invert_yaxis()
    ax.set_xlabel('sim time [s]')
    ax.set_ylabel('depth  z_NED [m]')
    ax.set_title('(b) depth (down positive, deeper is lower)', fontsize=10, loc='left')
    ax.grid(True, alpha=0.3)
    if curves or st is not None:
        ax.legend(fontsize=7, loc='best', ncol=2)


def _coincident(curves, tolerance: float) -> list:
    """[(labels, t, y, color)]: curves with the same stamps whose values differ by at most
    ``tolerance`` merged into one (drawn once, every name in the legend)."""
    groups = []
    for label, t, y, color in curves:
        for group in groups:
            gt, gy = group[1], group[2]
            if len(gt) == len(t) and np.allclose(gt, t, rtol=0, atol=1e-6) and \
                    np.allclose(gy, y, rtol=0, atol=tolerance, equal_nan=True):
                group[0].append(label)
                break
        else:
            groups.append(([label], t, y, color))
    return groups


def _plot_curves(ax, curves, floor: Optional[float] = None, lw=1.1) -> None:
    """Plot (label, t, y, color) curves; coinciding ones once, labelled with every name."""
    values = [y[np.isfinite(y)] for _, _, y, _ in curves]
    values = np.concatenate(values) if values else np.zeros(0)
    span = float(np.ptp(values)) if values.size else 0.0
    if floor is not None and values.size:   # on a log axis: coincide within a share of the decades
        logs = np.log10(np.maximum(values, floor))
        span = float(np.ptp(logs))
    styles = {label: LINE_STYLES[k % len(LINE_STYLES)] for k, (label, _, _, _) in enumerate(curves)}
    for labels, t, y, color in _coincident_transformed(curves, COINCIDE_SHARE * span, floor):
        label = labels[0] if len(labels) == 1 else ' = '.join(labels) + ' (overlapping)'
        ax.plot(t, y if floor is None else np.maximum(y, floor), color=color, lw=lw, label=label,
                ls=styles[labels[0]])


def _plot_vehicle_curves(ax, curves, lw=1.1) -> None:
    """One (label, t, y, color) curve per vehicle: as _plot_curves for a small fleet; for a large
    one every curve thinner and unlabelled, and one legend entry for all of them."""
    if len(curves) <= LEGEND_MAX_VEHICLES:
        _plot_curves(ax, curves, lw=lw)
        return
    for k, (_, t, y, color) in enumerate(curves):
        ax.plot(t, y, color=color, lw=0.6 * lw, label='_nolegend_' if k else f'{len(curves)} vehicles, one line each')


def _coincident_transformed(curves, tolerance: float, floor: Optional[float]) -> list:
    if floor is None:
        return _coincident(curves, tolerance)
    logged = [(label, t, np.log10(np.maximum(y, floor)), color) for label, t, y, color in curves]
    merged = _coincident(logged, tolerance)
    originals = {label: y for label, _, y, _ in curves}
    return [(labels, t, originals[labels[0]], color) for labels, t, _, color in merged]


def _shade(ax, colav, avoidance):
    for t0, t1 in colav:
        ax.axvspan(t0, t1, color='tab:red', alpha=0.13, lw=0)
    for t0, t1 in avoidance:
        ax.axvspan(t0, t1, color='tab:green', alpha=0.13, lw=0)


def _no_data(ax):
    ax.text(0.5, 0.65, 'no data', ha='center', va='center', transform=ax.transAxes, color='0.4')


def _error_panel(ax, t, y, label, color, title, ylabel) -> None:
    """An error on a log axis, values under ERROR_FLOOR_M drawn on the floor (said on the panel)."""
    _plot_curves(ax, [(label, t, np.asarray(y, dtype=float), color)], floor=ERROR_FLOOR_M, lw=1.3)
    ax.set_yscale('log')
    top = float(np.nanmax(np.maximum(y, ERROR_FLOOR_M))) if len(y) else 1.0
    ax.set_ylim(ERROR_FLOOR_M / 2.0, max(top * 2.0, ERROR_FLOOR_M * 10.0))
    ax.axhline(ERROR_FLOOR_M, color='0.5', ls=':', lw=0.9,
               label=f'floor {ERROR_FLOOR_M:g} m: smaller values drawn here')
    if len(y) and top <= ERROR_FLOOR_M:
        ax.text(0.5, 0.5, f'all values below the floor (largest {np.nanmax(y):.1e} m: numerically zero)',
                ha='center', va='center', transform=ax.transAxes, fontsize=9, color='0.3')
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10, loc='left')
    ax.legend(fontsize=8, loc='upper right')


def plot_timeseries(data: MissionData, path_png, d_colav_m: Optional[float] = None,
                    scenario: Optional[dict] = None) -> Path:
    """timeseries.png (and its description, timeseries.figure.json)."""
    return _save(draw_timeseries(data, d_colav_m, scenario), path_png)


def draw_timeseries(data: MissionData, d_colav_m: Optional[float] = None, scenario: Optional[dict] = None):
    """Seven panels over sim time (Fig. 4 style): roll, pitch and yaw rates (one panel each),
    formation error and path error (log axes with a floor), inter-vehicle distances with
    d_COLAV, and the Theorem 4 margins (fleet_analysis.theorem4_report; needs the scenario);
    COLAV (red) and obstacle avoidance (green) intervals shaded."""
    from matplotlib.patches import Patch
    from .theorem4_report import draw_theorem4_panel
    fig = _figure(10, 16)
    axes = fig.subplots(7, 1, sharex=True, height_ratios=[1, 1, 1, 1.3, 1.3, 1.3, 1.1])
    colors = _colors(len(data.vehicles))
    st = data.status if data.status is not None and len(data.status) else None
    colav = active_intervals(st.t, st.colav_active) if st else []
    avoidance = active_intervals(st.t, st.obstacle_avoidance_active) if st else []
    for ax in axes:
        _shade(ax, colav, avoidance)
        ax.grid(True, alpha=0.3)
    _rate_panels(axes[:3], data, colors)
    if st:
        _error_panel(axes[3], st.t, st.formation_error_m, '||sigma_2 - sigma_d2||', 'tab:blue',
                     '(d) formation error', 'formation error [m]')
        _error_panel(axes[5], st.t, st.path_error_m, '||p_b^p||', 'tab:purple',
                     '(f) path-following error', 'path error [m]')
    else:
        for ax, title in ((axes[3], '(d) formation error'), (axes[5], '(f) path-following error')):
            _no_data(ax)
            ax.set_title(title, fontsize=10, loc='left')
        axes[3].set_ylabel('formation error [m]')
        axes[5].set_ylabel('path error [m]')
    _distance_panel(axes[4], data, d_colav_m)
    draw_theorem4_panel(axes[6], data, scenario, _scenario_dirs(data))
    axes[6].set_xlabel('sim time [s]')
    fig.suptitle(_title(data, 'Time series'))
    fig.legend([Patch(color='tab:red', alpha=0.3), Patch(color='tab:green', alpha=0.3)],
               ['COLAV active', 'obstacle avoidance active'], loc='outside lower center', ncol=2,
               fontsize=9)
    return fig


def _rate_panels(axes, data: MissionData, colors) -> None:
    for i, (ax, comp, what) in enumerate(zip(axes, 'pqr', ('roll', 'pitch', 'yaw'))):
        curves = [(name, data.vehicle[name].t, data.vehicle[name].angular_rate[:, i], color)
                  for color, name in zip(colors, data.vehicles) if len(data.vehicle[name].t)]
        _plot_vehicle_curves(ax, curves)
        ax.set_ylabel(f'{comp} [rad/s]')
        ax.set_title(f'({"abc"[i]}) {what} rate {comp}', fontsize=10, loc='left')
        if curves:
            ax.legend(fontsize=7, ncol=min(5, len(ax.get_legend_handles_labels()[0])), loc='upper right')
        else:
            _no_data(ax)


def _distance_panel(ax, data: MissionData, d_colav_m: Optional[float]) -> None:
    if len(data.vehicles) > LEGEND_MAX_VEHICLES:
        t, d = closest_pair_series(data, use_hand=True)
        count = len(data.vehicles) * (len(data.vehicles) - 1) // 2
        curves = [(f'closest pair at each stamp (of {count} pairs)', t, d, 'tab:blue')] if len(t) else []
    else:
        pairs = pair_distances(data, use_hand=True)
        curves = [(f'{a} - {b}', t, d, color) for ((a, b), (t, d)), color in zip(pairs.items(), _colors(len(pairs)))]
    _plot_curves(ax, curves, lw=1.2)
    if d_colav_m is not None:
        ax.axhline(d_colav_m, color='tab:red', ls='--', lw=1.0, label=f'd_COLAV = {d_colav_m:g} m')
    if curves or d_colav_m is not None:
        ax.legend(fontsize=8, loc='upper right', ncol=1 if len(curves) <= 4 else 2)
    if not curves:
        _no_data(ax)
    ax.set_ylabel('distance [m]')
    ax.set_title('(e) inter-vehicle distances (hand points)', fontsize=10, loc='left')


# ---------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------

def write_report(bag_dir, out_dir, d_colav_m: Optional[float] = None,
                 scenario_name: Optional[str] = None, exit_reason: Optional[str] = None,
                 extra: Optional[dict] = None, scenario: Optional[dict] = None) -> dict:
    """metrics.json + trajectories.png + timeseries.png in ``out_dir``; returns the metrics.

    ``scenario``: the mission's scenario mapping (default: ``scenario.yaml`` in ``out_dir`` or
    next to the bag, as ``fleet_mission run`` leaves it), for the recomputed errors.
    Never fails on a short, partial or unreadable bag: what cannot be computed is None and
    ``notes`` says why; a figure that cannot be drawn is skipped (``figures`` says which).
    """
    from .independent_metrics import scenario_beside
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    data = None
    try:
        data = load_mission(bag_dir)
    except BagError as err:
        metrics = _unreadable_metrics(bag_dir, str(err), d_colav_m, scenario_name, exit_reason)
    else:
        if scenario is None:
            scenario = scenario_beside(bag_dir, out_dir)
        metrics = compute_metrics(data, d_colav_m=d_colav_m, scenario_name=scenario_name,
                                  exit_reason=exit_reason, scenario=scenario)
    figures = {}
    if data is not None:
        d_colav = metrics.get('d_colav_m')
        for key, draw in (('trajectories', lambda p: plot_trajectories(data, p)),
                          ('timeseries', lambda p: plot_timeseries(data, p, d_colav, scenario))):
            target = out_dir / f'{key}.png'
            try:
                draw(target)
                figures[key] = target.name
            except Exception as err:  # a figure must not cost the metrics
                figures[key] = None
                metrics['notes'].append(f'{key}.png not drawn: {type(err).__name__}: {err}')
    else:
        figures = {'trajectories': None, 'timeseries': None}
    metrics['figures'] = figures
    if extra:
        metrics.update(extra)
    metrics = json_safe(metrics)
    (out_dir / 'metrics.json').write_text(json.dumps(metrics, indent=2, allow_nan=False) + '\n')
    return metrics


def _unreadable_metrics(bag_dir, reason, d_colav_m, scenario_name, exit_reason) -> dict:
    keys = ('sim_time_s', 'wall_time_s', 'real_time_factor', 'formation_error_final_m',
            'path_error_final_m', 'formation_error_final_supervisor_m',
            'path_error_final_supervisor_m', 'judge', 'judge_agreement', 'min_inter_vehicle_distance_m',
            'min_obstacle_clearance_m', 'min_obstacle_clearance_body_m', 'min_obstacle_clearance_hand_m',
            'max_angular_rate_rad_s', 'max_angular_rates_rad_s', 'max_pitch_deg', 'max_roll_deg',
            'colav_active_s', 'obstacle_avoidance_active_s', 'colav_intervals',
            'obstacle_avoidance_intervals', 'thrust_saturated_s', 'moment_saturated_s',
            'failsafe_s')
    metrics = {'scenario': scenario_name, 'exit_reason': exit_reason, 'bag': str(bag_dir),
               'vehicles': [], 'd_colav_m': d_colav_m}
    metrics.update({k: None for k in keys})
    metrics['notes'] = [reason]
    return metrics


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog='python -m fleet_analysis.report',
                                     description='Metrics and figures from a mission bag.')
    parser.add_argument('bag', help='rosbag2 folder')
    parser.add_argument('--out', help='output folder (default: the folder holding the bag)')
    parser.add_argument('--d-colav', type=float, default=None, help='d_COLAV [m] for the plot')
    parser.add_argument('--scenario', default=None)
    args = parser.parse_args(argv)
    bag = Path(args.bag)
    out = Path(args.out) if args.out else bag.resolve().parent
    metrics = write_report(bag, out, d_colav_m=args.d_colav, scenario_name=args.scenario)
    for note in metrics.get('notes') or []:
        print(f'report: {note}', file=sys.stderr)
    print(out / 'metrics.json')
    return 0


if __name__ == '__main__':
    sys.exit(main())
