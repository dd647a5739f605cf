"""/fleet/status as bytes: what status.fleet_status writes is what rclpy serializes for the
typed FleetStatus built field by field from the same update (an independent oracle), in every
shape the content can take: stale vehicles, COLAV pairs, an avoided obstacle, NaN errors."""
import math
from dataclasses import replace

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from fleet_common.cdr import CdrWriter
from fleet_msgs.msg import FleetStatus
from nsb_controller import tasks
from nsb_controller.nsb import MissionConfig, NsbSupervisor
from nsb_controller.status import fleet_status

OFFSETS = [[0, 10, 5], [0, -10, 5], [0, 0, -10]]
NAMES = ['auv0', 'auv1', 'auv12']


def _update(spread: float, mask):
    cfg = MissionConfig(formation_offsets_path=OFFSETS,
                        path={"type": "spiral", "p0": [0, -40, 35], "a": 40, "b": 20, "length": 100})
    p = np.array([-5.0, -100.0, 18.0]) + spread * np.array(OFFSETS, float)
    out = NsbSupervisor(cfg).step(p, np.tile([1.0, 0.25, 0.05], (3, 1)), None, 0.1, active_mask=mask)
    return cfg, out, p


def _typed(t_ns, cfg, out, p, stale, obstacle_ids, rejected) -> FleetStatus:
    """The oracle: every field set by hand, in the words of FleetStatus.msg."""
    msg = FleetStatus()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    msg.header.frame_id = 'world_ned'
    msg.vehicle_names = NAMES
    msg.xi, msg.xi_rate = float(out.xi), float(out.xi_dot)
    b, pp, e, los = out.barycenter_ned, cfg.path.position(out.xi), out.path_error_path, out.v_los_ned
    msg.barycenter_ned.x, msg.barycenter_ned.y, msg.barycenter_ned.z = map(float, b)
    msg.path_point_ned.x, msg.path_point_ned.y, msg.path_point_ned.z = map(float, pp)
    msg.path_error_path.x, msg.path_error_path.y, msg.path_error_path.z = map(float, e)
    msg.path_error_m = float(out.path_error)
    msg.los_velocity_ned.x, msg.los_velocity_ned.y, msg.los_velocity_ned.z = map(float, los)
    msg.formation_error_m = float(out.formation_error)
    errors = np.linalg.norm(p - out.desired_positions_ned, axis=1)     # as the report computes them
    msg.formation_error_per_vehicle_m = [float(errors[i]) if out.active_mask[i] else math.nan for i in range(3)]
    active = p[out.active_mask]
    distances = [np.linalg.norm(active[i] - active[j]) for i in range(len(active)) for j in range(i + 1, len(active))]
    msg.min_inter_vehicle_distance_m = float(min(distances)) if distances else math.inf
    msg.d_colav_m = float(cfg.d_colav)
    msg.colav_pair_first = [int(i) for i, _ in out.colav_pairs]
    msg.colav_pair_second = [int(j) for _, j in out.colav_pairs]
    msg.colav_active, msg.formation_active = bool(out.colav_active), bool(out.formation_active)
    msg.path_following_active = bool(out.path_active)
    msg.obstacle_avoidance_active = bool(out.obstacle_avoidance_active)
    k = out.oa_obstacle_index
    msg.avoided_obstacle_id = obstacle_ids[k] if 0 <= k < len(obstacle_ids) else ''
    msg.avoidance_side = int(out.oa_side)
    msg.stale_vehicles = [name for name, s in zip(NAMES, stale) if s]
    msg.rejected_messages = rejected
    return msg


CASES = {
    'steady': dict(spread=1.0, mask=None, oa=(-1, 0), ids=[], rejected=0),
    'colav pairs': dict(spread=0.3, mask=None, oa=(-1, 0), ids=['rock'], rejected=3),
    'one stale': dict(spread=1.0, mask=[True, False, True], oa=(-1, 0), ids=[], rejected=0),
    'avoiding': dict(spread=0.3, mask=None, oa=(1, -1), ids=['rock', 'wreck_7'], rejected=2 ** 40),
    'one left': dict(spread=1.0, mask=[False, False, True], oa=(0, 1), ids=['a'], rejected=1),
}


@pytest.mark.parametrize('case', CASES.values(), ids=CASES.keys())
@pytest.mark.parametrize('t_ns', [0, 1_234_567_891_011])
def test_status_bytes_are_the_typed_message(case, t_ns):
    cfg, out, p = _update(case['spread'], case['mask'])
    k, side = case['oa']
    out = replace(out, oa_obstacle_index=k, oa_side=side, obstacle_avoidance_active=k >= 0)
    stale = ~out.active_mask
    data = fleet_status(t_ns, NAMES, cfg, out, p, stale, case['ids'], case['rejected'])
    expected = _typed(t_ns, cfg, out, p, stale, case['ids'], case['rejected'])
    # rclpy leaves its alignment padding unwritten (not zeros), so the bytes are compared by
    # their size (the layout) and their content read back (repr: NaN equals NaN there).
    assert len(data) == len(serialize_message(expected))
    assert repr(deserialize_message(data, FleetStatus)) == repr(expected)


def test_the_cases_cover_pairs_stale_vehicles_and_an_avoided_obstacle():
    _, out, _ = _update(0.3, None)
    assert len(out.colav_pairs) > 0          # else 'colav pairs' would test empty sequences only
    _, out, p = _update(1.0, [False, False, True])
    assert tasks.min_pair_distance(p[out.active_mask]) == math.inf


@pytest.mark.parametrize('values', [[-1], [65536]])
def test_uint16_out_of_range_is_refused(values):
    with pytest.raises(ValueError, match='uint16'):
        CdrWriter().uint16s(values)
