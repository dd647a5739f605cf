"""Whether a recorded mission is deterministic: the judgement behind ``metrics.json``'s
``deterministic`` (ROS-free, from what the bag holds).

A lockstep mission is the same in every run as long as no wall-clock fallback fired and the
recording holds every step. The nodes count their fallbacks in /diagnostics:
``fleet_sim`` the commands it stopped waiting for (``late commands``, per vehicle, after
``lockstep_timeout_s``), each controller the answers it gave without the mu of their stamp
(``lockstep mu waits expired``, after ``mu_wait_s``), the supervisor the updates it made without
every vehicle's state (``lockstep state waits expired``, after ``lockstep_wait_s``). The
recorder notes whether it held the last step of every stream (``end_complete``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Mapping, Optional

from .topics import STEPPED_SUFFIXES

#: (diagnostic key, what it means) of the wall-clock fallbacks the nodes count.
FALLBACK_KEYS = {
    'late commands': 'lockstep timeouts (the simulator stepped without a command)',
    'lockstep mu waits expired': 'controller answers without the mu of their step',
    'lockstep state waits expired': 'supervisor updates without every vehicle\'s state',
    'recorder waits expired': 'steps taken without waiting for a recorder that fell behind',
}


def fallback_counts(diagnostic_values: Mapping[str, Mapping[str, str]]) -> Dict[str, Dict[str, int]]:
    """{fallback key: {hardware id (vehicle or node): count > 0}} from the last value of each status."""
    counts: Dict[str, Dict[str, int]] = {}
    for (_, hardware_id), values in diagnostic_values.items():
        for key in FALLBACK_KEYS:
            try:
                count = int(values.get(key, 0))
            except ValueError:
                continue
            if count > 0:
                counts.setdefault(key, {})[hardware_id] = count
    return counts


def missing_steps(message_counts: Mapping[str, int], stepped_topics: List[str], steps: int) -> Dict[str, int]:
    """Stepped streams that do not hold one message per step: {topic: messages missing}."""
    return {topic: steps - message_counts.get(topic, 0) for topic in stepped_topics
            if message_counts.get(topic, 0) != steps}


def verdict(time_mode: Optional[str], end_complete: Optional[bool], end_missing: List[str],
            fallbacks: Dict[str, Dict[str, int]], gaps: Dict[str, int], lost: int = 0) -> dict:
    """``deterministic`` (None if the bag cannot tell) and the reasons it is not."""
    reasons: List[str] = []
    if time_mode is not None and time_mode != 'lockstep':
        reasons.append(f'time_mode {time_mode} (paced by the wall clock)')
    for key, per in fallbacks.items():
        reasons.append(f'{sum(per.values())} {FALLBACK_KEYS[key]}: '
                       + ', '.join(f'{who} {count}' for who, count in sorted(per.items())))
    if end_complete is False:
        reasons.append('the recording does not hold the last step of ' + (' '.join(end_missing) or 'every stream'))
    for topic, missing in sorted(gaps.items()):
        reasons.append(f'{topic}: {missing} steps missing from the recording')
    if lost:
        reasons.append(f'{lost} messages lost on the way to the recorder (DDS message_lost)')
    timeouts = fallbacks.get('late commands', {})
    known = time_mode is not None and end_complete is not None
    return {
        'deterministic': (not reasons) if known or reasons else None,
        'nondeterminism': reasons,
        'lockstep_timeouts': sum(timeouts.values()),
        'lockstep_timeout_vehicles': sorted(timeouts),
    }


# ---------------------------------------------------------------- comparing recordings


def recorded_streams(bag_dir) -> Dict[str, List[bytes]]:
    """{topic: messages in publication order} of every stepped stream and /fleet/status, each in a
    canonical CDR form (decoded and encoded again): a serializer may leave the alignment padding
    between fields uninitialized, so equal messages can differ in those bytes on the wire."""
    from rosbags.rosbag2 import Reader
    from .typestore import default_typestore
    store = default_typestore()
    streams: Dict[str, List[bytes]] = {}
    with Reader(Path(bag_dir)) as reader:
        wanted = [c for c in reader.connections
                  if c.topic == '/fleet/status' or c.topic.strip('/').partition('/')[2] in STEPPED_SUFFIXES]
        for connection, _, raw in reader.messages(connections=wanted):
            message = store.deserialize_cdr(raw, connection.msgtype)
            streams.setdefault(connection.topic, []).append(bytes(store.serialize_cdr(message, connection.msgtype)))
    return streams


def first_difference(a: Mapping[str, List[bytes]], b: Mapping[str, List[bytes]]) -> Optional[str]:
    """Where two recordings first differ (topic and message index), or None if they are identical."""
    for topic in sorted(set(a) | set(b)):
        x, y = a.get(topic, []), b.get(topic, [])
        for k, (m, n) in enumerate(zip(x, y)):
            if m != n:
                return f'{topic} message {k} differs'
        if len(x) != len(y):
            return f'{topic}: {len(x)} messages against {len(y)}'
    return None


def odometry_states(bag_dir, names: List[str], suffix: str = 'odom'):
    """(steps, n, 13) [position, quaternion w x y z, linear, angular velocity] of every ``/<v>/<suffix>``
    (odom: the navigation estimates; ground_truth/odom: the simulator's state)."""
    import numpy as np
    from .bag_reader import BagReader
    rows: Dict[str, list] = {name: [] for name in names}
    with BagReader(bag_dir) as reader:
        wanted = {f'/{name}/{suffix}' for name in names}
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, _, raw in reader.messages(connections=connections):
            m = reader.deserialize(raw, connection.msgtype)
            p, q = m.pose.pose.position, m.pose.pose.orientation
            v, w = m.twist.twist.linear, m.twist.twist.angular
            rows[connection.topic.split('/')[1]].append(
                (p.x, p.y, p.z, q.w, q.x, q.y, q.z, v.x, v.y, v.z, w.x, w.y, w.z))
    return np.stack([np.array(rows[name]) for name in names], axis=1)


def closed_loop_states(records, truth: bool = False):
    """The same (steps, n, 13) array from ``ClosedLoop.run(..., keep=True)``: the estimates (odom), or
    with ``truth`` the simulator's states (ground_truth/odom)."""
    import numpy as np
    odometry = [r.truth if truth else (r.eta_ned, r.q_ned_body, r.nu_body, r.omega_body) for r in records]
    return np.stack([np.column_stack(tuple(o)) for o in odometry])


def first_state_difference(graph, core) -> Optional[str]:
    """Where the graph's states first differ from the closed loop's, or None (bit for bit equal)."""
    import numpy as np
    if graph.shape != core.shape:
        return f'{graph.shape[0]} recorded steps against {core.shape[0]} computed'
    differing = np.argwhere(graph != core)
    if not len(differing):
        return None
    step, vehicle, column = differing[0]
    return (f'step {step}, vehicle {vehicle}, column {column}: graph {graph[step, vehicle, column]!r} '
            f'against {core[step, vehicle, column]!r} ({len(differing)} values differ)')


#: metrics.json fields that may differ between two runs of one mission: the wall clock, and where
#: the bag is. Everything else of a deterministic mission is identical.
RUN_SPECIFIC_METRICS = ('wall_time_s', 'real_time_factor', 'bag')
