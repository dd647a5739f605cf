"""Campaign files (fleet_mission.campaign.spec): the grid / random / repeat expansion, derived
fields, validation of every generated scenario (naming the run and the field), run keys; and the
campaign report from run folders written by hand (fleet_mission.campaign.report). No ROS, no Dask."""
import csv
import json
import math
from pathlib import Path

import pytest
import yaml

from fleet_mission.campaign import report as creport
from fleet_mission.campaign import spec

REPO = Path(__file__).resolve().parents[3]
PAPER = REPO / 'config' / 'scenarios' / 'paper_spiral.yaml'
CAMPAIGNS = REPO / 'config' / 'campaigns'


def build(**sections):
    engine = sections.pop('engine', 'graph')
    return spec.build({'name': 'test', 'base': str(PAPER), **sections}, None, engine, 'code-1')


def problems(**sections):
    with pytest.raises(spec.CampaignError) as info:
        build(**sections)
    return info.value.errors


def test_the_grid_is_full_factorial_in_file_order():
    c = build(grid={'supervisor.gains.lambda_p2': [0.1, 0.2, 0.3], 'initial.heading_deg': [0.0, 10.0]})
    assert len(c.runs) == 6 and c.axes == ['supervisor.gains.lambda_p2', 'initial.heading_deg']
    assert [tuple(r.varied.values()) for r in c.runs[:3]] == [(0.1, 0.0), (0.1, 10.0), (0.2, 0.0)]
    assert c.runs[4].data['supervisor']['gains']['lambda_p2'] == 0.3
    assert c.runs[4].data['initial']['heading_deg'] == 0.0
    assert len({r.key for r in c.runs}) == 6


def test_derived_current_from_speed_and_direction():
    c = build(grid={'speed': [0.5], 'direction': [0, 90, 225]},
              derive={'environment.current_ned': {'polar_ned': ['speed', 'direction', 0.1]}})
    currents = [r.data['environment']['current_ned'] for r in c.runs]
    assert currents[0] == [0.5, 0.0, 0.1] and currents[1] == [0.0, 0.5, 0.1]
    assert currents[2] == pytest.approx([-0.5 / math.sqrt(2), -0.5 / math.sqrt(2), 0.1])
    assert c.runs[1].varied['environment.current_ned'] == [0.0, 0.5, 0.1]


def test_derived_scalars_scale_a_variable():
    c = build(set={'comms.mode': 'acoustic', 'comms.bit_rate_bps': 32000.0, 'comms.max_frame_bytes': 1024},
              grid={'cycle_s': [0.1, 8.0]},
              derive={'comms.tdma.vehicle_slot_s': {'scale': ['cycle_s', 0.125, 0.0]},
                      'comms.tdma.topside_slot_s': {'scale': ['cycle_s', 0.625, 0]},
                      'comms.plan_horizon_s': {'scale': ['cycle_s', 2, 0.1]}})
    comms = [r.data['comms'] for r in c.runs]
    assert [x['tdma']['vehicle_slot_s'] for x in comms] == [0.0125, 1.0]
    assert [x['tdma']['topside_slot_s'] for x in comms] == [0.0625, 5.0]
    assert [x['plan_horizon_s'] for x in comms] == [0.3, 16.1]     # rounded: not 0.30000000000000004
    assert c.runs[1].varied['comms.plan_horizon_s'] == 16.1


def test_the_same_scenario_twice_is_one_mission():
    c = build(grid={'speed': [0.0, 0.2], 'direction': [0, 180]},
              derive={'environment.current_ned': {'polar_ned': ['speed', 'direction', 0.0]}})
    assert [r.same_as for r in c.runs] == [None, 0, None, None]
    assert c.runs[1].key == c.runs[0].key


def test_random_draws_are_reproducible_and_around_the_base():
    fields = {'initial.heading_deg': {'uniform': [-30, 30]},
              'initial.barycenter_ned': {'normal': {'std': [0.0, 0.0, 1.0]}},
              'initial.hand_offsets_ned': {'uniform': {'low': -1.0, 'high': 1.0}, 'relative': True},
              'vehicles.actuation': {'choice': ['moments', 'fins']}}
    a = build(random={'seed': 3, 'runs': 20, 'fields': fields})
    b = build(random={'seed': 3, 'runs': 20, 'fields': fields})
    assert [r.key for r in a.runs] == [r.key for r in b.runs]
    base = yaml.safe_load(PAPER.read_text())['initial']
    headings = [r.varied['initial.heading_deg'] for r in a.runs]
    assert all(-30 <= h <= 30 for h in headings) and len(set(headings)) == 20
    for r in a.runs:
        bary = r.data['initial']['barycenter_ned']
        assert bary[:2] == base['barycenter_ned'][:2] and bary[2] != base['barycenter_ned'][2]
        offsets = r.data['initial']['hand_offsets_ned']
        assert all(abs(o - b0) <= 1.0 for row, row0 in zip(offsets, base['hand_offsets_ned'])
                   for o, b0 in zip(row, row0))
    assert {r.data['vehicles']['actuation'] for r in a.runs} == {'moments', 'fins'}
    other = build(random={'seed': 4, 'runs': 20, 'fields': fields})
    assert other.runs[0].varied != a.runs[0].varied


def test_grid_times_draws_times_repeats():
    c = build(grid={'supervisor.k_xi': [0.5, 1.0]},
              random={'seed': 1, 'runs': 3, 'fields': {'initial.heading_deg': {'uniform': [-5, 5]}}},
              repeat={'runs': 2, 'seed': 9})
    assert len(c.runs) == 12
    # the same draws at every grid point, each with the same repeat seeds
    assert [r.varied['initial.heading_deg'] for r in c.runs[:6]] == [r.varied['initial.heading_deg']
                                                                     for r in c.runs[6:]]
    seeds = [r.seed for r in c.runs[:2]]
    assert seeds[0] != seeds[1] and [r.seed for r in c.runs[2:4]] == seeds
    assert c.runs[0].data['seed'] == seeds[0]


def test_every_invalid_generated_scenario_is_named_with_its_run_and_field():
    errors = problems(grid={'supervisor.gains.lambda_p2': [0.25, -1.0, 5000.0]})
    assert len(errors) == 2
    assert errors[0].startswith('run 1 (supervisor.gains.lambda_p2=-1.0): supervisor.gains.lambda_p2: ')
    assert errors[1].startswith('run 2 (supervisor.gains.lambda_p2=5000.0): supervisor.gains.lambda_p2: ')


@pytest.mark.parametrize('sections, expected', [
    ({'grid': {'environment.curent_ned': [[0, 0, 0]]}}, "grid.environment.curent_ned: unknown scenario field"),
    ({'grid': {'speed': [1.0]}}, 'grid.speed: not a scenario field'),
    ({'grid': {'supervisor.k_xi': []}}, 'grid.supervisor.k_xi: expected a non-empty list'),
    ({'set': {'mission.duraton_s': 5}}, 'set.mission.duraton_s: unknown scenario field'),
    ({'derive': {'environment.current_ned': {'polar_ned': ['v', 0, 0]}}}, "derive.environment.current_ned: 'v' is "
                                                                          'not a variable'),
    ({'derive': {'comms.plan_horizon_s': {'scale': ['x', 2]}}},
     'derive.comms.plan_horizon_s.scale: expected 3 arguments'),
    ({'derive': {'comms.plan_horizon_s': {'offset': [1, 2, 3]}}}, 'or {scale: [x, factor, offset]}'),
    ({'random': {'runs': 2, 'fields': {'initial.heading_deg': {'uniform': [5, -5]}}}}, 'high must be >= low'),
    ({'random': {'runs': 2, 'fields': {'initial.heading_deg': {'poisson': 3}}}}, 'give exactly one of'),
    ({'success': {'min_inter_vehicle_distance_m': 'at least 9'}}, 'success.min_inter_vehicle_distance_m: expected'),
    ({'base': 'missing.yaml'}, "base: cannot read 'missing.yaml'"),
    ({'colour': 'red'}, 'colour: unknown key'),
    ({'grid': {'seed': [1, 2]}, 'repeat': 2}, 'repeat: the seed is also varied'),
])
def test_a_wrong_campaign_file_is_refused_with_where(sections, expected):
    assert any(expected in e for e in problems(**sections)), problems(**sections)


def test_engine_core_needs_lockstep_missions():
    errors = problems(grid={'simulation.time_mode': ['lockstep', 'realtime']}, engine='core')
    assert errors == ['run 1 (simulation.time_mode="realtime"): simulation.time_mode: engine core runs lockstep '
                      'missions only (the closed loop is the lockstep graph)']


def test_an_invalid_draw_can_be_recorded_as_a_failed_run_instead():
    # a barycenter drawn far below the seabed of the allowed range is no problem; a heading beyond 180 is
    fields = {'initial.heading_deg': {'uniform': [170, 250]}}
    with pytest.raises(spec.CampaignError):
        build(random={'seed': 2, 'runs': 6, 'fields': fields})
    c = build(random={'seed': 2, 'runs': 6, 'fields': fields, 'invalid': 'record'})
    bad = [r for r in c.runs if r.problem]
    assert bad and all(r.data is None and r.problem.startswith('initial.heading_deg:') for r in bad)
    assert len(bad) < 6


def test_the_key_follows_what_decides_the_result(tmp_path):
    one = build(grid={'supervisor.k_xi': [0.5]}).runs[0].key
    assert build(grid={'supervisor.k_xi': [0.5]}).runs[0].key == one
    assert build(grid={'supervisor.k_xi': [0.6]}).runs[0].key != one
    assert spec.build({'name': 'other', 'base': str(PAPER), 'grid': {'supervisor.k_xi': [0.5]}}, None, 'core',
                      'code-1').runs[0].key != one
    assert spec.build({'name': 'test', 'base': str(PAPER), 'grid': {'supervisor.k_xi': [0.5]}}, None, 'graph',
                      'code-2').runs[0].key != one
    # the vehicle file by its content: the same file elsewhere gives the same key, another content not
    data = yaml.safe_load(PAPER.read_text())
    model = tmp_path / 'model.yaml'
    model.write_text((REPO / 'config' / 'vehicles' / 'lauv_nominal.yaml').read_text())
    data['vehicles']['model'] = str(model)
    data['supervisor']['k_xi'] = 0.5
    assert spec.build({'name': 'x', 'base': data}, None, 'graph', 'code-1').runs[0].key == one
    model.write_text(model.read_text() + '\n# changed\n')
    assert spec.build({'name': 'x', 'base': data}, None, 'graph', 'code-1').runs[0].key != one


def test_model_files_in_the_campaign_are_relative_to_it(tmp_path):
    (tmp_path / 'campaigns').mkdir()
    path = tmp_path / 'campaigns' / 'c.yaml'
    path.write_text(yaml.safe_dump({'name': 'c', 'base': str(PAPER),
                                    'grid': {'vehicles.model': [str(REPO / 'config/vehicles/lauv_vsim.yaml'),
                                                                '../lauv.yaml']}}))
    errors = pytest.raises(spec.CampaignError, spec.load, path).value.errors
    assert errors == [f"run 1 (vehicles.model=\"../lauv.yaml\"): vehicles.model: file "
                      f"'{tmp_path / 'lauv.yaml'}' not found (resolved to {tmp_path / 'lauv.yaml'})"]


@pytest.mark.parametrize('name, runs', [('paper_current_sweep.yaml', 56), ('paper_monte_carlo.yaml', 50),
                                        ('model_mismatch.yaml', 4)])
def test_the_shipped_campaigns_are_valid(name, runs):
    c = spec.load(CAMPAIGNS / name)
    assert len(c.runs) == runs


# ------------------------------------------------------------------ the report from run folders
def _campaign_folder(tmp_path, outcomes):
    """A campaign folder as the runner leaves it: campaign.json, runs/<id>/run.json + metrics.json."""
    c = build(grid={'supervisor.k_xi': [0.5, 1.0], 'initial.heading_deg': [0.0, 10.0]},
              success={'min_inter_vehicle_distance_m': '>= 9'})
    record = {'name': c.name, 'engine': 'graph', 'code_version': 'code-1', 'axes': c.axes, 'random_fields': [],
              'thresholds': [{'metric': 'min_inter_vehicle_distance_m', 'op': '>=', 'value': 9.0}],
              'metrics': c.metrics, 'record': False,
              'runs': [{'index': r.index, 'run_id': r.run_id, 'key': r.key, 'varied': r.varied, 'seed': r.seed,
                        'same_as': None, 'problem': None} for r in c.runs]}
    (tmp_path / 'campaign.json').write_text(json.dumps(record))
    for run, (status, distance) in zip(c.runs, outcomes):
        if status is None:
            continue
        folder = tmp_path / 'runs' / run.run_id
        folder.mkdir(parents=True)
        (folder / 'run.json').write_text(json.dumps({'key': run.key, 'status': status, 'engine': 'graph',
                                                     'exit_code': 0 if status == 'done' else 1,
                                                     'exit_reason': 'time limit' if status == 'done' else 'boom',
                                                     'wall_time_s': 10.0, 'log_tail': 'last line'}))
        (folder / 'metrics.json').write_text(json.dumps({
            'min_inter_vehicle_distance_m': distance, 'formation_error_final_m': 0.01 * (distance or 0.0),
            'thrust_saturated_s': {'total': 1.5, 'per_vehicle': {'auv0': 1.5}}, 'vehicles': ['auv0'],
            'deterministic': True}))
    return c


def test_the_report_counts_every_run_and_rates_success(tmp_path):
    c = _campaign_folder(tmp_path, [('done', 9.5), ('done', 8.0), ('failed', None), (None, None)])
    summary = creport.write_report(tmp_path)
    runs = summary['runs']
    assert (runs['total'], runs['done'], runs['failed'], runs['missing']) == (4, 2, 1, 1)
    assert runs['failed_runs'][0]['exit_reason'] == 'boom' and runs['failed_runs'][0]['log_tail'] == 'last line'
    assert summary['success']['all_passed'] == 1 and summary['success']['rate'] == 0.25
    stats = summary['metrics']['min_inter_vehicle_distance_m']
    assert (stats['count'], stats['mean'], stats['min'], stats['max']) == (2, 8.75, 8.0, 9.5)
    assert summary['worst']['min_inter_vehicle_distance_m'][0]['run_id'] == c.runs[1].run_id
    with (tmp_path / 'runs.csv').open() as f:
        rows = list(csv.DictReader(f))
    assert [r['status'] for r in rows] == ['done', 'done', 'failed', 'missing']
    assert rows[0]['supervisor.k_xi'] == '0.5' and rows[0]['initial.heading_deg'] == '0.0'
    assert rows[0]['thrust_saturated_s.total'] == '1.5' and rows[0]['deterministic'] == '1.0'
    assert rows[1]['min_inter_vehicle_distance_m'] == '8.0' and rows[2]['min_inter_vehicle_distance_m'] == ''
    assert set(summary['figures']) == {'distributions', 'vs_supervisor_k_xi', 'vs_initial_heading_deg'}
    assert all((tmp_path / p).stat().st_size > 10_000 for p in summary['figures'].values())
    text = (tmp_path / 'report.md').read_text()
    assert f'[{c.runs[1].run_id}](runs/{c.runs[1].run_id}/) 8' in text and 'boom' in text


def test_a_run_folder_of_another_key_does_not_count(tmp_path):
    c = _campaign_folder(tmp_path, [('done', 9.5)] * 4)
    record = json.loads((tmp_path / 'runs' / c.runs[0].run_id / 'run.json').read_text())
    record['key'] = 'another'
    (tmp_path / 'runs' / c.runs[0].run_id / 'run.json').write_text(json.dumps(record))
    assert creport.write_report(tmp_path)['runs']['missing'] == 1


def test_missions_at_once_by_default_fill_the_cores():
    from fleet_mission.campaign.runner import default_workers
    # a graph mission keeps ~1.5 cores busy while it steps, one while it starts and reports
    assert [default_workers('graph', cores) for cores in (1, 2, 4, 8)] == [1, 2, 3, 6]
    assert [default_workers('core', cores) for cores in (1, 2, 4)] == [1, 2, 4]
