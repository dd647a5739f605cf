"""Record ROS 2 topics into a rosbag2 bag (MCAP storage) with plain rclpy and ``rosbags``.

``ros2 bag`` is not available from the PyPI wheels, so missions record with this node.
Every subscription is ``raw=True``: the serialized CDR a publisher sent is written to
the bag unchanged, so the bag is what ``ros2 bag record`` would have produced and
plays back / reads with ``ros2 bag``, ``rosbags`` or any MCAP tool.

* Log time (``--log-time``): ``wall`` (default, as ``ros2 bag record``) = wall-clock receive
  time; ``sim`` (lockstep missions) = the message's header stamp, sim time, so the bag plays
  back and scrolls on the mission's own timeline; a message without a stamp gets the latest
  /clock. Either way metadata.yaml custom_data has ``log_time``, the recording's wall clock
  (``wall_start_ns``, ``wall_time_s``) and the simulated span's (``sim_time_s``,
  ``sim_wall_time_s``, ``real_time_factor`` = sim_time_s / sim_wall_time_s, over /clock).
* Message definitions (and RIHS01 type hashes) come from a ``rosbags`` typestore:
  the ROS 2 Jazzy standard types plus every ``.msg`` of ``fleet_msgs`` (and of any
  other package a discovered type lives in), read from the installed share folders.
* QoS: ``/obstacles`` and ``/fleet/path`` are latched (subscribed reliable, transient local,
  keep-last 1000); everything else is reliable, keep-last 1000 (volatile, or transient local where the
  fleet's publishers keep a history: the stepped streams, /fleet/status, /clock). Topics found only
  through graph discovery adapt to their publishers (best effort if one is).
  The publishers' offered QoS profiles are stored with each connection.
* Storage: MCAP chunks compressed with zstd (``--compression zstd``, the default; ``none`` to
  turn it off), which every MCAP reader (ros2 bag, rosbags, Foxglove) decompresses.
* Robustness: SIGINT, SIGTERM and SIGHUP only set a flag; the spin loop ends and the
  bag is closed (index + ``metadata.yaml`` written). The pending MCAP chunk is pushed to
  disk every ``--flush-period`` (through rosbags internals that are checked at start: a
  rosbags without them is a RuntimeError, not a silently unflushed bag). A SIGKILL of the
  recorder costs at most the last period: ``--recover DIR`` (``bag_recovery``) rewrites
  everything up to the last complete chunk into a readable bag, keeping the original as
  ``<name>.mcap.crashed``.
* End (lockstep missions): ``--end-time S`` records nothing stamped after sim time S
  (stamps read from the CDR header, ``message_stamp_ns``; unstamped messages are always
  recorded). With ``--end-topics`` the recorder ends by itself: once each of them had a
  message stamped >= S and ``--end-grace`` wall seconds passed with no new message
  stamped <= S, it closes the bag and exits 0; ``--end-timeout`` W wall seconds after the
  first message at S it closes anyway, with a warning naming the missing topics.
  metadata.yaml custom_data then has ``end_time_s``, ``end_complete`` (true/false),
  ``end_missing`` (space-separated) and ``dropped_after_end``.
* Losses: messages DDS reports lost on the way to the recorder (the ``message_lost`` event of each
  subscription) are logged once per topic and summed in custom_data ``messages_lost``.
* Progress (lockstep missions): ``--progress-topics T ...`` publishes on
  ``/fleet_recorder/progress`` (rosgraph_msgs/Clock) the oldest of the newest stamps written on
  each of them, whenever it grows; the simulator (``recorder_max_lag_steps``) holds its next step
  while that is too far behind, so the recorder is part of the lockstep loop.
* Start: ``--ready-topics T ...`` publishes one latched ``std_msgs/String``
  (``"ready: N topics"``) on ``/fleet_recorder/ready`` (reliable, transient local, depth
  1) once each of these topics has a matched publisher, so a simulator can hold its
  clock until the recorder receives from every publisher.

Usage::

    python -m fleet_mission.recorder --out DIR --topics /a /b:pkg/msg/Type ...
    python -m fleet_mission.recorder --out DIR --all-vehicle-topics auv0 auv1 auv2
    python -m fleet_mission.recorder --out DIR --all
    python -m fleet_mission.recorder --out DIR --all-vehicle-topics auv0 --end-time 60 \\
        --end-topics /auv0/odom /fleet/status --ready-topics /auv0/odom /fleet/status
    python -m fleet_mission.recorder --recover DIR
    python -m fleet_mission.recorder --out DIR --all-vehicle-topics auv0 --log-time sim --foxglove 8765
    (options: --meta KEY=VALUE ... into metadata.yaml custom_data, --no-discovery,
     --executor events|single, --flush-period S, --end-grace S, --end-timeout W,
     --log-level, and --ros-args ...)

The default executor is rclpy's EventsExecutor (about 10k messages/s recorded without
loss on a 2-core machine, against about 3k/s with the SingleThreadedExecutor).
"""
from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import signal
import struct
import sys
import time
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (Nodetype, Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from fleet_common.conversions import clock_cdr
from fleet_common.spin import spin_until

from .bag_recovery import RecoveryError, custom_data_record, recover_bag
from .live_view import LiveViewError
from .message_writer import MessageWriter
from .timeline import CLOCK_TYPE, LOG_TIMES, Timeline, TimelineError

NODE_NAME = 'fleet_recorder'

#: Topics of the whole fleet, with their types.
FLEET_TOPIC_TYPES: Dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/obstacles': 'fleet_msgs/msg/ObstacleTrackArray',
    '/fleet/status': 'fleet_msgs/msg/FleetStatus',
    '/fleet/path': 'nav_msgs/msg/Path',
    '/fleet/markers': 'visualization_msgs/msg/MarkerArray',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    '/robot_description': 'std_msgs/msg/String',
}
#: Topics of each vehicle ``/<name>/<suffix>``, with their types.
VEHICLE_TOPIC_TYPES: Dict[str, str] = {
    'odom': 'nav_msgs/msg/Odometry',
    'ground_truth/odom': 'nav_msgs/msg/Odometry',
    'water_velocity': 'geometry_msgs/msg/TwistStamped',
    'wrench_cmd': 'geometry_msgs/msg/WrenchStamped',
    'hand_accel_cmd': 'geometry_msgs/msg/AccelStamped',
    'hand_state': 'fleet_msgs/msg/HandState',
}
#: Latched topics (publishers use transient-local durability, depth 1).
LATCHED_TOPICS = frozenset({'/obstacles', '/fleet/path', '/tf_static', '/robot_description'})
STATE_DEPTH = 1000
#: Topics ``--all`` leaves out unless asked for by name.
IGNORED_BY_ALL = frozenset({'/rosout', '/parameter_events'})
#: The recorder's ready announcement (``--ready-topics``), latched: a late subscriber gets it.
READY_TOPIC = '/fleet_recorder/ready'
#: MCAP chunk compression (``--compression``): zstd made a 60 s mission's bag 7.6x smaller (6.9 MB ->
#: 0.9 MB) for 34 ms of CPU over the whole recording.
COMPRESSIONS = ('zstd', 'none')
#: The recorder's progress (``--progress-topics``): rosgraph_msgs/Clock, the stamp up to which every
#: progress topic is recorded (fleet_common.qos.PROGRESS_QOS: reliable, volatile, depth 1).
PROGRESS_TOPIC = '/fleet_recorder/progress'
#: Steady-clock period of the ready and end checks [s].
CHECK_PERIOD_S = 0.05


def ready_qos() -> QoSProfile:
    """QoS of READY_TOPIC; a subscriber must use the same (reliable, transient local, depth 1)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


# ---------------------------------------------------------------------------------------
# Sim-time stamps read from serialized CDR
# ---------------------------------------------------------------------------------------

#: Byte offset (after the 4-byte encapsulation header) of the builtin_interfaces/Time
#: that stamps a message: 0 when the first field is a std_msgs/Header (its stamp comes
#: first) or, for Clock, the Time itself. Sequences of stamped elements (SEQUENCE_STAMPED)
#: are stamped by their first element.
STAMP_OFFSETS: Dict[str, int] = {msgtype: 0 for msgtype in (
    'nav_msgs/msg/Odometry', 'nav_msgs/msg/Path',
    'geometry_msgs/msg/TwistStamped', 'geometry_msgs/msg/WrenchStamped',
    'geometry_msgs/msg/AccelStamped', 'diagnostic_msgs/msg/DiagnosticArray',
    'fleet_msgs/msg/FleetStatus', 'fleet_msgs/msg/HandState', 'fleet_msgs/msg/ObstacleTrackArray',
    'rosgraph_msgs/msg/Clock')}
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
#: A uint32 length, then elements that start with a std_msgs/Header (Marker, TransformStamped).
SEQUENCE_STAMPED = frozenset({MARKER_ARRAY, 'tf2_msgs/msg/TFMessage'})
_CDR_HEADER = 4


def message_stamp_ns(msgtype: str, data: bytes) -> Optional[int]:
    """The sim-time stamp [ns] of a serialized (plain CDR) message, or None if it has none.

    None for types without a leading stamp, an empty sequence (a MarkerArray or TFMessage is
    stamped by its first element), data too short, or an encapsulation other than plain CDR (byte 0 = 0,
    byte 1 = 0 big endian / 1 little endian): in XCDR2 a sequence of structures gets a
    length header of its own, so offsets there would differ.
    """
    if len(data) < _CDR_HEADER or data[0] != 0 or data[1] > 1:
        return None
    order = '<' if data[1] == 1 else '>'
    offset = STAMP_OFFSETS.get(msgtype)
    if offset is None:
        if msgtype not in SEQUENCE_STAMPED or len(data) < _CDR_HEADER + 4:
            return None
        (elements,) = struct.unpack_from(order + 'I', data, _CDR_HEADER)
        if not elements:
            return None
        offset = 4  # the first element (its header first) right after the uint32 length
    start = _CDR_HEADER + offset
    if len(data) < start + 8:
        return None
    sec, nanosec = struct.unpack_from(order + 'iI', data, start)
    return sec * 1_000_000_000 + nanosec


# ---------------------------------------------------------------------------------------
# Topic lists
# ---------------------------------------------------------------------------------------

def normalize_topic(name: str) -> str:
    name = name.strip()
    return name if name.startswith('/') else '/' + name


def known_topic_type(topic: str) -> Optional[str]:
    """The type of one of the fleet's own topics, or None if the name is not one of them."""
    topic = normalize_topic(topic)
    if topic in FLEET_TOPIC_TYPES:
        return FLEET_TOPIC_TYPES[topic]
    return VEHICLE_TOPIC_TYPES.get(_vehicle_suffix(topic))


def _vehicle_suffix(topic: str) -> str:
    """'<suffix>' of '/<vehicle>/<suffix>' (a suffix may have a '/': ground_truth/odom)."""
    return topic.strip('/').partition('/')[2]


def vehicle_topics(vehicles: Iterable[str], fleet: bool = True) -> Dict[str, str]:
    """Every topic of a mission with these vehicles (``--all-vehicle-topics``): name -> type."""
    topics: Dict[str, str] = dict(FLEET_TOPIC_TYPES) if fleet else {}
    for vehicle in vehicles:
        vehicle = vehicle.strip('/')
        for suffix, msgtype in VEHICLE_TOPIC_TYPES.items():
            topics[f'/{vehicle}/{suffix}'] = msgtype
    return topics


def parse_topic_args(items: Iterable[str]) -> Dict[str, Optional[str]]:
    """``/a`` or ``/a:pkg/msg/Type`` -> {topic: type or None}; None = known table or discovery."""
    topics: Dict[str, Optional[str]] = {}
    for item in items:
        name, _, msgtype = item.partition(':')
        name = normalize_topic(name)
        topics[name] = normalize_msgtype(msgtype) if msgtype else known_topic_type(name)
    return topics


def normalize_msgtype(msgtype: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type``."""
    parts = msgtype.strip().split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    return '/'.join(parts)


def _history_topic(topic: str) -> bool:
    """Topics whose fleet publishers keep a transient-local history for the recorder: the stepped
    state and command streams of every vehicle, /fleet/status and /clock. A reliable volatile
    reader only takes what is sent after it synchronized with the writer, which under load can be
    a few steps after it matched (the first states of a mission went missing); a transient-local
    reader is sent the writer's history instead."""
    topic = normalize_topic(topic)
    return topic in ('/fleet/status', '/clock') or _vehicle_suffix(topic) in VEHICLE_TOPIC_TYPES


def qos_for_topic(topic: str) -> QoSProfile:
    """The subscription QoS for ``topic`` before any publisher is known: latched topics transient
    local, the rest volatile; deep in every case (a stalled recorder must not lose messages).
    Topics with a publisher history (``_history_topic``) are subscribed once their publishers are
    seen, with ``adapted_qos``: transient local when every publisher offers it."""
    durability = DurabilityPolicy.TRANSIENT_LOCAL if normalize_topic(topic) in LATCHED_TOPICS \
        else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STATE_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


def adapted_qos(offered: Sequence[QoSProfile], depth: int = STATE_DEPTH) -> QoSProfile:
    """A subscription QoS compatible with every offered publisher profile (like ros2 bag)."""
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


# ---------------------------------------------------------------------------------------
# Types: typestore with fleet_msgs, Python message classes
# ---------------------------------------------------------------------------------------

def _share_dirs(package: str) -> List[Path]:
    """``share/<package>`` under every ament prefix, then the repository source tree."""
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix and (Path(prefix) / 'share' / package).is_dir():
            dirs.append(Path(prefix) / 'share' / package)
    src = Path(__file__).resolve().parents[2] / package  # src/<package> next to fleet_mission
    if src.is_dir():
        dirs.append(src)
    return dirs


def find_msg_file(msgtype: str) -> Optional[Path]:
    package, kind, name = msgtype.split('/')
    for share in _share_dirs(package):
        candidate = share / kind / f'{name}.msg'
        if candidate.is_file():
            return candidate
    return None


def _referenced_types(fielddef) -> Iterable[str]:
    """Names of the message types a rosbags field definition refers to."""
    nodetype, detail = fielddef
    if nodetype == Nodetype.NAME:
        yield detail
    elif nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        yield from _referenced_types(detail[0])


def ensure_type(typestore, msgtype: str) -> bool:
    """Register ``msgtype`` (and what it uses) from installed ``.msg`` files if missing."""
    pending, seen = [msgtype], set()
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        seen.add(name)
        if name in typestore.fielddefs:
            continue
        path = find_msg_file(name)
        if path is None:
            return False
        typs = get_types_from_msg(path.read_text(), name)
        typestore.register(typs)
        for _consts, fields in typs.values():
            for _field, fielddef in fields:
                pending.extend(_referenced_types(fielddef))
    return True


def register_package_msgs(typestore, package: str) -> List[str]:
    """Register every ``.msg`` of an installed package; returns the type names."""
    for share in _share_dirs(package):
        files = sorted((share / 'msg').glob('*.msg'))
        if files:
            typs = {}
            for path in files:
                typs.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
            typestore.register(typs)
            return sorted(typs)
    return []


def build_typestore(packages: Sequence[str] = ('fleet_msgs',)):
    """ROS 2 Jazzy standard types + the custom message packages (fleet_msgs)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for package in packages:
        if not register_package_msgs(typestore, package):
            raise FileNotFoundError(f'no .msg files of {package} found (is the workspace built '
                                    'and install/setup.bash sourced?)')
    return typestore


def message_class(msgtype: str):
    """The rclpy Python class of ``pkg/msg/Type``."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def to_bag_qos(profile: QoSProfile) -> Qos:
    """rclpy QoSProfile -> rosbags Qos (for offered_qos_profiles)."""
    def duration(value) -> QosTime:
        ns = int(getattr(value, 'nanoseconds', 0))
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    def enum(target, value):
        name = getattr(value, 'name', None)
        if name is None:  # a plain int
            return target(int(value)) if int(value) in {e.value for e in target} else target.UNKNOWN
        return target[name] if name in target.__members__ else target.UNKNOWN

    return Qos(history=enum(QosHistory, profile.history), depth=int(profile.depth),
               reliability=enum(QosReliability, profile.reliability),
               durability=enum(QosDurability, profile.durability),
               deadline=duration(profile.deadline), lifespan=duration(profile.lifespan),
               liveliness=enum(QosLiveliness, profile.liveliness),
               liveliness_lease_duration=duration(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


# ---------------------------------------------------------------------------------------
# The end of a recording, flushing (no ROS)
# ---------------------------------------------------------------------------------------

class RecorderConfigError(ValueError):
    """Recorder options that cannot work together (the CLI exits 2)."""


class RecordingEnd:
    """Decides what a recording with an end time keeps, and when it is complete.

    A message stamped after ``end_time_s`` is not written (counted per topic); one
    without a stamp always is. An end topic is done when a message stamped >= the end
    arrived on it: the publisher has reached the end, nothing earlier follows on that
    topic. ``finished``: every end topic done and ``grace_s`` without a new message
    stamped <= the end (what was still queued is in), or ``timeout_s`` after the first
    message stamped >= the end on any topic. Times are steady-clock seconds.
    """

    def __init__(self, end_time_s: float, end_topics: Sequence[str] = (),
                 grace_s: float = 0.3, timeout_s: float = 10.0):
        self.end_time_s = float(end_time_s)
        self.end_ns = int(round(self.end_time_s * 1e9))
        self.end_topics = tuple(dict.fromkeys(normalize_topic(t) for t in end_topics))
        self.grace_s, self.timeout_s = float(grace_s), float(timeout_s)
        self._pending = set(self.end_topics)
        self.dropped: Dict[str, int] = {}
        self.first_end_s: Optional[float] = None  # first message stamped >= the end
        self.complete_s: Optional[float] = None   # every end topic done
        self._last_write_s = 0.0                   # last message stamped <= the end

    def admit(self, topic: str, stamp_ns: Optional[int], now_s: float) -> bool:
        """Whether to write a message of ``topic`` stamped ``stamp_ns`` (None: no stamp)."""
        if stamp_ns is None:
            return True
        if stamp_ns >= self.end_ns:
            if self.first_end_s is None:
                self.first_end_s = now_s
            if topic in self._pending:
                self._pending.discard(topic)
                if not self._pending:
                    self.complete_s = now_s
        if stamp_ns > self.end_ns:
            self.dropped[topic] = self.dropped.get(topic, 0) + 1
            return False
        self._last_write_s = now_s
        return True

    @property
    def complete(self) -> bool:
        return self.complete_s is not None

    @property
    def missing(self) -> List[str]:
        """End topics with no message stamped >= the end yet, in the given order."""
        return [t for t in self.end_topics if t in self._pending]

    def timed_out(self, now_s: float) -> bool:
        return self.first_end_s is not None and now_s - self.first_end_s >= self.timeout_s

    def finished(self, now_s: float) -> bool:
        """The recording should be closed now (never without end topics)."""
        if not self.end_topics or self.first_end_s is None:
            return False
        if self.timed_out(now_s):
            return True
        return self.complete and now_s - max(self.complete_s, self._last_write_s) >= self.grace_s

    def custom_data(self) -> Dict[str, str]:
        """The metadata.yaml custom_data entries of the end."""
        return {'end_time_s': repr(self.end_time_s),
                'end_complete': 'true' if self.complete else 'false',
                'end_missing': ' '.join(self.missing),
                'dropped_after_end': str(sum(self.dropped.values()))}


class StreamProgress:
    """How far the recording is complete: the oldest of the newest stamps written on each topic.

    ``update`` returns the new progress [ns] when it moved (every topic has a stamp and the
    minimum grew), else None. A lockstep simulator holds its clock on it (``--progress-topics``,
    PROGRESS_TOPIC; the simulator's ``recorder_max_lag_steps``).
    """

    def __init__(self, topics: Sequence[str]):
        self._newest: Dict[str, Optional[int]] = {normalize_topic(t): None for t in topics}
        self._unseen = len(self._newest)
        self._oldest: Optional[int] = None     # the minimum once every topic has a stamp
        self._at_oldest = 0                    # topics whose newest stamp is that minimum
        self.progress_ns: Optional[int] = None

    def update(self, topic: str, stamp_ns: Optional[int]) -> Optional[int]:
        if topic not in self._newest or stamp_ns is None:
            return None
        before = self._newest[topic]
        if before is not None and stamp_ns <= before:
            return None
        self._newest[topic] = stamp_ns
        if before is None:
            self._unseen -= 1
            return None if self._unseen else self._moved(self._recount())
        if self._unseen or before != self._oldest:
            return None
        # The minimum moves only when the last topic at it moves on: one pass over the topics
        # per step, not one per message (a 200-vehicle recording has 800 progress topics).
        self._at_oldest -= 1
        return None if self._at_oldest else self._moved(self._recount())

    def _recount(self) -> int:
        self._oldest = min(self._newest.values())
        self._at_oldest = sum(1 for stamp in self._newest.values() if stamp == self._oldest)
        return self._oldest

    def _moved(self, oldest: int) -> Optional[int]:
        if self.progress_ns is not None and oldest <= self.progress_ns:
            return None
        self.progress_ns = oldest
        return oldest


def check_flush_support(writer: Writer) -> None:
    """Fail at start, not silently later: ``flush()`` needs these rosbags McapWriter internals.

    rosbags has no public flush; the recorder closes the pending chunk itself. A rosbags
    version without these attributes must be adapted to, not ignored.
    """
    storage = getattr(writer, 'storage', None)
    chunk = getattr(storage, 'chunk', None)
    needed = {'Writer.storage (open)': storage is not None,
              'McapWriter.close_chunk()': callable(getattr(storage, 'close_chunk', None)),
              'McapWriter.chunk.bio.tell()': callable(getattr(getattr(chunk, 'bio', None),
                                                              'tell', None)),
              'McapWriter.bio.write()/flush()': all(
                  callable(getattr(getattr(storage, 'bio', None), m, None))
                  for m in ('write', 'flush', 'tell'))}
    missing = [name for name, ok in needed.items() if not ok]
    if missing:
        raise RuntimeError(
            f'rosbags {importlib.metadata.version("rosbags")}: the recorder flushes MCAP chunks '
            f'through {", ".join(missing)}, which this version does not have; install the '
            'pinned rosbags (tools/constraints.txt) or adapt BagRecorder.flush to it')


# ---------------------------------------------------------------------------------------
# The node
# ---------------------------------------------------------------------------------------

class _Topic:
    __slots__ = ('name', 'msgtype', 'cls', 'qos', 'subscription', 'connection', 'count', 'warned',
                 'incompatible', 'errors', 'lost', 'offered')

    def __init__(self, name: str, msgtype: str, cls, qos: QoSProfile, offered: Optional[List[QoSProfile]] = None):
        self.name, self.msgtype, self.cls, self.qos = name, msgtype, cls, qos
        self.offered = offered     # the publishers' QoS profiles when we subscribed (None: not asked)
        self.subscription = None
        self.connection = None
        self.count = 0
        self.warned = False
        self.incompatible = False  # a publisher offers a QoS our subscription cannot match
        self.errors = 0
        self.lost = 0              # messages DDS reports lost to this reader (message_lost event)


def publishers_qos(seen: Optional[List[QoSProfile]], matched: int, ask: Callable[[], List[QoSProfile]]):
    """The QoS profiles a topic's publishers offer, for the bag: those seen when subscribing while
    as many publishers are matched as were seen, else ``ask()`` the graph now. Asking walks every
    endpoint of the graph (about 1 ms a topic with 200 vehicles, at each topic's first message)."""
    if seen and matched == len(seen):
        return seen
    return ask()


def _checked_recorded(wanted: Mapping[str, Optional[str]], record_all: bool,
                      names: Sequence[str], what: str) -> tuple:
    """``names`` normalized; each must be one of the recorded topics (any with record_all)."""
    names = tuple(dict.fromkeys(normalize_topic(n) for n in names))
    unrecorded = [n for n in names if n not in wanted and not record_all]
    if unrecorded:
        raise RecorderConfigError(f'{what} {" ".join(unrecorded)} not recorded: add it to the '
                                  'recorded topics')
    return names


def _make_end(wanted: Mapping[str, Optional[str]], record_all: bool,
              end_time_s: Optional[float], end_topics: Sequence[str], grace_s: float,
              timeout_s: float) -> Optional[RecordingEnd]:
    if end_time_s is None:
        if end_topics:
            raise RecorderConfigError('end topics need an end time')
        return None
    end_topics = _checked_recorded(wanted, record_all, end_topics, 'end topic')
    unstamped = [n for n in end_topics if wanted.get(n) and wanted[n] not in STAMP_OFFSETS
                 and wanted[n] not in SEQUENCE_STAMPED]
    if unstamped:
        raise RecorderConfigError(f'end topic {" ".join(unstamped)}: its type has no stamp the '
                                  'recorder can read (see STAMP_OFFSETS)')
    if grace_s < 0 or timeout_s <= 0:
        raise RecorderConfigError('the end grace must be >= 0 s and the end timeout > 0 s')
    return RecordingEnd(end_time_s, end_topics, grace_s, timeout_s)


class BagRecorder(Node):
    """Subscribe raw to topics and write every message into a rosbag2/MCAP bag.

    ``topics``: topic names (types from the fleet table or graph discovery), or a
    mapping name -> type (None = table or discovery). ``record_all`` also records every
    topic that appears in the graph. The graph is re-checked every
    ``discovery_period_s`` for topics whose publishers appear later.

    ``end_time_s``: nothing stamped later is written; with ``end_topics`` the recording
    ends by itself (see RecordingEnd; the owner closes it once ``end_finished``).
    ``ready_topics``: announce on READY_TOPIC once each has a matched publisher
    (None: no announcement; empty: announce at once).
    ``log_time``: ``wall`` or ``sim`` (see Timeline). ``live``: an object whose
    ``log(topic, msgtype, msgdef, data, log_time_ns)`` is handed every written message (the
    Foxglove live view, fleet_mission.live_view); None: nothing is streamed.
    """

    def __init__(self, output_dir: Union[str, Path],
                 topics: Union[Sequence[str], Mapping[str, Optional[str]]] = (), *,
                 record_all: bool = False, discover: bool = True,
                 discovery_period_s: float = 0.5, flush_period_s: float = 1.0, compression: str = 'zstd',
                 typestore=None, custom_data: Optional[Mapping[str, str]] = None,
                 end_time_s: Optional[float] = None, end_topics: Sequence[str] = (),
                 end_grace_s: float = 0.3, end_timeout_s: float = 10.0,
                 ready_topics: Optional[Sequence[str]] = None, log_time: str = 'wall',
                 progress_topics: Sequence[str] = (),
                 live=None, node_name: str = NODE_NAME, **node_kwargs):
        if isinstance(topics, Mapping):
            wanted = {normalize_topic(k): (normalize_msgtype(v) if v else known_topic_type(k))
                      for k, v in topics.items()}
        else:
            wanted = parse_topic_args(topics)
        self._end = _make_end(wanted, record_all, end_time_s, end_topics, end_grace_s,
                              end_timeout_s)
        self._timeline = Timeline(log_time)
        self._live = live
        self._ready_topics = _checked_recorded(wanted, record_all, ready_topics or (),
                                               'ready topic')
        progress_topics = _checked_recorded(wanted, record_all, progress_topics, 'progress topic')
        self._progress = StreamProgress(progress_topics) if progress_topics else None
        super().__init__(node_name, **node_kwargs)
        if self._progress is not None:
            from rosgraph_msgs.msg import Clock as ClockMsg
            from fleet_common.qos import PROGRESS_QOS
            self._progress_pub = self.create_publisher(ClockMsg, PROGRESS_TOPIC, PROGRESS_QOS)
        self.output_dir = Path(output_dir)
        self._wanted: Dict[str, Optional[str]] = wanted
        self._record_all = record_all
        self._discover = discover or record_all
        self._typestore = typestore if typestore is not None else build_typestore()
        self._topics: Dict[str, _Topic] = {}
        self._failed: Dict[str, str] = {}  # topic -> reason it cannot be recorded
        self._closed = False
        self._since_flush = 0
        self._written = 0
        self._flush_errors = 0
        if compression not in COMPRESSIONS:
            raise RecorderConfigError(f'compression {compression!r} is not one of {", ".join(COMPRESSIONS)}')
        self._compression = compression
        self._writer = self._open_writer(custom_data or {})

        self._ready_sent = ready_topics is None  # nothing to announce
        if not self._ready_sent:
            self._create_ready_announcement()
        for name, msgtype in wanted.items():
            # History topics wait for their publishers (discovery), to match their durability.
            if msgtype and not (self._discover and _history_topic(name)):
                self._subscribe(name, msgtype, qos_for_topic(name))
        # The timer also re-subscribes topics whose publishers offer an incompatible QoS.
        self._discovery_timer = self.create_timer(discovery_period_s, self.discover_topics)
        self.discover_topics()
        self._flush_timer = self.create_timer(flush_period_s, self.flush)
        missing = [n for n in wanted if n not in self._topics and n not in self._failed]
        self.get_logger().info(
            f'recording {len(self._topics)} topics into {self.output_dir}'
            + (f'; waiting for {len(missing)} to appear: {" ".join(missing)}' if missing else ''))

    def _open_writer(self, custom_data: Mapping[str, str]) -> Writer:
        """Open the bag; its custom_data also goes into the MCAP at once (for recover_bag)."""
        writer = Writer(self.output_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        if self._compression == 'zstd':     # MCAP chunk compression, as ros2 bag's zstd_fast preset
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        custom = {**{str(k): str(v) for k, v in custom_data.items()},
                  'recorder': 'fleet_mission.recorder', 'log_time': self._timeline.mode}
        for key, value in custom.items():
            writer.set_custom_data(key, value)
        writer.open()
        try:
            check_flush_support(writer)
            self._messages = MessageWriter(writer)
        except RuntimeError:   # MessageWriterError too: internals this rosbags lacks
            writer.abort()
            raise
        writer.storage.bio.write(custom_data_record(custom))
        return writer

    # -- end and ready ------------------------------------------------------------------

    @property
    def end_complete(self) -> bool:
        """Every end topic has had a message stamped >= the end time."""
        return self._end is not None and self._end.complete

    @property
    def end_missing(self) -> List[str]:
        """End topics still without a message stamped >= the end time."""
        return self._end.missing if self._end is not None else []

    @property
    def end_finished(self) -> bool:
        """The recording is over (complete and drained, or timed out): close it now."""
        return self._end is not None and self._end.finished(time.monotonic())

    @property
    def dropped_after_end(self) -> Dict[str, int]:
        """Messages stamped after the end time, not written: topic -> count."""
        return dict(self._end.dropped) if self._end is not None else {}

    @property
    def ready_sent(self) -> bool:
        """The ready announcement has been published (True when none was asked for)."""
        return self._ready_sent

    def _create_ready_announcement(self) -> None:
        from std_msgs.msg import String
        self._ready_msg = String
        self._ready_pub = self.create_publisher(String, READY_TOPIC, ready_qos())
        self._ready_timer = self.create_timer(
            CHECK_PERIOD_S, self.check_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def check_ready(self) -> None:
        """Announce once every ready topic has a matched publisher (steady timer, discovery)."""
        if self._ready_sent or self._closed:
            return
        for name in self._ready_topics:
            topic = self._topics.get(name)
            if topic is None or topic.subscription.get_publisher_count() < 1:
                return
        text = f'ready: {len(self._ready_topics)} topics'
        self._ready_pub.publish(self._ready_msg(data=text))
        self._ready_sent = True
        self._ready_timer.cancel()
        self.get_logger().info(text)

    # -- subscriptions ------------------------------------------------------------------

    @property
    def topics(self) -> Dict[str, str]:
        """Subscribed topics: name -> type."""
        return {name: t.msgtype for name, t in self._topics.items()}

    @property
    def messages_lost(self) -> Dict[str, int]:
        """Messages DDS reported lost per topic (topics with none left out)."""
        return {name: t.lost for name, t in self._topics.items() if t.lost}

    @property
    def message_counts(self) -> Dict[str, int]:
        return {name: t.count for name, t in self._topics.items()}

    def _subscribe(self, name: str, msgtype: str, qos: QoSProfile,
                   offered: Optional[List[QoSProfile]] = None) -> bool:
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as err:
            self._fail(name, f'no Python message class for {msgtype}: {err}')
            return False
        try:
            if not ensure_type(self._typestore, msgtype):
                self._fail(name, f'no message definition (.msg) found for {msgtype}')
                return False
            self._typestore.generate_msgdef(msgtype, ros_version=2)
        except Exception as err:  # malformed definition
            self._fail(name, f'cannot load the definition of {msgtype}: {err}')
            return False
        if (self._end is not None and name in self._end.end_topics
                and msgtype not in STAMP_OFFSETS and msgtype not in SEQUENCE_STAMPED):
            self.get_logger().error(f'end topic {name}: {msgtype} has no stamp the recorder can '
                                    'read; the end cannot complete')
        topic = _Topic(name, msgtype, cls, qos, offered)
        self._create_subscription(topic)
        self._topics[name] = topic
        self.get_logger().debug(f'subscribed to {name} [{msgtype}]')
        return True

    def _create_subscription(self, topic: _Topic) -> None:
        def on_incompatible(_status, _t=topic):
            _t.incompatible = True  # handled by the discovery timer (re-subscribe)

        topic.subscription = self.create_subscription(
            topic.cls, topic.name, lambda data, _t=topic: self._on_message(_t, data), topic.qos,
            raw=True, event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=on_incompatible,
                message_lost=lambda info, _t=topic: self._on_lost(_t, info.total_count_change)))

    def _on_lost(self, topic: _Topic, count: int) -> None:
        """DDS says messages of this topic were sent but never reached us: count and say so."""
        if topic.lost == 0:
            self.get_logger().warning(f'{topic.name}: {count} message(s) lost before they reached the '
                                      'recorder (counted in metadata.yaml custom_data messages_lost)')
        topic.lost += count

    def _adapt_subscription(self, topic: _Topic) -> None:
        """Re-subscribe with a QoS every current publisher is compatible with."""
        topic.incompatible = False
        offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic.name)]
        qos = adapted_qos(offered, depth=topic.qos.depth)
        if (qos.reliability, qos.durability) == (topic.qos.reliability, topic.qos.durability):
            return
        self.get_logger().warning(
            f'{topic.name}: publishers offer an incompatible QoS; re-subscribing '
            f'{qos.reliability.name.lower()}/{qos.durability.name.lower()}')
        self.destroy_subscription(topic.subscription)
        topic.qos, topic.offered = qos, None      # the bag's QoS: asked at the first message
        self._create_subscription(topic)

    def _fail(self, name: str, reason: str) -> None:
        if self._failed.get(name) != reason:
            self.get_logger().error(f'cannot record {name}: {reason}')
        self._failed[name] = reason

    def discover_topics(self) -> None:
        """Subscribe to wanted (or, with record_all, any) topics now present in the graph."""
        if self._closed:
            return
        try:
            for topic in list(self._topics.values()):
                if topic.incompatible:
                    self._adapt_subscription(topic)
            if not self._discover:
                return
            if not self._record_all and all(n in self._topics or n in self._failed for n in self._wanted):
                self.check_ready()    # every wanted topic is subscribed: no graph walk (7 ms with 200 vehicles)
                return
            graph = self.get_topic_names_and_types()
        except Exception as err:  # context shutting down
            self.get_logger().debug(f'graph look-up failed: {err}')
            return
        for name, types in graph:
            wanted = name in self._wanted
            if not wanted and not (self._record_all and name not in IGNORED_BY_ALL):
                continue
            if name in self._failed or not types:
                continue
            if name in self._topics:
                topic = self._topics[name]
                if topic.msgtype not in types and not topic.warned:
                    topic.warned = True
                    self.get_logger().warning(
                        f'{name}: recording it as {topic.msgtype} but the graph has {types}')
                continue
            if len(types) > 1:
                self.get_logger().warning(f'{name} has several types {types}; recording {types[0]}')
            msgtype = types[0]
            offered = None
            if name in LATCHED_TOPICS:
                qos = qos_for_topic(name)
            else:
                offered = [info.qos_profile for info in self.get_publishers_info_by_topic(name)]
                qos = adapted_qos(offered)
            self._subscribe(name, msgtype, qos, offered)
        self.check_ready()

    # -- writing ------------------------------------------------------------------------

    def _offered_qos(self, topic: _Topic) -> List[Qos]:
        def ask():
            return [info.qos_profile for info in self.get_publishers_info_by_topic(topic.name)]
        try:
            offered = publishers_qos(topic.offered, topic.subscription.get_publisher_count(), ask)
        except Exception:
            offered = []
        return [to_bag_qos(qos) for qos in offered] or [to_bag_qos(topic.qos)]

    def _add_connection(self, topic: _Topic) -> None:
        topic.connection = self._messages.add_connection(topic.name, topic.msgtype, self._typestore,
                                                         self._offered_qos(topic))

    def _on_message(self, topic: _Topic, data: bytes) -> None:
        wall_ns = time.time_ns()
        if self._closed:
            return
        stamp_ns = message_stamp_ns(topic.msgtype, data)
        if self._end is not None and not self._end.admit(topic.name, stamp_ns, time.monotonic()):
            return  # stamped after the end time
        log_ns = self._timeline.log_time(stamp_ns, wall_ns, topic.msgtype == CLOCK_TYPE)
        try:
            if topic.connection is None:  # created at the first message: publishers are known
                self._add_connection(topic)
            self._messages.write(topic.connection, log_ns, data)
        except Exception as err:  # one bad message must not end the recording
            topic.errors += 1
            if topic.errors == 1:
                self.get_logger().error(f'{topic.name}: cannot write a message: {err}')
            return
        topic.count += 1
        self._written += 1
        self._since_flush += 1
        if self._progress is not None:
            self._report_progress(topic.name, stamp_ns)
        if self._live is not None:
            self._stream(topic, data, log_ns)

    def _report_progress(self, name: str, stamp_ns: Optional[int]) -> None:
        progress_ns = self._progress.update(name, stamp_ns)
        if progress_ns is not None:
            self._progress_pub.publish(clock_cdr(progress_ns))

    def _stream(self, topic: _Topic, data: bytes, log_ns: int) -> None:
        """Hand a written message to the live view; a failing live view is dropped, the bag goes on."""
        try:
            self._live.log(topic.name, topic.msgtype, topic.connection.msgdef.data, data, log_ns)
        except Exception as err:  # noqa: BLE001 - whatever the server raises, the recording must go on
            self.get_logger().error(f'live view stopped ({type(err).__name__}: {err}); recording goes on')
            self._live = None

    def flush(self) -> None:
        """Push the pending MCAP chunk to disk: a SIGKILL then costs one flush period at most.

        Uses the McapWriter internals check_flush_support verified at start; anything but
        an OS error (disk full) propagates and ends the recorder with the bag closed.
        """
        if self._closed or not self._since_flush:
            return
        storage = self._writer.storage
        try:
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        except OSError as err:  # keep recording into memory; the next flush retries
            self._flush_errors += 1
            self.get_logger().error(f'flush failed ({self._flush_errors} so far): {err}')
            return
        self._since_flush = 0
        self.get_logger().debug(f'flushed: {self._written} messages on disk '
                                f'({storage.bio.tell()} bytes)')

    def close(self) -> None:
        """Finish the bag: index, summary and metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        for topic in self._topics.values():
            if topic.connection is None:  # subscribed but silent: still listed in the bag
                try:
                    self._add_connection(topic)
                except Exception as err:
                    self.get_logger().warning(f'{topic.name}: {err}')
        for key, value in self._timeline.custom_data().items():
            self._writer.set_custom_data(key, value)
        self._writer.set_custom_data('messages_lost', str(sum(t.lost for t in self._topics.values())))
        if self._end is not None:
            for key, value in self._end.custom_data().items():
                self._writer.set_custom_data(key, value)
            self._log_end()
        self._writer.close()
        total = sum(t.count for t in self._topics.values())
        self.get_logger().info(f'bag closed: {total} messages on {len(self._topics)} topics '
                               f'in {self.output_dir}')

    def _log_end(self) -> None:
        end = self._end
        if end.end_topics and not end.complete:
            why = (f'{end.timeout_s:g} s after the first message at the end'
                   if end.timed_out(time.monotonic()) else 'closed before the end')
            self.get_logger().warning(
                f'end {end.end_time_s:g} s incomplete ({why}): no message stamped >= the end on '
                + ' '.join(end.missing))
        if end.dropped:
            self.get_logger().info(
                f'{sum(end.dropped.values())} messages stamped after {end.end_time_s:g} s not '
                'recorded: ' + ', '.join(f'{t} {n}' for t, n in sorted(end.dropped.items())))

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


# ---------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------

def parse_command_line(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='python -m fleet_mission.recorder',
        description='Record ROS 2 topics into a rosbag2 bag (MCAP) with raw subscriptions.')
    parser.add_argument('--out', '-o', help='bag directory to create (must not exist)')
    parser.add_argument('--recover', metavar='DIR',
                        help="make a killed recorder's bag readable (see bag_recovery), then exit")
    parser.add_argument('--topics', nargs='*', default=[], metavar='TOPIC[:TYPE]',
                        help='topics to record; the type is optional (fleet topics are known, '
                             'others are discovered from the graph)')
    parser.add_argument('--all-vehicle-topics', nargs='*', default=None, metavar='VEHICLE',
                        help='record every fleet topic and the topics of these vehicles')
    parser.add_argument('--all', action='store_true', dest='record_all',
                        help='also record every topic that appears in the graph')
    parser.add_argument('--no-discovery', action='store_true',
                        help='only record topics whose type is known (no graph look-ups)')
    parser.add_argument('--meta', nargs='*', default=[], metavar='KEY=VALUE',
                        help="custom_data stored in the bag's metadata.yaml")
    parser.add_argument('--executor', choices=['single', 'events'], default='events',
                        help="rclpy executor; 'events' (rclpy.experimental.EventsExecutor) costs "
                             'less CPU per message')
    parser.add_argument('--compression', choices=COMPRESSIONS, default='zstd',
                        help='MCAP chunk compression (default zstd; readers decompress it transparently)')
    parser.add_argument('--flush-period', type=float, default=1.0, metavar='S',
                        help='push MCAP chunks to disk every S wall seconds (default 1)')
    _add_end_and_ready_options(parser)
    parser.add_argument('--log-time', choices=LOG_TIMES, default='wall',
                        help="log time of each message: 'wall' (receive time, the default) or "
                             "'sim' (its header stamp; lockstep missions)")
    parser.add_argument('--foxglove', type=int, default=None, metavar='PORT',
                        help='also stream every recorded message to a Foxglove WebSocket server '
                             'on this port (fleet_mission.live_view)')
    parser.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                        help='address the Foxglove server listens on (default 127.0.0.1)')
    parser.add_argument('--log-level', default=None, choices=['debug', 'info', 'warn', 'error'],
                        help='default: info on a terminal, warn otherwise')
    args = parser.parse_args(list(argv))
    if args.recover is not None:
        return args
    if args.out is None:
        parser.error('give --out DIR (or --recover DIR)')
    if not args.topics and args.all_vehicle_topics is None and not args.record_all:
        parser.error('nothing to record: give --topics, --all-vehicle-topics or --all')
    if args.end_topics and args.end_time is None:
        parser.error('--end-topics needs --end-time')
    for item in args.meta:
        if '=' not in item:
            parser.error(f'--meta {item!r}: expected KEY=VALUE')
    return args


def _add_end_and_ready_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--end-time', type=float, default=None, metavar='S',
                        help='sim time [s] of the end: nothing stamped later is recorded')
    parser.add_argument('--end-topics', nargs='+', default=[], metavar='TOPIC',
                        help='end by itself once each of these had a message stamped >= '
                             '--end-time (and nothing new came for --end-grace)')
    parser.add_argument('--end-grace', type=float, default=0.3, metavar='S',
                        help='wall seconds without a new message before closing (default 0.3)')
    parser.add_argument('--end-timeout', type=float, default=10.0, metavar='W',
                        help='close anyway W wall seconds after the first message at the end, '
                             'naming the end topics still missing (default 10)')
    parser.add_argument('--ready-topics', nargs='*', default=None, metavar='TOPIC',
                        help=f'publish once on {READY_TOPIC} (latched) when each of these has a '
                             'matched publisher')
    parser.add_argument('--progress-topics', nargs='+', default=[], metavar='TOPIC',
                        help=f'publish on {PROGRESS_TOPIC} the stamp up to which each of these is '
                             'recorded (a lockstep simulator with recorder_max_lag_steps waits for it)')


def main(argv: Optional[Sequence[str]] = None) -> int:
    from rclpy.logging import LoggingSeverity, set_logger_level
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    full_argv = list(sys.argv if argv is None else ['recorder', *argv])
    args = parse_command_line(remove_ros_args(full_argv)[1:])
    if args.recover is not None:
        return _recover_main(args.recover)
    if Path(args.out).exists():
        print(f'recorder: {args.out} exists already; a bag directory must be new', file=sys.stderr)
        return 2

    stop = {'signal': None}

    def request_stop(signum, _frame):
        stop['signal'] = signum

    # Our own handlers: a signal only ends the spin loop, it never interrupts a write.
    rclpy.init(args=full_argv, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, request_stop)
                for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    recorder = live = None
    code = 0
    try:
        level = args.log_level or ('info' if sys.stderr.isatty() else 'warn')
        set_logger_level(NODE_NAME, getattr(LoggingSeverity, level.upper()))
        recorder, live = recorder_from_args(args)
        _spin_until_done(recorder, args.executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RecorderConfigError, LiveViewError, TimelineError) as err:
        print(f'recorder: {err}', file=sys.stderr)
        code = 2
    except Exception as err:
        print(f'recorder: {type(err).__name__}: {err}', file=sys.stderr)
        code = 1
    finally:
        if recorder is not None:
            try:
                recorder.destroy_node()
            except Exception as err:
                print(f'recorder: could not close the bag cleanly: {err}', file=sys.stderr)
                code = 1
        if live is not None and not live.close():
            print('recorder: the live view did not stop (a client stopped reading); the bag is complete',
                  file=sys.stderr)
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


def recorder_from_args(args: argparse.Namespace, node_class: type = None, **node_kwargs
                       ) -> Tuple[BagRecorder, object]:
    """The recorder of a parsed command line (``parse_command_line``) and its live view (None
    without ``--foxglove``); rclpy must be initialized. fleet_container hosts one this way, with
    ``node_class`` a subclass of BagRecorder (its in-process form)."""
    topics: Dict[str, Optional[str]] = {}
    if args.all_vehicle_topics is not None:
        topics.update(vehicle_topics(args.all_vehicle_topics))
    topics.update(parse_topic_args(args.topics))
    typestore = build_typestore()
    live = _start_live_view(args, typestore, topics)
    try:
        return _recorder_from_args(args, Path(args.out), topics, live, typestore,
                                   node_class or BagRecorder, **node_kwargs), live
    except BaseException:
        if live is not None:
            live.close()
        raise


def _recorder_from_args(args: argparse.Namespace, out: Path, topics, live, typestore, node_class,
                        **node_kwargs) -> BagRecorder:
    return node_class(out, topics, record_all=args.record_all, typestore=typestore,
                      discover=not args.no_discovery, flush_period_s=args.flush_period,
                      compression=args.compression,
                      custom_data=dict(item.split('=', 1) for item in args.meta),
                      end_time_s=args.end_time, end_topics=args.end_topics,
                      end_grace_s=args.end_grace, end_timeout_s=args.end_timeout,
                      ready_topics=args.ready_topics, log_time=args.log_time,
                      progress_topics=args.progress_topics, live=live, **node_kwargs)


def _start_live_view(args: argparse.Namespace, typestore, topics: Mapping[str, Optional[str]]):
    """The Foxglove server of ``--foxglove PORT`` (None without), printing where to connect; the
    channels of the topics whose type is known exist from the start (live_view.LiveView)."""
    if args.foxglove is None:
        return None
    from .live_view import LiveView
    live = LiveView(args.foxglove, host=args.foxglove_host, latched=LATCHED_TOPICS,
                    channels=_known_channels(typestore, topics))
    print(f'recorder: live view on {live.url} (Foxglove: Open connection, Foxglove WebSocket)',
          file=sys.stderr, flush=True)
    return live


def _known_channels(typestore, topics: Mapping[str, Optional[str]]) -> Dict[str, tuple]:
    """topic -> (type, message definition as the bag stores it) for the topics of known type."""
    channels = {}
    for name, msgtype in topics.items():
        try:
            if msgtype and ensure_type(typestore, msgtype):
                channels[normalize_topic(name)] = (msgtype, typestore.generate_msgdef(msgtype, ros_version=2)[0])
        except Exception:  # noqa: BLE001 - a type the live view cannot describe gets its channel later
            continue
    return channels


def _spin_until_done(recorder: BagRecorder, executor_kind: str, stop: dict) -> None:
    """Spin until a signal, the end of the recording (with an end), or rclpy shutdown."""
    if executor_kind == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor(context=recorder.context)
    else:
        executor = SingleThreadedExecutor(context=recorder.context)
    executor.add_node(recorder)
    spin_until(executor, lambda: stop['signal'] is not None or recorder.end_finished
               or not rclpy.ok(context=recorder.context))
    if stop['signal'] is not None:
        recorder.get_logger().info(f'{signal.Signals(stop["signal"]).name}: closing the bag')
    elif recorder.end_finished:
        recorder.get_logger().info('end reached' if recorder.end_complete else
                                   'end timed out: closing the bag')


def _recover_main(bag_dir: str) -> int:
    try:
        result = recover_bag(bag_dir)
    except (RecoveryError, OSError) as err:
        print(f'recorder: cannot recover {bag_dir}: {err}', file=sys.stderr)
        return 1
    print(f"recovered {result['messages']} messages on {len(result['topics'])} topics into "
          f"{result['mcap']} ({result['lost_bytes']} bytes after the last complete chunk lost; "
          f"original kept as {result['original']})")
    return 0


if __name__ == '__main__':
    sys.exit(main())
