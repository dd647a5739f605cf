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
- hand acceleration command mu: geometry_msgs/AccelStamped, linear in ``world_ned``.
"""
from __future__ import annotations

from typing import List, Sequence, Tuple

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry

from fleet_msgs.msg import ObstacleTrack, ObstacleTrackArray

WORLD_FRAME = 'world_ned'

# Obstacle rows: [x, y, z, vx, vy, vz, radius, avoidance_radius] in world_ned, SI units.
OBSTACLE_COLUMNS = ('x_ned', 'y_ned', 'z_ned', 'vx_ned', 'vy_ned', 'vz_ned',
                    'radius_m', 'avoidance_radius_m')


def body_frame(vehicle: str) -> str:
    return f'{vehicle}/base_link_frd'


# ------------------------------------------------------------------ time
def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(t_ns: int) -> Time:
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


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
