"""paper_spiral_acoustic.yaml judged in the ROS-free loop over the link, by the metrics the report
gives a recorded mission (fleet_mission.campaign.core_engine; the loop is the graph's mission bit for
bit: test/test_acoustic_link.py). Over DVL/INS navigation and a 4 s TDMA cycle with 10 % loss, the
predictive topside keeps d_COLAV and the obstacle clearance on the ground truth and brings the
formation and the path to within 0.1 m of where the vehicles' own estimates want them; the naive
baseline on the same link does not keep d_COLAV; without navigation error the link costs nothing
measurable against the ideal link."""
from pathlib import Path

import pytest

from fleet_mission.campaign.core_engine import core_metrics
from fleet_scenario import scenario as scn

SCENARIO = Path(__file__).resolve().parents[3] / 'config' / 'scenarios' / 'paper_spiral_acoustic.yaml'


def metrics(**overrides):
    found = core_metrics(scn.load(SCENARIO, overrides))
    return found[0] if isinstance(found, tuple) else found


@pytest.fixture(scope='module')
def predictive():
    return metrics()


def test_the_predictive_topside_keeps_d_colav_and_the_clearance_on_the_truth(predictive):
    assert predictive['min_inter_vehicle_distance_m'] >= 9.5
    assert predictive['min_inter_vehicle_distance_body_m'] > 0.0       # reported, not judged
    assert predictive['min_obstacle_clearance_m'] >= 10.0


def test_the_formation_and_the_path_settle_in_the_vehicles_own_estimates(predictive):
    assert predictive['formation_error_final_estimate_m'] < 0.1
    assert predictive['path_error_final_estimate_m'] < 0.1
    assert predictive['navigation_error_max_horizontal_m'] > 0.1        # and the navigation does err


def test_the_naive_topside_on_the_same_link_loses_d_colav():
    assert metrics(**{'comms.planner': 'naive'})['min_inter_vehicle_distance_m'] < 9.5


def test_without_navigation_error_the_link_is_as_good_as_the_ideal_one():
    over_link = metrics(**{'navigation.mode': 'ideal'})
    ideal = metrics(**{'navigation.mode': 'ideal', 'comms.mode': 'ideal'})
    for m in (over_link, ideal):
        assert m['formation_error_final_m'] < 0.1 and m['path_error_final_m'] < 0.1
        assert m['min_inter_vehicle_distance_m'] >= 9.5 and m['min_obstacle_clearance_m'] >= 10.0
