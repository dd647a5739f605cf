"""The topics of a mission, and what each record profile (mission.record_profile) keeps of them.

One table for the recorder's command line (fleet_mission) and for the report, which names a
topic missing only if the bag's profile records it.
"""
from __future__ import annotations

from typing import Dict, Iterable, List, Tuple

#: Streams that carry a lockstep step, per vehicle (plus the supervisor's /fleet/status).
STEPPED_SUFFIXES = ('odom', 'ground_truth/odom', 'water_velocity', 'hand_accel_cmd', 'wrench_cmd', 'hand_state')
#: The fleet topics of a mission (each vehicle adds its STEPPED_SUFFIXES).
FLEET_TOPICS = ('/clock', '/tf', '/tf_static', '/robot_description', '/obstacles', '/fleet/status',
                '/fleet/path', '/fleet/markers', '/diagnostics')
#: record profile -> (fleet topics, per-vehicle suffixes) the bag holds. Every profile keeps the
#: state streams (odom, ground_truth/odom, water_velocity): the simulator's first state waits for the
#: recorder's readers on them, and the report's metrics start from them (the truth judges the
#: mission, odom is what the vehicles knew). 'states' keeps hand_state (the hand points, the actuator
#: metrics) and drops the commands, /tf (the truth ground_truth/odom carries) and markers.
RECORD_PROFILE_TOPICS: Dict[str, Tuple[Tuple[str, ...], Tuple[str, ...]]] = {
    'all': (FLEET_TOPICS, STEPPED_SUFFIXES),
    'states': (tuple(t for t in FLEET_TOPICS if t not in ('/tf', '/fleet/markers')),
               ('odom', 'ground_truth/odom', 'water_velocity', 'hand_state')),
    'minimal': (('/clock', '/obstacles', '/fleet/status', '/fleet/path', '/diagnostics'),
                ('odom', 'ground_truth/odom', 'water_velocity')),
}


def mission_topics(vehicles: Iterable[str], profile: str = 'all') -> List[str]:
    """Every topic a mission of these vehicles records with this record profile."""
    fleet, per_vehicle = RECORD_PROFILE_TOPICS[profile]
    return list(fleet) + [f'/{name.strip("/")}/{suffix}' for name in vehicles for suffix in per_vehicle]
