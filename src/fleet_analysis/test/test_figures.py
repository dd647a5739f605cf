"""The report's figures say what happened at a glance: every claim checked on the drawn figure.

Missions are built in memory (MissionData), each shaped to provoke one way a figure can mislead:
two loops over the same circle (time labels on top of each other), a climb (invisible from
above), identical vehicles (curves hiding each other), an error of 1e-13 m (noise that looks
like spikes on a linear axis), a moving obstacle (ghost positions without times), a vehicle
whose last message was not recorded (its final marker missing)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fleet_analysis import report
from fleet_analysis.report import MissionData, ObstacleData, StatusData, VehicleData

DT = 0.5
NAMES = ['auv0', 'auv1', 'auv2']


def vehicle(name, t, positions, rates=None):
    n = len(t)
    rates = np.zeros((n, 3)) if rates is None else rates
    return VehicleData(name, t=t, position=positions, quaternion=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                       velocity=np.zeros((n, 3)), angular_rate=rates, hand_t=t, hand_position=positions,
                       thrust_n=np.zeros(n), saturated=np.zeros((n, 3), dtype=bool),
                       failsafe=np.zeros(n, dtype=bool))


def status(t, formation_error, path_error, barycenter):
    n = len(t)
    flags = np.zeros(n, dtype=bool)
    return StatusData(t=t, xi=t.copy(), path_error_m=path_error, formation_error_m=formation_error,
                      min_inter_vehicle_distance_m=np.full(n, 10.0), barycenter=barycenter,
                      path_point=barycenter, colav_active=flags, formation_active=~flags,
                      path_following_active=~flags, obstacle_avoidance_active=flags,
                      avoided_obstacle_id=[''] * n, vehicle_names=list(NAMES), stale_vehicles=[],
                      rejected_messages=0)


def mission(duration_s=200.0, climb_mps=0.0, loop_s=100.0, identical_rates=False,
            formation_error=None, obstacles=None):
    """Three vehicles on concentric circles (radius 40, 50, 60 m, one turn per loop_s)."""
    t = np.arange(0.0, duration_s + 1e-9, DT)
    angle = 2 * math.pi * t / loop_s
    vehicles = {}
    for k, name in enumerate(NAMES):
        r = 40.0 + 10.0 * k
        p = np.stack([r * np.cos(angle), r * np.sin(angle), 20.0 + 2.0 * k - climb_mps * t], axis=1)
        rates = np.zeros((len(t), 3))
        rates[:, 2] = 2 * math.pi / loop_s * (1.0 if identical_rates else 1.0 + 0.3 * k) + 0.01 * np.sin(t)
        vehicles[name] = vehicle(name, t, p, rates)
    barycenter = np.mean([v.position for v in vehicles.values()], axis=0)
    fe = np.exp(-t / 20.0) * 30.0 if formation_error is None else formation_error(t)
    return MissionData(
        bag_dir=Path('/nonexistent'), vehicles=list(NAMES), vehicle=vehicles,
        status=status(t, fe, np.full(len(t), 0.5), barycenter), obstacles=obstacles or {}, path=None,
        message_counts={}, topic_types={}, log_span_ns=(0, int(duration_s * 1e8)),
        state_log_span_ns=(0, int(duration_s * 1e8)), sim_span_s=(0.0, float(t[-1])),
        custom_data={'scenario': 'made_up'}, storage='mcap')


def panel_titles(fig):
    return [ax.get_title(loc='left') for ax in fig.axes]


def texts(ax):
    return [t.get_text() for t in ax.texts]


def main_axes(fig):
    return fig.axes[0]


# ---------------------------------------------------------------------------------------------- trajectories
def test_a_climb_gets_a_depth_panel_and_a_flat_mission_does_not():
    flat = report.draw_trajectories(mission(climb_mps=0.0))
    climbing = report.draw_trajectories(mission(climb_mps=0.05))
    assert panel_titles(flat) == ['(a) north-east plane']
    assert panel_titles(climbing)[0] == '(a) north-east plane'
    assert panel_titles(climbing)[1].startswith('(b) depth')
    depth_ax = climbing.axes[1]
    assert depth_ax.yaxis_inverted()                    # deeper is lower on the page
    lines = {line.get_label(): line for line in depth_ax.get_lines()}
    assert np.ptp(lines['auv0'].get_ydata()) == pytest.approx(0.05 * 200.0)


def test_time_labels_of_two_loops_over_the_same_place_do_not_overlap():
    fig = report.draw_trajectories(mission(duration_s=200.0, loop_s=100.0))   # 0 s and 100 s coincide
    ax = main_axes(fig)
    labels = [t for t in ax.texts if t.get_text().endswith(' s') or t.get_text().endswith('(end)')]
    assert sorted(t.get_text() for t in labels) == sorted(['0 s', '50 s', '100 s', '150 s', '200 s (end)'])
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in labels]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (labels[i].get_text(), labels[j].get_text())


def final_markers(ax):
    return [line for line in ax.get_lines() if line.get_marker() == 'D']


def test_final_positions_are_drawn_even_without_a_vehicles_last_message():
    data = mission(duration_s=200.0)
    v = data.vehicle['auv1']                         # its last hand_state was not recorded
    for attr in ('t', 'position', 'quaternion', 'velocity', 'angular_rate', 'hand_t', 'hand_position',
                 'thrust_n', 'saturated', 'failsafe'):
        setattr(v, attr, getattr(v, attr)[:-1])
    ax = main_axes(report.draw_trajectories(data))
    finals = final_markers(ax)
    assert len(finals) == 3
    at = {tuple(np.round([m.get_xdata()[0], m.get_ydata()[0]], 6)) for m in finals}
    assert (round(v.hand_position[-1, 1], 6), round(v.hand_position[-1, 0], 6)) in at
    # and the 200 s markers of all three are there: no square missing at the last period
    squares = [line for line in ax.get_lines() if line.get_marker() == 's']
    assert len(squares) == 3 * 4                      # 0, 50, 100, 150 s


def moving_obstacle():
    stamp = np.array([0.0])
    return {'drifter': ObstacleData('drifter', stamp, np.array([[0.0, -100.0, 20.0]]),
                                    np.array([[0.0, 0.5, 0.0]]), np.array([5.0]), np.array([10.0]))}


def test_a_moving_obstacles_ghost_positions_carry_their_times_and_the_closest_approach_is_shown():
    data = mission(duration_s=200.0, obstacles=moving_obstacle())
    ax = main_axes(report.draw_trajectories(data))
    obstacle = data.obstacles['drifter']
    for tm in (0.0, 50.0, 100.0, 150.0):
        centre = obstacle.position_at(tm)
        under = (centre[1], centre[0] - obstacle.radius_m[0])          # just under the disc
        assert any(t.get_text() == f'{tm:.0f} s' and np.allclose(t.xy, under) for t in ax.texts), tm
    clearance = report.compute_metrics(data)['min_obstacle_clearance_m']
    closest = [t for t in texts(ax) if t.startswith('closest:')]
    assert len(closest) == 1 and f'clearance {clearance:.1f} m' in closest[0], closest


# ---------------------------------------------------------------------------------------------- time series
def test_identical_curves_are_one_line_naming_all_of_them():
    fig = report.draw_timeseries(mission(identical_rates=True))
    rates = fig.axes[2]                               # (c) yaw rate r
    labels = [line.get_label() for line in rates.get_lines() if not line.get_label().startswith('_')]
    assert labels == ['auv0 = auv1 = auv2 (overlapping)']
    different = report.draw_timeseries(mission(identical_rates=False)).axes[2]
    lines = [line for line in different.get_lines() if not line.get_label().startswith('_')]
    assert [line.get_label() for line in lines] == NAMES
    assert len({str(line.get_linestyle()) for line in lines}) == 3      # told apart without colour too


def test_an_error_of_numerical_noise_is_drawn_on_the_floor_of_a_log_axis():
    fig = report.draw_timeseries(mission(formation_error=lambda t: 1e-13 * (1.0 + np.sin(t) ** 2)))
    ax = fig.axes[3]
    assert ax.get_title(loc='left') == '(d) formation error' and ax.get_yscale() == 'log'
    error = [line for line in ax.get_lines() if line.get_label() == '||sigma_2 - sigma_d2||'][0]
    assert np.all(error.get_ydata() == report.ERROR_FLOOR_M)
    assert any('all values below the floor' in t for t in texts(ax))
    assert ax.get_ylim()[0] < report.ERROR_FLOOR_M


def test_a_converging_error_keeps_its_values_above_the_floor():
    fig = report.draw_timeseries(mission())
    ax = fig.axes[3]
    error = [line for line in ax.get_lines() if line.get_label() == '||sigma_2 - sigma_d2||'][0]
    t = error.get_xdata()
    expected = np.maximum(30.0 * np.exp(-t / 20.0), report.ERROR_FLOOR_M)
    np.testing.assert_allclose(error.get_ydata(), expected)
    assert not any('below the floor' in s for s in texts(ax))


def test_every_panel_is_described_next_to_the_png(tmp_path):
    data = mission(climb_mps=0.05)
    png = report.plot_timeseries(data, tmp_path / 'timeseries.png', d_colav_m=10.0)
    description = json.loads((tmp_path / 'timeseries.figure.json').read_text())
    assert description['title'] == 'Time series - made_up'
    assert [p['title'] for p in description['panels']] == [
        '(a) roll rate p', '(b) pitch rate q', '(c) yaw rate r', '(d) formation error',
        '(e) inter-vehicle distances (hand points)', '(f) path-following error',
        '(g) Theorem 4 margins alpha_y, alpha_z (65), min over vehicles']
    assert [p['yscale'] for p in description['panels']] == ['linear'] * 3 + ['log', 'linear', 'log', 'linear']
    assert [p['xlabel'] for p in description['panels']] == [''] * 6 + ['sim time [s]']
    from matplotlib.image import imread
    height, width = imread(png).shape[:2]
    assert description['size_px'] == [width, height]
    report.plot_trajectories(data, tmp_path / 'trajectories.png')
    traj = json.loads((tmp_path / 'trajectories.figure.json').read_text())
    assert traj['title'] == 'Trajectories - made_up' and len(traj['panels']) == 2


# ---------------------------------------------------------------------------------------------- a large fleet
def large_fleet(n=60, duration_s=20.0):
    """n vehicles in a row 15 m apart sailing north; vehicles 7 and 8 close to 4 m at t = 10 s."""
    t = np.arange(0.0, duration_s + 1e-9, DT)
    names = [f'auv{k}' for k in range(n)]
    vehicles = {}
    for k, name in enumerate(names):
        p = np.stack([t, np.full(len(t), 15.0 * k), np.full(len(t), 20.0)], axis=1)
        if k == 8:
            p[:, 1] -= 11.0 * np.exp(-((t - 10.0) / 2.0) ** 2)
        vehicles[name] = vehicle(name, t, p, rates=np.full((len(t), 3), 0.01 * k))
    barycenter = np.mean([v.position for v in vehicles.values()], axis=0)
    data = MissionData(
        bag_dir=Path('/nonexistent'), vehicles=names, vehicle=vehicles,
        status=status(t, np.full(len(t), 0.1), np.full(len(t), 0.5), barycenter), obstacles={}, path=None,
        message_counts={}, topic_types={}, log_span_ns=(0, int(duration_s * 1e8)),
        state_log_span_ns=(0, int(duration_s * 1e8)), sim_span_s=(0.0, float(t[-1])),
        custom_data={'scenario': 'made_up'}, storage='mcap')
    data.status.vehicle_names[:] = names
    return data


def test_the_closest_pair_series_is_the_minimum_over_every_pair():
    data = large_fleet()
    t, d = report.closest_pair_series(data, chunk=7)          # chunks that do not divide the stamps
    pairs = report.pair_distances(data)
    expected = np.min(np.stack([pairs[key][1] for key in pairs]), axis=0)
    assert np.array_equal(t, data.vehicle['auv0'].t)
    np.testing.assert_allclose(d, expected, rtol=1e-12)
    assert d.min() == pytest.approx(4.0, abs=1e-9) and t[np.argmin(d)] == 10.0
    one = large_fleet(n=1)
    assert [len(a) for a in report.closest_pair_series(one)] == [0, 0]


def legend_texts(ax):
    legend = ax.get_legend()
    return [] if legend is None else [t.get_text() for t in legend.get_texts()]


def test_a_large_fleet_has_one_legend_entry_for_its_vehicles_and_its_closest_pair():
    data = large_fleet()
    assert len(data.vehicles) > report.LEGEND_MAX_VEHICLES
    trajectories = report.draw_trajectories(data)
    assert sum('vehicles' in text for text in legend_texts(main_axes(trajectories))) == 1
    assert len(legend_texts(main_axes(trajectories))) <= 5
    assert len(main_axes(trajectories).get_lines()) >= 2 * len(data.vehicles)    # still every trajectory
    series = report.draw_timeseries(data, d_colav_m=10.0)
    for ax in series.axes[:3]:                                                    # the rate panels
        assert legend_texts(ax) == ['60 vehicles, one line each'] and len(ax.get_lines()) == 60
    distances = series.axes[4]
    assert legend_texts(distances) == ['closest pair at each stamp (of 1770 pairs)', 'd_COLAV = 10 m']
    closest = distances.get_lines()[0].get_ydata()
    assert min(closest) == pytest.approx(4.0, abs=1e-9)
