"""Plausibility checks for incoming data, ROS-free (arrays in, reason string out).

Each check returns ``None`` when the input is acceptable, else a short reason that
names the field, e.g. ``"pose.orientation: quaternion norm 0.0 (not unit)"``. Nodes count
rejections per topic, report them in /diagnostics and keep their last good input.
The limits are generous physical bounds for an LAUV-class vehicle; anything beyond
them is a sensor glitch or a bug upstream, never something to act on.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from .frames import WORLD_FRAME

MAX_POSITION_M = 1.0e6          # 1000 km from the world origin
MAX_SPEED_MPS = 20.0            # an LAUV does ~2 m/s; a current adds ~2 more
MAX_ANGULAR_RATE_RADPS = 10.0
MAX_HAND_ACCEL_MPS2 = 10.0      # ~1 g; the NSB asks for < 1 m/s^2
QUATERNION_NORM_TOLERANCE = 1e-3
MAX_OBSTACLES = 256
MAX_STAMP_AHEAD_S = 60.0        # a stamp this far ahead of our clock is a clock fault


def check_vector(name: str, values, limit: float) -> Optional[str]:
    values = np.asarray(values, dtype=float).ravel()
    magnitude = math.hypot(*values.tolist())         # never overflows for finite components
    if not math.isfinite(magnitude):
        return f'{name}: not finite ({values.tolist()})'
    if magnitude > limit:
        return f'{name}: magnitude {magnitude:.3g} exceeds {limit:.3g}'
    return None


def check_quaternion(name: str, q_wxyz) -> Optional[str]:
    q = np.asarray(q_wxyz, dtype=float).ravel()
    norm = math.hypot(*q.tolist())
    if not math.isfinite(norm):
        return f'{name}: not finite ({q.tolist()})'
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return f'{name}: quaternion norm {norm:.6g} (not unit)'
    return None


def check_frame(name: str, frame_id: str, expected: str) -> Optional[str]:
    if frame_id != expected:
        return f"{name}: frame_id '{frame_id}', expected '{expected}'"
    return None


def check_stamp(t_ns: int, last_ns: Optional[int], now_ns: Optional[int]) -> Optional[str]:
    """Stamps must not go backwards (same stamp again is allowed: a repeat) nor jump far ahead."""
    if last_ns is not None and t_ns < last_ns:
        return f'header.stamp: {t_ns * 1e-9:.3f} s goes backwards (last {last_ns * 1e-9:.3f} s)'
    if now_ns is not None and t_ns - now_ns > MAX_STAMP_AHEAD_S * 1e9:
        return f'header.stamp: {t_ns * 1e-9:.3f} s is more than {MAX_STAMP_AHEAD_S:.0f} s ahead of the clock'
    return None


def first_problem(*problems: Optional[str]) -> Optional[str]:
    for problem in problems:
        if problem is not None:
            return problem
    return None


def check_odometry(eta_ned, q_ned_body, nu_body, omega_body) -> Optional[str]:
    return first_problem(
        check_vector('pose.position', eta_ned, MAX_POSITION_M),
        check_quaternion('pose.orientation', q_ned_body),
        check_vector('twist.linear', nu_body, MAX_SPEED_MPS),
        check_vector('twist.angular', omega_body, MAX_ANGULAR_RATE_RADPS))


def check_water_velocity(nu_r_body, omega_body) -> Optional[str]:
    return first_problem(
        check_vector('twist.linear', nu_r_body, MAX_SPEED_MPS),
        check_vector('twist.angular', omega_body, MAX_ANGULAR_RATE_RADPS))


def check_hand_accel(mu_ned) -> Optional[str]:
    return check_vector('accel.linear', mu_ned, MAX_HAND_ACCEL_MPS2)


# Whole messages as a reader decodes them (fleet_common.cdr: the stamp first), for one vehicle.
def odometry_problem(body_frame: str, t_ns: int, frame_id: str, child_frame_id: str, eta_ned, q_ned_body,
                     nu_body, omega_body) -> Optional[str]:
    """nav_msgs/Odometry of the vehicle whose body frame is given (the stamp is checked elsewhere)."""
    return first_problem(check_frame('header.frame_id', frame_id, WORLD_FRAME),
                         check_frame('child_frame_id', child_frame_id, body_frame),
                         check_odometry(eta_ned, q_ned_body, nu_body, omega_body))


def water_velocity_problem(body_frame: str, t_ns: int, frame_id: str, nu_r_body, omega_body) -> Optional[str]:
    """geometry_msgs/TwistStamped of the velocity through the water, in the vehicle's body frame."""
    return first_problem(check_frame('header.frame_id', frame_id, body_frame),
                         check_water_velocity(nu_r_body, omega_body))


def hand_accel_problem(t_ns: int, frame_id: str, mu_ned, _angular) -> Optional[str]:
    """geometry_msgs/AccelStamped of a hand acceleration command mu, in world_ned."""
    return first_problem(check_frame('header.frame_id', frame_id, WORLD_FRAME), check_hand_accel(mu_ned))


def check_wrench(force_body, torque_body, thrust_limit_n: float, moment_limit_nm: float
                 ) -> Optional[str]:
    """Reject what is absurd (non-finite, or far beyond the actuators); clipping handles the rest.
    (On Python floats: the simulator checks every vehicle's command at every step.)"""
    force = [float(v) for v in force_body]
    torque = [float(v) for v in torque_body]
    if not all(math.isfinite(v) for v in force + torque):
        return f'wrench: not finite (force {force}, torque {torque})'
    absurd = 10.0  # ten times the actuator limit is not a saturation, it is an error upstream
    if abs(force[0]) > absurd * thrust_limit_n:
        return f'wrench.force.x: {force[0]:.3g} N is beyond {absurd:.0f}x the thrust limit {thrust_limit_n:.3g} N'
    moment = max(abs(torque[1]), abs(torque[2]))
    if moment > absurd * moment_limit_nm:
        return (f'wrench.torque: {moment:.3g} N m is beyond {absurd:.0f}x '
                f'the fin moment limit {moment_limit_nm:.3g} N m')
    return None


def check_obstacles(ids: Sequence[str], rows) -> Optional[str]:
    rows = np.asarray(rows, dtype=float).reshape(-1, 8)
    if len(ids) > MAX_OBSTACLES:
        return f'obstacles: {len(ids)} tracks exceeds the limit of {MAX_OBSTACLES}'
    if len(set(ids)) != len(ids):
        return 'obstacles: duplicate track ids'
    for k, (obstacle_id, row) in enumerate(zip(ids, rows)):
        if not obstacle_id:
            return f'obstacles[{k}].id: empty'
        problem = first_problem(
            check_vector(f'obstacles[{k}].position_ned', row[:3], MAX_POSITION_M),
            check_vector(f'obstacles[{k}].velocity_ned', row[3:6], MAX_SPEED_MPS))
        if problem:
            return problem
        radius, avoidance = row[6], row[7]
        if not (math.isfinite(radius) and 0.0 < radius < 1e4):
            return f'obstacles[{k}].radius_m: {radius} not in (0, 1e4)'
        if not (math.isfinite(avoidance) and radius <= avoidance < 1e4):
            return f'obstacles[{k}].avoidance_radius_m: {avoidance} not in [radius_m, 1e4)'
    return None


class StampGuard:
    """Stamps of one input stream: monotonic, with clock resets recognised, not trusted blindly.

    A stamp older than the last accepted one is rejected, unless ``reset_after`` consecutive
    messages agree on a new, earlier timeline (each newer than the previous one): that is a
    restarted simulator or a re-synced clock, and ``check`` returns ``'reset'`` so the caller
    can drop state built on the old timeline. One stray old stamp cannot cause a reset.
    """

    def __init__(self, reset_after: int = 3, max_jump_ahead_s: float = MAX_STAMP_AHEAD_S):
        self.reset_after = reset_after
        self.max_jump_ahead_ns = int(max_jump_ahead_s * 1e9)
        self.last_ns: Optional[int] = None
        self._candidate: list = []

    def check(self, t_ns: int, now_ns: Optional[int] = None):
        """-> (status, reason): status 'ok', 'reset' or 'reject'."""
        problem = check_stamp(t_ns, None, now_ns)
        if problem:
            return 'reject', problem
        if self.last_ns is None or self.last_ns <= t_ns <= self.last_ns + self.max_jump_ahead_ns:
            self.last_ns = t_ns
            self._candidate = []
            return 'ok', None
        # Backwards, or a jump far ahead of our timeline: only a consistent new timeline counts.
        if self._candidate and t_ns <= self._candidate[-1]:
            self._candidate = []
        self._candidate.append(t_ns)
        if len(self._candidate) >= self.reset_after:
            self.last_ns = t_ns
            self._candidate = []
            return 'reset', f'header.stamp: clock jumped to {t_ns * 1e-9:.3f} s (new timeline accepted)'
        if t_ns > self.last_ns:
            return 'reject', (f'header.stamp: {t_ns * 1e-9:.3f} s jumps more than '
                              f'{self.max_jump_ahead_ns * 1e-9:.0f} s ahead of {self.last_ns * 1e-9:.3f} s')
        return 'reject', check_stamp(t_ns, self.last_ns, None)
