"""``--engine core``: a mission in the ROS-free closed loop, reported with the graph's own metrics.

The closed loop (``fleet_mission.closed_loop``) computes, step by step, the values the graph's
topics carry. ``mission_data`` arranges them as ``fleet_analysis.report.MissionData``, the form
``load_mission`` gives a recorded bag, so the one ``compute_metrics`` (and the figures) runs on
both engines: the odometry of every step, each controller's hand_state (x1, thrust, saturation,
failsafe), the supervisor's /fleet/status at each update, the simulator's /obstacles and the
supervisor's /fleet/path. A lockstep mission through the graph has the same states bit for bit,
so the metrics are the same too, except the fields only a recording of the graph has
(``GRAPH_ONLY_METRICS``: they are null here). ROS-free.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from fleet_scenario import scenario as scn
from ..acoustic_loop import closed_loop_for
from ..closed_loop import NS_PER_S, ClosedLoop, StepRecord
from fleet_analysis.topics import STEPPED_SUFFIXES
from fleet_analysis.report import (MissionData, ObstacleData, StatusData, VehicleData, compute_metrics, json_safe,
                                   true_hand_points)

#: metrics.json fields that only a recording of the ROS graph has: the wall clock of the graph, the
#: bag and its storage, and what the bag holds or lost (message counts include /clock, /diagnostics and
#: /fleet/markers, which the closed loop does not produce). Null in a core run's metrics.
GRAPH_ONLY_METRICS = ('wall_time_s', 'real_time_factor', 'bag', 'storage', 'message_counts', 'missing_topics',
                      'record_profile', 'messages_lost')
#: Points of the desired path the supervisor publishes on /fleet/path (figures only).
PATH_SAMPLES = 400


def stamp_s(t_ns: int) -> float:
    """A header stamp in seconds as the report reads it (sec + nanosec * 1e-9): the same float."""
    sec, nanosec = divmod(int(t_ns), NS_PER_S)
    return sec + nanosec * 1e-9


def run_loop(scenario: scn.Scenario) -> Tuple[ClosedLoop, List[StepRecord], str]:
    """Every step of the mission, ended as ``fleet_mission run`` ends it: at the state stamped
    ``duration_s`` (rounded up to a whole period), or once /fleet/status shows xi >= end_xi. Over the
    acoustic link (``comms.mode: acoustic``) the loop is the topside planner's (``AcousticClosedLoop``)."""
    loop = closed_loop_for(scenario)
    mission = scenario.data['mission']
    end_ns = scn.last_step_ns(scenario)
    end_xi = mission['end_xi']
    records: List[StepRecord] = []
    while True:
        record = loop.step()
        records.append(record)
        if record.t_ns >= end_ns:
            return loop, records, 'time limit'
        if end_xi is not None and record.status is not None and record.status.xi >= end_xi:
            return loop, records, 'end_xi reached'


def _stacked(records: List[StepRecord], truth: bool = False) -> Dict[str, np.ndarray]:
    """Each per-step field as one (steps, n, ...) array; with ``truth`` the odometry is the ground truth's."""
    fields = ('eta_ned', 'q_ned_body', 'nu_body', 'omega_body', 'hand_position_ned', 'tau', 'saturated', 'failsafe')
    steps = {f: np.stack([getattr(r, f) for r in records]) for f in fields}
    if truth:
        steps.update({f: np.stack([getattr(r.truth, f) for r in records]) for f in fields[:4]})
    return steps


def _vehicle(name: str, i: int, t: np.ndarray, steps: Dict[str, np.ndarray]) -> VehicleData:
    v = VehicleData(name)
    v.t = v.hand_t = t
    v.position = steps['eta_ned'][:, i].copy()
    v.quaternion = steps['q_ned_body'][:, i][:, [1, 2, 3, 0]]   # w, x, y, z -> ROS x, y, z, w
    v.velocity = steps['nu_body'][:, i].copy()
    v.angular_rate = steps['omega_body'][:, i].copy()
    v.hand_position = steps['hand_position_ned'][:, i].copy()
    v.thrust_n = steps['tau'][:, i, 0].copy()
    v.saturated = steps['saturated'][:, i].astype(bool).reshape(-1, 3)
    v.failsafe = steps['failsafe'][:, i].astype(bool)
    return v


def _min_distance(p_ned: np.ndarray) -> float:
    """The status's min_inter_vehicle_distance_m over the (all active) hand points."""
    if len(p_ned) < 2:
        return math.inf
    dist = np.linalg.norm(p_ned[:, None, :] - p_ned[None, :, :], axis=2)
    return float(np.min(dist[np.triu_indices(len(p_ned), 1)]))


def _status(loop: ClosedLoop, records: List[StepRecord]) -> Optional[StatusData]:
    """/fleet/status as the supervisor publishes it at each update (every vehicle active, nothing
    rejected: the loop has no messages to reject)."""
    from auv_model.kinematics import hand_points_from_odometry
    updates = [r for r in records if r.status is not None]
    if not updates:
        return None
    path = loop.supervisor.config.path
    ids = list(loop.world.obstacles.ids)
    rows = []
    for r in updates:
        out = r.status
        p_ned, _ = hand_points_from_odometry(r.eta_ned, r.q_ned_body, r.nu_body, r.omega_body, loop.h)
        k = int(out.oa_obstacle_index)
        rows.append((stamp_s(r.t_ns), float(out.xi), float(out.path_error), float(out.formation_error),
                     _min_distance(p_ned), np.asarray(out.barycenter_ned, float),
                     np.asarray(path.position(out.xi), float), bool(out.colav_active),
                     bool(out.formation_active), bool(out.path_active), bool(out.obstacle_avoidance_active),
                     ids[k] if 0 <= k < len(ids) else ''))
    col = list(zip(*rows))
    return StatusData(
        t=np.array(col[0]), xi=np.array(col[1]), path_error_m=np.array(col[2]),
        formation_error_m=np.array(col[3]), min_inter_vehicle_distance_m=np.array(col[4]),
        barycenter=np.array(col[5]).reshape(-1, 3), path_point=np.array(col[6]).reshape(-1, 3),
        colav_active=np.array(col[7], bool), formation_active=np.array(col[8], bool),
        path_following_active=np.array(col[9], bool), obstacle_avoidance_active=np.array(col[10], bool),
        avoided_obstacle_id=list(col[11]), vehicle_names=list(loop.names), stale_vehicles=[],
        rejected_messages=0)


def _obstacles(loop: ClosedLoop, records: List[StepRecord]) -> Dict[str, ObstacleData]:
    sent = [(stamp_s(r.t_ns), r.obstacle_rows) for r in records if r.obstacle_rows is not None]
    out = {}
    for k, oid in enumerate(loop.world.obstacles.ids):
        if not sent:
            break
        stamps = np.array([t for t, _ in sent])
        rows = np.array([rows[k] for _, rows in sent], dtype=float)
        out[oid] = ObstacleData(oid, stamps, rows[:, 0:3], rows[:, 3:6], rows[:, 6], rows[:, 7])
    return out


def mission_data(scenario: scn.Scenario, loop: ClosedLoop, records: List[StepRecord],
                 run_dir: Optional[Path] = None) -> MissionData:
    """The closed loop's records as the report's MissionData (what load_mission reads from a bag)."""
    t = np.array([stamp_s(r.t_ns) for r in records])
    steps, true_steps = _stacked(records), _stacked(records, truth=True)
    # As the report reads a bag: the truth (ground_truth/odom) judges, the estimates (odom) beside it.
    estimate = {name: _vehicle(name, i, t, steps) for i, name in enumerate(loop.names)}
    vehicles = {name: _vehicle(name, i, t, true_steps) for i, name in enumerate(loop.names)}
    status = _status(loop, records)
    lo, hi = loop.supervisor.config.path.xi_search_interval
    path = np.asarray(loop.supervisor.config.path.position(np.linspace(lo, hi, PATH_SAMPLES)), float)
    d = scenario.data
    counts = {f'/{name}/{suffix}': len(records) for name in loop.names for suffix in STEPPED_SUFFIXES}
    counts['/fleet/status'] = len(status.t) if status is not None else 0
    counts['/obstacles'] = sum(r.obstacle_rows is not None for r in records) if loop.world.obstacles.ids else 0
    counts['/fleet/path'] = 1
    stamps = [t] + ([status.t] if status is not None else [])
    custom = {'scenario': scenario.name, 'd_colav_m': str(d['supervisor']['d_colav_m']), 'seed': str(d['seed']),
              'time_mode': 'lockstep', 'hand_length_m': str(d['vehicles']['hand_length_m']),
              'state_rate_hz': str(d['simulation']['state_rate_hz']),
              # the loop computes every step up to the last: the recording of it is complete
              'end_time_s': repr(records[-1].t_ns / NS_PER_S), 'end_complete': 'true'}
    true_hand_points(vehicles, estimate, custom)
    return MissionData(
        bag_dir=run_dir or Path('.'), vehicles=list(loop.names), vehicle=vehicles, status=status,
        obstacles=_obstacles(loop, records), path=path, message_counts=counts, topic_types={},
        log_span_ns=None, state_log_span_ns=None,
        sim_span_s=(float(min(a[0] for a in stamps)), float(max(a[-1] for a in stamps))),
        custom_data=custom, storage=None, estimate=estimate)


def core_metrics(scenario: scn.Scenario, scenario_mapping: Optional[dict] = None
                 ) -> Tuple[dict, MissionData, float]:
    """(metrics.json content, the MissionData, wall seconds of the loop) of one core mission.
    ``scenario_mapping``: the scenario file's content, which the report's judge recomputes the
    formation and path errors with (as ``write_report`` reads it beside a bag; default: the
    validated scenario)."""
    start = time.monotonic()
    loop, records, exit_reason = run_loop(scenario)
    wall_s = time.monotonic() - start
    data = mission_data(scenario, loop, records)
    metrics = compute_metrics(data, d_colav_m=scenario.data['supervisor']['d_colav_m'],
                              scenario_name=scenario.name, exit_reason=exit_reason,
                              scenario=scenario_mapping if scenario_mapping is not None else scenario.data)
    metrics.update({key: None for key in GRAPH_ONLY_METRICS})
    metrics['engine'] = 'core'
    return json_safe(metrics), data, wall_s
