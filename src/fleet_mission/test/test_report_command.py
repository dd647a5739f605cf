"""`fleet_mission report BAG`: the summary it prints, on the synthetic bag of the metric tests
(test/synthetic_bag.py, a workspace test helper)."""
import json

from synthetic_bag import write_synthetic_bag


def test_report_command_prints_the_summary_not_the_json(tmp_path, capsys):
    from fleet_analysis.typestore import default_typestore
    from fleet_mission import cli
    store = default_typestore()
    bag = write_synthetic_bag(store, tmp_path / 'bag')
    assert cli.main(['report', str(bag), '--out', str(tmp_path / 'out')]) == 0
    lines = capsys.readouterr().out.splitlines()
    metrics = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    assert lines[0] == f'synthetic: output in {tmp_path / "out"}'
    rtf = metrics['real_time_factor']
    assert lines[1] == (f'  sim {metrics["sim_time_s"]:.1f} s in {metrics["sim_time_s"] / rtf:.1f} s wall '
                        f'(real-time factor {rtf:.1f}); recording {metrics["wall_time_s"]:.1f} s wall '
                        'with start-up')
    assert lines[2].startswith('  final formation error') and lines[3].startswith('  min inter-vehicle')
    assert lines[4] == '  thrust saturated 10 s (auv0 10 s)'    # the synthetic auv0 saturates for 0 <= t < 10
    assert lines[5] == '  written: metrics.json, trajectories.png, timeseries.png'
    assert not any(line.lstrip().startswith(('{', '"')) for line in lines)


LONG = 'the recording does not hold the last step of ' + ' '.join(f'/auv{i}/odom' for i in range(200))
NONDETERMINISM_TEXTS = [
    ([], ''),
    (['time_mode realtime (paced by the wall clock)'], 'time_mode realtime (paced by the wall clock)'),
    ([f'/auv{i}/odom: 3 steps missing from the recording' for i in range(6)],
     '/auv0/odom: 3 steps missing from the recording; /auv1/odom: 3 steps missing from the recording; '
     '/auv2/odom: 3 steps missing from the recording; /auv3/odom: 3 steps missing from the recording; '
     "and 2 more (all in metrics.json, 'nondeterminism')"),
    ([LONG], LONG[:159].rstrip() + "\u2026 (all in metrics.json, 'nondeterminism')"),
]


def test_a_long_list_of_reasons_is_cut_in_the_summary():
    from fleet_mission import cli
    for reasons, expected in NONDETERMINISM_TEXTS:
        assert cli._nondeterminism_text(reasons) == expected
        assert len(cli._nondeterminism_text(reasons)) <= (cli.REASON_CHARS + 2) * cli.SUMMARY_REASONS + 60
