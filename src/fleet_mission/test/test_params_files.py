"""``python -m fleet_mission.params_files``: the nodes' parameter files of a scenario without running
it (the same files as ``fleet_mission run`` writes: test/test_two_hosts.py), and a clear refusal."""
from pathlib import Path

import yaml

from fleet_mission import params_files

REPO = Path(__file__).resolve().parents[3]
PAPER = REPO / 'config' / 'scenarios' / 'paper_spiral.yaml'


def test_the_command_writes_one_file_per_node_with_the_seed_it_is_given(tmp_path, capsys):
    assert params_files.main([str(PAPER), '--out', str(tmp_path / 'params'), '--seed', '7']) == 0
    written = sorted(Path(line) for line in capsys.readouterr().out.split())
    over_link = ('topside', 'link')      # comms.mode acoustic writes those instead of the supervisor's
    assert written == sorted(tmp_path / 'params' / name for node, name in params_files.FILE_NAMES.items()
                             if node not in over_link)
    sim = yaml.safe_load((tmp_path / 'params' / 'fleet_sim.yaml').read_text())['/**']['ros__parameters']
    assert sim['seed'] == 7 and sim['vehicles'] == ['auv0', 'auv1', 'auv2'] and sim['use_sim_time'] is False
    ctrl = yaml.safe_load((tmp_path / 'params' / 'hand_position_controller.yaml').read_text())
    assert Path(ctrl['/**']['ros__parameters']['vehicle_model_file']).is_file()


def test_without_a_seed_the_scenario_s_own_is_kept(tmp_path):
    data = yaml.safe_load(PAPER.read_text())
    data['seed'] = 5
    data['vehicles']['model'] = str(PAPER.parent / data['vehicles']['model'])
    scenario = tmp_path / 'seeded.yaml'
    scenario.write_text(yaml.safe_dump(data))
    files = params_files.write_params_files(params_files.scn.load(scenario), tmp_path / 'params')
    assert yaml.safe_load(files['fleet_sim'].read_text())['/**']['ros__parameters']['seed'] == 5


def test_an_invalid_scenario_is_one_line_and_exit_code_2_with_nothing_written(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(PAPER.read_text().replace('duration_s:', 'duration_s: -5 #', 1))
    assert params_files.main([str(bad), '--out', str(tmp_path / 'params')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('fleet_mission.params_files: invalid scenario:') and 'duration_s' in err
    assert not (tmp_path / 'params').exists()
