"""The shipped 200-vehicle scenario flown through the ROS-free closed loop (fleet_mission.closed_loop:
the nodes' own functions in lockstep order) for the first 10 s of its mission: the scenario is
valid, every state, command and status is finite, no two hand points come closer than
d_COLAV - 0.5 m, and the fleet is moving onto the path in formation.

10 s (101 steps) keeps it cheap for `make test` (about 40 ms of CPU a step: 200 hand-position
controllers one vehicle at a time, as the nodes run them); the whole mission is `make mission`."""
from pathlib import Path

import numpy as np
import pytest

from auv_model.kinematics import hand_points_from_odometry
from fleet_mission.closed_loop import ClosedLoop
from fleet_scenario import formation
from fleet_scenario import scenario as scn

REPO = Path(__file__).resolve().parents[3]
FLEET_200 = REPO / 'config' / 'scenarios' / 'fleet_200.yaml'
SIM_S = 10.0


@pytest.fixture(scope='module')
def flown():
    sc = scn.load(FLEET_200)
    loop = ClosedLoop(sc)
    return sc, loop, loop.run(SIM_S, keep=True)


def test_every_step_is_finite(flown):
    sc, loop, records = flown
    assert loop.n == sc.n == 200 and len(records) == 101
    for r in records:
        for name in ('eta_ned', 'q_ned_body', 'nu_body', 'omega_body', 'mu_ned', 'tau', 'hand_position_ned'):
            value = getattr(r, name)
            assert value.shape[0] == 200 and np.all(np.isfinite(value)), (r.t_ns, name)
        assert not r.failsafe.any(), r.t_ns
        # the supervisor updates every step (10 Hz state and supervisor rate), and its output is finite
        assert r.status is not None and np.isfinite(r.status.formation_error) and np.isfinite(r.status.xi)


def test_no_two_hand_points_come_closer_than_d_colav(flown):
    sc, loop, records = flown
    d_colav = sc.data['supervisor']['d_colav_m']
    closest = []
    for r in records:
        hand, _ = hand_points_from_odometry(r.eta_ned, r.q_ned_body, r.nu_body, r.omega_body, loop.h)
        closest.append(formation.min_pair_distance(hand))
    assert min(closest) >= d_colav - 0.5, (min(closest), int(np.argmin(closest)))
    assert not any(r.status.colav_active for r in records)       # 15 m slots: COLAV never needed


def test_the_fleet_moves_onto_the_path_in_formation(flown):
    sc, loop, records = flown
    first, last = records[0].status, records[-1].status
    assert last.xi - first.xi > 0.6 * SIM_S * sc.data['supervisor']['u_los_mps']   # along the path
    assert last.path_error < first.path_error                                       # 10 m off at the start
    assert last.formation_error < 0.01                      # it started in its slots and keeps them
