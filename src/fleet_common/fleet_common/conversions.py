"""Every message <-> numpy conversion of the suite, in one place.

Nodes stay thin: message -> arrays (here) -> ROS-free core -> arrays -> message (here).
Conventions (see README "Frames"):
- world frame ``world_ned`` (north, east, down), body frame ``<vehicle>/base_link_frd``;
- quaternions as numpy arrays are ``[w, x, y, z]`` (body -> world); ROS messages store x, y, z, w;
- nav_msgs/Odometry: pose in ``world_ned``, twist ground-referenced in the body frame
  (REP-105: twist is expressed in child_frame_id);
- water velocity: geometry_msgs/TwistStamped in the body frame, velocity relative to the water;
- wrench command: geometry_msgs/WrenchStamped in the body frame: force.x thrust [N],
  torque.y pitch moment, torque.z yaw moment [N m] (force.y/z carry the fins' side forces
  the controller expects, for information; roll torque is unactuated and must be 0);
- hand acceleration command mu: geometry_msgs/AccelStamped, linear in ``world_ned``;
- transforms: tf2_msgs/TFMessage, ``world_ned`` -> ``<vehicle>/base_link_frd`` (the odometry pose)
  on /tf, the fixed frames (``map`` ENU, the FLU bodies) on /tf_static (fleet_common.frames).

The state and command streams (odometry, water velocity, mu, wrench) also have a serialized
form (``*_from_cdr`` / ``*Encoder``; /tf too): the nodes subscribe raw and publish bytes, which halves the
CPU per message (see fleet_common.cdr). Both forms carry the same standard message.
"""
from __future__ import annotations

import struct
from typing import List, Sequence, Tuple

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry

from fleet_msgs.msg import ObstacleTrack, ObstacleTrackArray
from rclpy.serialization import deserialize_message, serialize_message

from .cdr import ENCAPSULATION_LE, CdrError, StampedEncoder, StampedSequenceEncoder, decode_stamped
from .frames import MAP_FRAME, Q_FRD_FLU, Q_MAP_WORLD_NED, WORLD_FRAME, body_frame, body_frame_flu

# Obstacle rows: [x, y, z, vx, vy, vz, radius, avoidance_radius] in world_ned, SI units.
OBSTACLE_COLUMNS = ('x_ned', 'y_ned', 'z_ned', 'vx_ned', 'vy_ned', 'vz_ned',
                    'radius_m', 'avoidance_radius_m')


# ------------------------------------------------------------------ time
def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(t_ns: int) -> Time:
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


_CLOCK = struct.Struct('<4siI')


def clock_cdr(t_ns: int) -> bytes:
    """rosgraph_msgs/Clock at ``t_ns``, serialized (the encapsulation, int32 sec, uint32 nanosec):
    the simulator sends one per step, and rclpy's serializer costs ~20 us of it."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return _CLOCK.pack(ENCAPSULATION_LE, sec, nanosec)


def clock_from_cdr(data: bytes) -> int:
    """The time of a serialized rosgraph_msgs/Clock [ns]; CdrError for bytes that are not one."""
    if len(data) < _CLOCK.size or bytes(data[:2]) not in _PLAIN_CDR:
        raise CdrError(f'not a plain-CDR rosgraph_msgs/Clock ({len(data)} bytes, encapsulation '
                       f'{bytes(data[:2]).hex() or "none"})')
    sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


# ------------------------------------------------------------------ odometry
def odometry_to_arrays(msg: Odometry) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """-> eta_ned (3,), q_ned_body [w,x,y,z] (4,), nu_body (3,) ground-referenced, omega_body (3,)."""
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    v = msg.twist.twist.linear
    w = msg.twist.twist.angular
    return (np.array((p.x, p.y, p.z)), np.array((q.w, q.x, q.y, q.z)),
            np.array((v.x, v.y, v.z)), np.array((w.x, w.y, w.z)))


def arrays_to_odometry(vehicle: str, t_ns: int, eta_ned, q_ned_body, nu_body, omega_body,
                       msg: Odometry = None) -> Odometry:
    msg = Odometry() if msg is None else msg
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = body_frame(vehicle)
    pose = msg.pose.pose
    pose.position.x, pose.position.y, pose.position.z = (float(c) for c in eta_ned)
    (pose.orientation.w, pose.orientation.x,
     pose.orientation.y, pose.orientation.z) = (float(c) for c in q_ned_body)
    twist = msg.twist.twist
    twist.linear.x, twist.linear.y, twist.linear.z = (float(c) for c in nu_body)
    twist.angular.x, twist.angular.y, twist.angular.z = (float(c) for c in omega_body)
    return msg


# ------------------------------------------------------------------ water velocity (DVL water track)
def twist_to_arrays(msg: TwistStamped) -> Tuple[np.ndarray, np.ndarray]:
    """-> nu_r_body (3,) velocity relative to water, omega_body (3,)."""
    v = msg.twist.linear
    w = msg.twist.angular
    return np.array((v.x, v.y, v.z)), np.array((w.x, w.y, w.z))


def arrays_to_twist(vehicle: str, t_ns: int, nu_r_body, omega_body,
                    msg: TwistStamped = None) -> TwistStamped:
    msg = TwistStamped() if msg is None else msg
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = body_frame(vehicle)
    msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(c) for c in nu_r_body)
    msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z = (float(c) for c in omega_body)
    return msg


# ------------------------------------------------------------------ wrench command
def wrench_to_arrays(msg: WrenchStamped) -> Tuple[np.ndarray, np.ndarray]:
    """-> force_body (3,), torque_body (3,)."""
    f = msg.wrench.force
    t = msg.wrench.torque
    return np.array((f.x, f.y, f.z)), np.array((t.x, t.y, t.z))


def tau_from_wrench(force_body, torque_body) -> np.ndarray:
    """The three actuated inputs [thrust_n, pitch_moment_nm, yaw_moment_nm]."""
    return np.array((force_body[0], torque_body[1], torque_body[2]))


def arrays_to_wrench(vehicle: str, t_ns: int, tau, side_force_body=(0.0, 0.0),
                     msg: WrenchStamped = None) -> WrenchStamped:
    """tau = [thrust_n, pitch_moment_nm, yaw_moment_nm] -> WrenchStamped in the body frame."""
    msg = WrenchStamped() if msg is None else msg
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = body_frame(vehicle)
    msg.wrench.force.x = float(tau[0])
    msg.wrench.force.y = float(side_force_body[0])
    msg.wrench.force.z = float(side_force_body[1])
    msg.wrench.torque.x = 0.0
    msg.wrench.torque.y = float(tau[1])
    msg.wrench.torque.z = float(tau[2])
    return msg


# ------------------------------------------------------------------ hand acceleration command
def accel_to_array(msg: AccelStamped) -> np.ndarray:
    a = msg.accel.linear
    return np.array((a.x, a.y, a.z))


def array_to_accel(t_ns: int, mu_ned, msg: AccelStamped = None) -> AccelStamped:
    msg = AccelStamped() if msg is None else msg
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.accel.linear.x, msg.accel.linear.y, msg.accel.linear.z = (float(c) for c in mu_ned)
    msg.accel.angular.x = msg.accel.angular.y = msg.accel.angular.z = 0.0
    return msg


# ------------------------------------------------------------------ serialized (raw) form
# Float64 runs in field order: Odometry = pose.position 3, pose.orientation (x, y, z, w) 4,
# pose.covariance 36, twist.linear 3, twist.angular 3, twist.covariance 36; the three stamped
# vector types = two Vector3 (linear/angular, force/torque).
ODOMETRY_DOUBLES = 85
_POSITION, _QUATERNION_XYZW, _LINEAR, _ANGULAR = slice(0, 3), slice(3, 7), slice(43, 46), slice(46, 49)
_PLAIN_CDR = (b'\x00\x00', b'\x00\x01')


def _decode(data: bytes, msg_type, n_strings: int, n_doubles: int):
    """Plain CDR -> (t_ns, strings, doubles); raises CdrError for bytes that are not a well-formed
    message. Another encapsulation (e.g. XCDR2 from some middleware) is re-encoded by rclpy first."""
    if bytes(data[:2]) not in _PLAIN_CDR:
        try:
            data = serialize_message(deserialize_message(bytes(data), msg_type))
        except Exception as err:  # noqa: BLE001 - the deserializer raises plain RuntimeErrors
            raise CdrError(f'cannot deserialize {msg_type.__name__}: {err}') from None
    return decode_stamped(data, n_strings, n_doubles)


def odometry_from_cdr(data: bytes):
    """Serialized nav_msgs/Odometry -> (t_ns, frame_id, child_frame_id, eta_ned, q_ned_body [w,x,y,z],
    nu_body, omega_body); raises CdrError if malformed. Arrays are fresh copies."""
    t_ns, strings, values = _decode(data, Odometry, 2, ODOMETRY_DOUBLES)
    q_xyzw = values[_QUATERNION_XYZW]
    return (t_ns, strings[0].decode('utf-8', 'replace'), strings[1].decode('utf-8', 'replace'),
            values[_POSITION].copy(), np.array((q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2])),
            values[_LINEAR].copy(), values[_ANGULAR].copy())


def _vector_pair_from_cdr(data: bytes, msg_type):
    t_ns, strings, values = _decode(data, msg_type, 1, 6)
    return t_ns, strings[0].decode('utf-8', 'replace'), values[:3].copy(), values[3:].copy()


def twist_from_cdr(data: bytes):
    """Serialized TwistStamped -> (t_ns, frame_id, linear (3,), angular (3,))."""
    return _vector_pair_from_cdr(data, TwistStamped)


def accel_from_cdr(data: bytes):
    """Serialized AccelStamped -> (t_ns, frame_id, linear (3,), angular (3,))."""
    return _vector_pair_from_cdr(data, AccelStamped)


def wrench_from_cdr(data: bytes):
    """Serialized WrenchStamped -> (t_ns, frame_id, force (3,), torque (3,))."""
    return _vector_pair_from_cdr(data, WrenchStamped)


class OdometryEncoder:
    """One vehicle's nav_msgs/Odometry as bytes (frames fixed, covariances zero = not estimated)."""

    def __init__(self, vehicle: str):
        self._encoder = StampedEncoder((WORLD_FRAME, body_frame(vehicle)), ODOMETRY_DOUBLES)
        self._values = np.zeros(ODOMETRY_DOUBLES)

    def encode(self, t_ns: int, eta_ned, q_ned_body, nu_body, omega_body) -> bytes:
        values = self._values
        values[_POSITION] = eta_ned
        values[3:6] = q_ned_body[1:]
        values[6] = q_ned_body[0]
        values[_LINEAR] = nu_body
        values[_ANGULAR] = omega_body
        return self._encoder.encode(t_ns, values)


class VectorPairEncoder:
    """TwistStamped / AccelStamped / WrenchStamped as bytes, in the frame given."""

    def __init__(self, frame_id: str):
        self._encoder = StampedEncoder((frame_id,), 6)
        self._values = np.zeros(6)

    def encode(self, t_ns: int, first, second=(0.0, 0.0, 0.0)) -> bytes:
        self._values[:3] = first
        self._values[3:] = second
        return self._encoder.encode(t_ns, self._values)


class HandStateEncoder:
    """fleet_msgs/HandState as bytes: header (world_ned), 4 vectors, 3 inputs, saturated[3], failsafe."""

    def __init__(self):
        self._encoder = StampedEncoder((WORLD_FRAME,), 15, n_octets=4)
        self._values = np.zeros(15)

    def encode(self, t_ns: int, position_ned, velocity_ned, velocity_water_ned, accel_cmd_ned, tau,
               saturated, failsafe: bool) -> bytes:
        values = self._values
        values[0:3] = position_ned
        values[3:6] = velocity_ned
        values[6:9] = velocity_water_ned
        values[9:12] = accel_cmd_ned
        values[12:15] = tau                 # thrust_n, pitch_moment_nm, yaw_moment_nm
        flags = bytes((bool(saturated[0]), bool(saturated[1]), bool(saturated[2]), bool(failsafe)))
        return self._encoder.encode(t_ns, values, flags)


def tau_to_wrench_vectors(tau, side_force_body=(0.0, 0.0)) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    """tau = [thrust_n, pitch_moment_nm, yaw_moment_nm] -> (force_body, torque_body) as in
    :func:`arrays_to_wrench` (the side forces are information; roll torque is 0)."""
    return ((float(tau[0]), float(side_force_body[0]), float(side_force_body[1])),
            (0.0, float(tau[1]), float(tau[2])))


# ------------------------------------------------------------------ transforms (/tf, /tf_static)
class TransformsEncoder:
    """tf2_msgs/TFMessage as bytes: ``parent`` -> each child frame, all with one stamp.

    The values of a TransformStamped are translation (3) then rotation (x, y, z, w).
    """

    def __init__(self, parent: str, children: Sequence[str]):
        self._encoder = StampedSequenceEncoder([(parent, child) for child in children], 7)
        self._values = np.zeros((len(children), 7))

    def encode(self, t_ns: int, translations, q_wxyz) -> bytes:
        """translations (n, 3) of each child's origin in the parent; q_wxyz (n, 4) child -> parent."""
        q = np.asarray(q_wxyz, dtype=float)
        self._values[:, :3] = translations
        self._values[:, 3:6] = q[:, 1:]
        self._values[:, 6] = q[:, 0]
        return self._encoder.encode(t_ns, self._values)


def static_transforms(t_ns: int, vehicles: Sequence[str]):
    """The fixed frames (tf2_msgs/TFMessage for /tf_static): map (ENU) -> world_ned, and every
    vehicle's FRD body -> its FLU body (see fleet_common.frames)."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    pairs = [(MAP_FRAME, WORLD_FRAME, Q_MAP_WORLD_NED)]
    pairs += [(body_frame(v), body_frame_flu(v), Q_FRD_FLU) for v in vehicles]
    msg = TFMessage()
    for parent, child, q in pairs:
        transform = TransformStamped()
        transform.header.stamp = ns_to_stamp(t_ns)
        transform.header.frame_id = parent
        transform.child_frame_id = child
        rotation = transform.transform.rotation
        rotation.w, rotation.x, rotation.y, rotation.z = (float(c) for c in q)
        msg.transforms.append(transform)
    return msg


# ------------------------------------------------------------------ markers
_XYZ, _QXYZ, _RGBA = np.arange(3), np.arange(3, 6), np.arange(4)


def _marker_size(array_type, marker, phase: int) -> int:
    """Bytes of ``marker`` in a serialized array when it starts at CDR offset ``phase`` (mod 8: 0
    or 4; its doubles are aligned to 8, so the padding inside depends on it). Each size costs
    one or two serializations of about one marker: linear in the array, where serializing every
    prefix of it would be quadratic (minutes for the markers of 200 vehicles)."""
    empty = len(serialize_message(array_type()))            # the first marker is at CDR offset 4
    if phase == 4:
        return len(serialize_message(array_type(markers=[marker]))) - empty
    filler, next_start = _filler(array_type, type(marker))
    return len(serialize_message(array_type(markers=[filler, marker]))) - next_start


_FILLERS: dict = {}


def _aligned4(end: int) -> int:
    """Where an int32 after ``end`` starts (CDR offsets exclude the 4-byte encapsulation)."""
    return end + (-(end - 4)) % 4


def _filler(array_type, marker_type):
    """(marker, where the next one starts) for a first marker after which the second starts at CDR
    offset 0 mod 8 (its text sized so)."""
    key = (array_type, marker_type)
    if key not in _FILLERS:
        for length in range(16):
            candidate = marker_type(text='x' * length)
            next_start = _aligned4(len(serialize_message(array_type(markers=[candidate]))))
            if (next_start - 4) % 8 == 0:
                _FILLERS[key] = (candidate, next_start)
                break
        else:
            raise ValueError('no marker makes the next one start 8-aligned: Marker layout not as expected')
    return _FILLERS[key]


class MarkerArrayBytes:
    """A visualization_msgs/MarkerArray serialized once, then only moved: stamps, poses, scales,
    colours and the points of markers whose point count stays the same are written into the
    bytes in place. Serializing a MarkerArray of hull meshes costs milliseconds in rclpy, at
    every publish; patching the bytes costs microseconds.

    Built from a typed MarkerArray (little-endian plain CDR, what rclpy writes). Offsets come from
    the fields of Marker in order: header (stamp, frame_id), ns, id, type, action, pose,
    scale, color (float32), lifetime, frame_locked, points, then fields never patched.
    """

    def __init__(self, msg):
        markers = list(msg.markers)
        self._buffer = bytearray(serialize_message(msg))
        if bytes(self._buffer[:2]) != b'\x00\x01':
            raise ValueError('expected little-endian plain CDR from rclpy')
        self._fields = []
        end = len(serialize_message(type(msg)()))          # encapsulation and the array's length
        for marker in markers:
            # A marker starts where the one before it ends, aligned for its int32 (CDR aligns
            # relative to the data after the 4-byte encapsulation header).
            start = _aligned4(end)
            self._fields.append(self._offsets(start, len(marker.points)))
            end = start + _marker_size(type(msg), marker, (start - 4) % 8)
        if end != len(self._buffer):
            raise ValueError('Marker layout not as expected (array size)')
        self.n_markers = len(markers)
        # Views of the whole buffer, by the alignment CDR gives doubles, floats and stamps.
        self._f8 = np.frombuffer(self._buffer, dtype='<f8', offset=4, count=(len(self._buffer) - 4) // 8)
        self._f4 = np.frombuffer(self._buffer, dtype='<f4', offset=4, count=(len(self._buffer) - 4) // 4)
        self._i4 = self._f4.view('<i4')
        self._u4 = self._f4.view('<u4')
        self._stamps = np.array([(f['stamp'] - 4) // 4 for f in self._fields], dtype=np.intp)

    def _offsets(self, start: int, n_points: int) -> dict:
        buf = self._buffer
        at = start + 8                                   # after the stamp
        for _ in range(2):                               # header.frame_id, ns
            at += (-(at - 4)) % 4
            at += 4 + struct.unpack_from('<I', buf, at)[0]
        at += (-(at - 4)) % 4 + 12                       # id, type, action
        pose = at + (-(at - 4)) % 8
        color = pose + 56 + 24
        at = color + 16 + 8 + 1                          # lifetime, frame_locked
        at += (-(at - 4)) % 4
        if struct.unpack_from('<I', buf, at)[0] != n_points:
            raise ValueError('Marker layout not as expected (points count)')
        at += 4
        return dict(stamp=start, pose=pose, scale=pose + 56, color=color,
                    points=at + (-(at - 4)) % 8, n_points=n_points)

    def _doubles(self, at: int, n: int) -> np.ndarray:
        return np.frombuffer(self._buffer, dtype='<f8', count=n, offset=at)

    def set_stamp(self, t_ns: int) -> None:
        """Every marker's header stamp."""
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        self._i4[self._stamps] = sec
        self._u4[self._stamps + 1] = nanosec

    def index(self, field: str, ks) -> np.ndarray:
        """The buffer positions (in doubles for pose, scale and points, in floats for color) of a
        field of the markers ``ks``, for the set_*s methods (compute once, use at every publish)."""
        size = 4 if field == 'color' else 8
        return np.array([(self._fields[k][field] - 4) // size for k in ks], dtype=np.intp)

    def set_poses(self, pose_index: np.ndarray, positions, q_wxyz=None) -> None:
        """set_pose for many markers at once: positions (k, 3), q_wxyz (k, 4) or None."""
        self._f8[pose_index[:, None] + _XYZ] = positions
        if q_wxyz is not None:
            q = np.asarray(q_wxyz, dtype=float)
            self._f8[pose_index[:, None] + _QXYZ] = q[:, 1:]
            self._f8[pose_index + 6] = q[:, 0]

    def set_colors(self, color_index: np.ndarray, rgba) -> None:
        """set_color for many markers at once: rgba (k, 4) (or one for all)."""
        self._f4[color_index[:, None] + _RGBA] = np.asarray(rgba, dtype='<f4')

    def set_points_of(self, points_index: np.ndarray, points) -> None:
        """set_points for many markers with the same number of points: points (k, n_points, 3)."""
        points = np.asarray(points, dtype=float)
        k, count = points.shape[:2]
        self._f8[points_index[:, None] + np.arange(3 * count)] = points.reshape(k, 3 * count)

    def set_pose(self, k: int, position, q_wxyz=None) -> None:
        pose = self._doubles(self._fields[k]['pose'], 7)
        pose[:3] = position
        if q_wxyz is not None:
            pose[3:6] = q_wxyz[1:]
            pose[6] = q_wxyz[0]

    def set_scale(self, k: int, scale) -> None:
        self._doubles(self._fields[k]['scale'], 3)[:] = scale

    def set_color(self, k: int, rgba) -> None:
        at = self._fields[k]['color']
        self._buffer[at:at + 16] = np.asarray(rgba, dtype='<f4').tobytes()

    def set_points(self, k: int, points) -> None:
        """points (n, 3): as many as the marker was built with."""
        fields = self._fields[k]
        self._doubles(fields['points'], 3 * fields['n_points'])[:] = np.asarray(points, dtype=float).ravel()

    @property
    def data(self) -> bytes:
        return bytes(self._buffer)


# ------------------------------------------------------------------ obstacles
def obstacles_to_array(msg: ObstacleTrackArray) -> Tuple[List[str], np.ndarray]:
    """-> ids, rows (m, 8) with OBSTACLE_COLUMNS."""
    ids = [track.id for track in msg.obstacles]
    rows = np.array([
        (t.position_ned.x, t.position_ned.y, t.position_ned.z,
         t.velocity_ned.x, t.velocity_ned.y, t.velocity_ned.z,
         t.radius_m, t.avoidance_radius_m) for t in msg.obstacles], dtype=float).reshape(-1, 8)
    return ids, rows


def array_to_obstacles(t_ns: int, ids: Sequence[str], rows) -> ObstacleTrackArray:
    msg = ObstacleTrackArray()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.header.frame_id = WORLD_FRAME
    for obstacle_id, row in zip(ids, np.asarray(rows, dtype=float).reshape(-1, 8)):
        track = ObstacleTrack()
        track.header = msg.header
        track.id = str(obstacle_id)
        track.position_ned.x, track.position_ned.y, track.position_ned.z = (float(c) for c in row[:3])
        track.velocity_ned.x, track.velocity_ned.y, track.velocity_ned.z = (float(c) for c in row[3:6])
        track.radius_m = float(row[6])
        track.avoidance_radius_m = float(row[7])
        msg.obstacles.append(track)
    return msg


# ------------------------------------------------------------------ small helpers
def set_point(point, values) -> None:
    point.x, point.y, point.z = (float(c) for c in values)


def set_vector3(vector, values) -> None:
    vector.x, vector.y, vector.z = (float(c) for c in values)
