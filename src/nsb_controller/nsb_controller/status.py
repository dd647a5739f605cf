"""/fleet/status and /fleet/path as both supervisors (central and topside) publish them."""
from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np

from fleet_common import conversions as cv
from fleet_common.cdr import CdrWriter
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from . import tasks


def fleet_status(t_ns: int, names: Sequence[str], config, out, p_ned: np.ndarray, stale: np.ndarray,
                 obstacle_ids: Sequence[str], rejected: int) -> bytes:
    """The status of the update ``out`` (NsbOutput) at t_ns, on the hand points p_ned it used: a
    serialized fleet_msgs/FleetStatus, written field by field in the order of its .msg (building
    the typed message and serializing it cost ~7 % of a 3-vehicle mission's CPU)."""
    writer = CdrWriter(_header_and_names(tuple(names)))
    writer.set_stamp(t_ns)
    writer.float64s((out.xi, out.xi_dot, *out.barycenter_ned, *config.path.position(out.xi),
                     *out.path_error_path, out.path_error, *out.v_los_ned, out.formation_error))
    per_vehicle = tasks.row_norms(p_ned - out.desired_positions_ned)
    writer.float64s(np.where(out.active_mask, per_vehicle, math.nan), sequence=True)
    writer.float64s((tasks.min_pair_distance(p_ned[out.active_mask]), config.d_colav))
    pairs = np.asarray(out.colav_pairs, dtype=int).reshape(-1, 2)
    writer.uint16s(pairs[:, 0])
    writer.uint16s(pairs[:, 1])
    writer.octets((bool(out.colav_active), bool(out.formation_active), bool(out.path_active),
                   bool(out.obstacle_avoidance_active)))
    k = int(out.oa_obstacle_index)
    writer.string(obstacle_ids[k] if 0 <= k < len(obstacle_ids) else '')
    writer.octets((int(out.oa_side),), signed=True)
    writer.strings([name for name, s in zip(names, stale) if s])
    writer.uint64(int(rejected))
    return writer.data()


@functools.lru_cache(maxsize=8)
def _header_and_names(names: tuple) -> bytes:
    """The start of every FleetStatus of one fleet (stamp 0): the header and the vehicle names."""
    writer = CdrWriter()
    writer.header(0, cv.WORLD_FRAME)
    writer.strings(names)
    return writer.data()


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
