"""Generated formation slots (fleet_scenario.formation) and the shipped 200-vehicle scenario."""
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from fleet_scenario import formation
from fleet_scenario import scenario as scn

REPO = Path(__file__).resolve().parents[3]
FLEET_200 = REPO / 'config' / 'scenarios' / 'fleet_200.yaml'

CASES = [('line_abreast', n, None) for n in (1, 2, 3, 10, 200)] + \
    [('grid', n, c) for n, c in ((1, None), (5, None), (12, 4), (13, 4), (199, 20), (200, 20), (200, None),
                                 (7, 1), (7, 30))]


def distances(points):
    """Every pair's distance, one pair at a time (the definition the vectorized helper must meet)."""
    return [math.dist(a, b) for a, b in itertools.combinations(points.tolist(), 2)]


@pytest.mark.parametrize('kind,n,columns', CASES)
def test_slots_count_sum_to_zero_and_keep_the_spacing(kind, n, columns):
    slots = formation.pattern_slots(kind, n, 15.0, columns)
    assert slots.shape == (n, 3) and np.all(np.isfinite(slots))
    assert np.linalg.norm(slots.sum(axis=0)) < 1e-9              # the formation task needs sum zero (24)
    assert np.all(slots[:, 2] == 0.0)                             # a level pattern
    if n > 1:
        assert min(distances(slots)) == pytest.approx(15.0, rel=1e-12)   # neighbours exactly 15 m apart
        assert formation.min_pair_distance(slots) == pytest.approx(min(distances(slots)), rel=1e-12)


def test_a_line_abreast_is_one_row_across_the_track():
    slots = formation.pattern_slots('line_abreast', 4, 10.0)
    assert slots.tolist() == [[0.0, -15.0, 0.0], [0.0, -5.0, 0.0], [0.0, 5.0, 0.0], [0.0, 15.0, 0.0]]


def test_a_grid_has_full_rows_one_behind_the_other_and_a_centred_last_row():
    slots = formation.pattern_slots('grid', 5, 10.0, columns=3)
    rows = sorted({x for x in slots[:, 0]}, reverse=True)
    assert len(rows) == 2 and rows[0] - rows[1] == pytest.approx(10.0)
    front = slots[slots[:, 0] == rows[0]]
    back = slots[slots[:, 0] == rows[1]]
    assert front[:, 1].tolist() == [-10.0, 0.0, 10.0] and back[:, 1].tolist() == [-5.0, 5.0]
    # the front row first, in slot order; the centroid is the origin
    assert slots[0, 0] == rows[0] and slots[-1, 0] == rows[1]
    assert formation.default_columns(200) == 15 and formation.default_columns(1) == 1


def test_bad_pattern_arguments_are_refused_naming_them():
    with pytest.raises(ValueError, match='pattern type'):
        formation.pattern_slots('circle', 5, 10.0)
    with pytest.raises(ValueError, match='at least one vehicle'):
        formation.pattern_slots('grid', 0, 10.0)
    for spacing in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match='spacing_m'):
            formation.pattern_slots('grid', 5, spacing)
    with pytest.raises(ValueError, match='columns'):
        formation.pattern_slots('grid', 5, 10.0, columns=0)


def test_the_start_turns_the_slots_to_the_heading():
    slots = np.array([[2.0, 1.0, 3.0], [-2.0, -1.0, -3.0]])
    assert np.array_equal(formation.hand_offsets_at_heading(slots, 0.0), slots)
    # heading east: ahead is east (+y), the right-hand side south (-x); down stays down
    np.testing.assert_allclose(formation.hand_offsets_at_heading(slots, 90.0),
                               [[-1.0, 2.0, 3.0], [1.0, -2.0, -3.0]], atol=1e-15)
    turned = formation.hand_offsets_at_heading(formation.pattern_slots('grid', 30, 12.0), 37.0)
    assert formation.min_pair_distance(turned) == pytest.approx(12.0, rel=1e-12)    # a rotation


def test_slots_of_a_written_section():
    listed = [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]
    assert formation.slots_of({'offsets_path': listed}, 2).tolist() == listed
    assert np.array_equal(formation.slots_of({'pattern': {'type': 'grid', 'spacing_m': 15.0, 'columns': 20}}, 200),
                          formation.pattern_slots('grid', 200, 15.0, 20))
    with pytest.raises(ValueError, match='formation.pattern'):
        formation.slots_of({'pattern': {'type': 'grid'}}, 200)
    with pytest.raises(ValueError, match='formation.pattern'):
        formation.slots_of({'pattern': {'type': 'grid', 'spacing_m': 15.0}}, None)
    with pytest.raises(ValueError, match='formation.offsets_path'):
        formation.slots_of({}, 3)
    assert formation.min_pair_distance(np.zeros((1, 3))) == math.inf


def test_the_shipped_200_vehicle_scenario():
    sc = scn.load(FLEET_200)
    d = sc.data
    slots = np.asarray(d['formation']['offsets_path'])
    assert sc.n == 200 == len(slots) == len(d['initial']['hand_offsets_ned'])
    assert np.linalg.norm(slots.sum(axis=0)) < 1e-9
    # d_COLAV respected by the slots with margin, and the fleet starts in them
    d_colav = d['supervisor']['d_colav_m']
    assert formation.min_pair_distance(slots) >= d_colav + 4.0
    np.testing.assert_allclose(sc.initial_hand_positions(), np.asarray(d['initial']['barycenter_ned']) +
                               formation.hand_offsets_at_heading(slots, d['initial']['heading_deg']))
    assert not d['environment']['obstacles'] and d['mission']['process_layout'] == 'single'
    assert scn.feasibility_warnings(sc) == []
