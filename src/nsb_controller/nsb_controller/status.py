"""/fleet/status and /fleet/path as both supervisors (central and topside) publish them."""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from fleet_common import conversions as cv
from fleet_msgs.msg import FleetStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from . import tasks


def fleet_status(t_ns: int, names: Sequence[str], config, out, p_ned: np.ndarray, stale: np.ndarray,
                 obstacle_ids: Sequence[str], rejected: int) -> FleetStatus:
    """The status of the update ``out`` (NsbOutput) at t_ns, on the hand points p_ned it used."""
    msg = FleetStatus()
    msg.header.stamp = cv.ns_to_stamp(t_ns)
    msg.header.frame_id = cv.WORLD_FRAME
    msg.vehicle_names = list(names)
    msg.xi = float(out.xi)
    msg.xi_rate = float(out.xi_dot)
    cv.set_point(msg.barycenter_ned, out.barycenter_ned)
    cv.set_point(msg.path_point_ned, config.path.position(out.xi))
    cv.set_vector3(msg.path_error_path, out.path_error_path)
    msg.path_error_m = float(out.path_error)
    cv.set_vector3(msg.los_velocity_ned, out.v_los_ned)
    msg.formation_error_m = float(out.formation_error)
    per_vehicle = np.linalg.norm(p_ned - out.desired_positions_ned, axis=1)
    msg.formation_error_per_vehicle_m = [float(e) if a else math.nan for e, a in zip(per_vehicle, out.active_mask)]
    msg.min_inter_vehicle_distance_m = tasks.min_pair_distance(p_ned[out.active_mask])
    msg.d_colav_m = float(config.d_colav)
    pairs = np.asarray(out.colav_pairs, dtype=int).reshape(-1, 2)
    msg.colav_pair_first = [int(i) for i in pairs[:, 0]]
    msg.colav_pair_second = [int(j) for j in pairs[:, 1]]
    msg.colav_active = bool(out.colav_active)
    msg.formation_active = bool(out.formation_active)
    msg.path_following_active = bool(out.path_active)
    msg.obstacle_avoidance_active = bool(out.obstacle_avoidance_active)
    k = int(out.oa_obstacle_index)
    msg.avoided_obstacle_id = obstacle_ids[k] if 0 <= k < len(obstacle_ids) else ''
    msg.avoidance_side = int(out.oa_side)
    msg.stale_vehicles = [name for name, s in zip(names, stale) if s]
    msg.rejected_messages = int(rejected)
    return msg


def path_message(path, points: int = 400) -> Path:
    """/fleet/path: the desired path sampled over its parameter range, world_ned."""
    lo, hi = path.xi_search_interval
    msg = Path()
    msg.header.frame_id = cv.WORLD_FRAME
    for point in path.position(np.linspace(lo, hi, points)):
        pose = PoseStamped()
        pose.header.frame_id = cv.WORLD_FRAME
        cv.set_point(pose.pose.position, point)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg
