"""paper_spiral_acoustic.yaml judged in the ROS-free loop over the link (the graph gives the same
states bit for bit: test/test_acoustic_link.py): the predictive topside keeps d_COLAV and the
obstacle clearance on the ground truth; the naive baseline on the same link does not; and without
navigation error the link costs the formation nothing measurable against the ideal link."""
from pathlib import Path

import numpy as np
import pytest

from auv_model.kinematics import hand_points_from_odometry
from fleet_mission.acoustic_loop import AcousticClosedLoop
from fleet_mission.closed_loop import ClosedLoop
from fleet_scenario import scenario as scn

SCENARIO = Path(__file__).resolve().parents[3] / 'config' / 'scenarios' / 'paper_spiral_acoustic.yaml'


def fly(overrides=None, loop_class=AcousticClosedLoop):
    scenario = scn.load(SCENARIO, overrides or {})
    records = loop_class(scenario).run(scenario.data['mission']['duration_s'], keep=True)
    h = scenario.data['vehicles']['hand_length_m']
    hands = np.array([hand_points_from_odometry(*r.truth, h)[0] for r in records])     # (steps, n, 3)
    gaps = np.linalg.norm(hands[:, :, None] - hands[:, None], axis=3)
    n = hands.shape[1]
    gaps[:, np.arange(n), np.arange(n)] = np.inf
    obstacle = scenario.data['environment']['obstacles'][0]
    clearance = np.linalg.norm(hands[:, :, :2] - np.asarray(obstacle['position_ned'][:2]), axis=2) - \
        obstacle['radius_m']
    last = [r.status for r in records if r.status is not None][-1]
    return {'min_distance_m': gaps.min(), 'clearance_m': clearance.min(), 'formation_m': last.formation_error,
            'path_m': last.path_error}


@pytest.fixture(scope='module')
def predictive():
    return fly()


def test_the_predictive_topside_keeps_d_colav_and_the_clearance_on_the_truth(predictive):
    assert predictive['min_distance_m'] >= 9.5
    assert predictive['clearance_m'] >= 10.0


def test_the_naive_topside_on_the_same_link_loses_d_colav():
    assert fly({'comms.planner': 'naive'})['min_distance_m'] < 9.5


def test_without_navigation_error_the_link_costs_the_formation_nothing_measurable():
    over_link = fly({'navigation.mode': 'ideal'})
    ideal = fly({'navigation.mode': 'ideal', 'comms.mode': 'ideal'}, loop_class=ClosedLoop)
    assert over_link['formation_m'] < 0.1 and over_link['path_m'] < 0.1
    assert ideal['formation_m'] < 0.1 and ideal['path_m'] < 0.1
    assert over_link['min_distance_m'] >= 9.5
