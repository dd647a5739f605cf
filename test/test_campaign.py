"""Campaigns on Dask, end to end with real missions (``fleet_mission campaign``):

* an embedded LocalCluster (2 workers) flies 4 runs of a 20 s paper mission, two of which fail
  (a wall timeout of 1 s): the others complete, runs.csv / summary.json / report.md say which and
  why, exit 1; a rerun skips the finished runs and flies the failed ones again;
* ``--engine core`` gives the same metrics as ``--engine graph`` for the same runs;
* a real ``dask scheduler`` and two ``dask worker`` processes over TCP on 127.0.0.1: one worker is
  killed (SIGKILL) while it flies a mission; its run is flown again on the other, nothing is lost,
  and the killed worker's mission stops by itself (its processes all exit).
"""
import csv
import json
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from faults_helpers import PATIENT_LOCKSTEP, paper_data

pytestmark = pytest.mark.ros

DURATION_S = 10.0
TIMEOUT_S = 420


def campaign_file(folder: Path, name: str, grid: dict) -> Path:
    path = folder / f'{name}.yaml'
    path.write_text(yaml.safe_dump({
        'name': name, 'base': paper_data(**{**PATIENT_LOCKSTEP, 'mission.duration_s': DURATION_S}), 'grid': grid,
        'success': {'min_inter_vehicle_distance_m': '>= 9'}}, sort_keys=False))
    return path


def fly(args, timeout_s=TIMEOUT_S):
    from fleet_mission.processes import find_executable
    proc = subprocess.run([find_executable('fleet_mission', 'fleet_mission'), 'campaign', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout_s)
    return proc.returncode, proc.stdout + proc.stderr


def rows(out: Path):
    with (out / 'runs.csv').open() as f:
        return list(csv.DictReader(f))


def attempts(out: Path):
    return {r['run']: json.loads((out / r['folder'] / 'run.json').read_text())['attempt'] for r in rows(out)}


@pytest.fixture(scope='module')
def local(tmp_path_factory):
    base = tmp_path_factory.mktemp('campaign')
    path = campaign_file(base, 'local', {'supervisor.gains.lambda_p2': [0.1, 0.25],
                                         'mission.wall_timeout_s': [120.0, 1.0]})
    code, output = fly([path, '--out', base / 'local', '--workers', 2])
    return path, base, code, output


def test_failing_runs_are_reported_while_the_others_complete(local):
    _, base, code, output = local
    out = base / 'local'
    assert code == 1, output
    table = rows(out)
    assert len(table) == 4
    done = [r for r in table if r['status'] == 'done']
    failed = [r for r in table if r['status'] == 'failed']
    assert [r['mission.wall_timeout_s'] for r in done] == ['120.0', '120.0']
    assert [r['mission.wall_timeout_s'] for r in failed] == ['1.0', '1.0']
    assert all('wall timeout after 1 s' in r['exit_reason'] and r['exit_code'] == '1' for r in failed)
    assert all(float(r['sim_time_s']) == DURATION_S and r['exit_reason'] == 'time limit' for r in done)
    summary = json.loads((out / 'summary.json').read_text())
    assert (summary['runs']['done'], summary['runs']['failed']) == (2, 2)
    assert summary['success']['all_passed'] == 2 and summary['success']['total'] == 4
    assert summary['metrics']['min_inter_vehicle_distance_m']['count'] == 2
    for r in failed:
        assert f'failed: run {r["run"]}' in output
        assert (out / r['folder'] / 'campaign.log').is_file()
    for r in done:   # each run keeps its own mission folder; the bag only with record: true
        assert (out / r['folder'] / 'trajectories.png').is_file() and not (out / r['folder'] / 'bag').exists()
    assert (out / 'figures' / 'distributions.png').is_file() and (out / 'report.md').is_file()


def test_a_rerun_skips_finished_runs_and_flies_the_failed_again(local):
    path, base, _, _ = local
    out = base / 'local'
    before = attempts(out)
    code, output = fly([path, '--out', out, '--workers', 2])
    assert code == 1, output
    assert '2 runs to fly (2 done before)' in output
    after = attempts(out)
    for r in rows(out):
        assert (after[r['run']] == before[r['run']]) == (r['status'] == 'done'), r


def test_engine_core_gives_the_graph_s_metrics(local):
    from fleet_mission.campaign.core_engine import GRAPH_ONLY_METRICS
    path, base, _, _ = local
    code, output = fly([path, '--out', base / 'core', '--engine', 'core', '--workers', 2])
    assert code == 0, output      # the closed loop has no wall clock to time out on
    graph = {r['index']: r for r in rows(base / 'local') if r['status'] == 'done'}
    core = {r['index']: r for r in rows(base / 'core')}
    assert len(graph) == 2
    for index, g in graph.items():
        m_graph = json.loads((base / 'local' / g['folder'] / 'metrics.json').read_text())
        m_core = json.loads((base / 'core' / core[index]['folder'] / 'metrics.json').read_text())
        assert m_core['engine'] == 'core' and all(m_core[k] is None for k in GRAPH_ONLY_METRICS)
        assert m_graph['deterministic'] is True
        differing = [k for k in set(m_graph) | set(m_core)
                     if k not in GRAPH_ONLY_METRICS + ('engine',) and m_graph.get(k) != m_core.get(k)]
        assert not differing, {k: (m_graph.get(k), m_core.get(k)) for k in differing}


# ------------------------------------------------------------------ a real scheduler and two workers
def _start(argv, log: Path):
    return subprocess.Popen(argv, stdout=log.open('w'), stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


@pytest.fixture
def cluster(tmp_path):
    """`dask scheduler` + 2 `dask worker` (one thread, no nanny) on 127.0.0.1; (address, {name: process})."""
    from distributed import Client
    dask = shutil.which('dask')
    scheduler_file = tmp_path / 'scheduler.json'
    procs = [_start([dask, 'scheduler', '--host', '127.0.0.1', '--port', '0', '--dashboard-address', '127.0.0.1:0',
                     '--scheduler-file', str(scheduler_file)], tmp_path / 'scheduler.log')]
    workers = {}
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())['address']
        for name in ('w0', 'w1'):
            workers[name] = _start([dask, 'worker', address, '--name', name, '--nthreads', '1', '--no-nanny',
                                    '--host', '127.0.0.1', '--no-dashboard'], tmp_path / f'{name}.log')
            procs.append(workers[name])
        with Client(address, timeout='30s') as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for proc in reversed(procs):
            _stop(proc)


def _descendants(pid):
    import psutil
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _kill_while_flying(address, worker, out: Path, timeout_s=120):
    """SIGKILL the worker once it flies a mission (a fleet_mission run child); its processes then."""
    from distributed import Client
    with Client(address, timeout='30s') as client:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            names = {a: w['name'] for a, w in client.scheduler_info()['workers'].items()}
            busy = [names.get(a) for a, keys in client.processing().items() if keys]
            children = _descendants(worker.pid)
            if 'w0' in busy and any('fleet_mission' in ' '.join(c.cmdline()) for c in children
                                    if c.is_running()):
                time.sleep(2.0)                         # well into the mission
                children = _descendants(worker.pid)
                worker.send_signal(signal.SIGKILL)
                worker.wait(10)
                return children
            time.sleep(0.3)
    raise AssertionError(f'w0 never flew a mission of the campaign in {out}')


def test_a_real_cluster_over_tcp_and_a_killed_worker_s_run_is_flown_again(tmp_path, cluster):
    import psutil
    from fleet_mission.processes import find_executable
    address, workers = cluster
    path = campaign_file(tmp_path, 'cluster', {'supervisor.gains.lambda_p2': [0.1, 0.2, 0.25]})
    out = tmp_path / 'cluster'
    proc = subprocess.Popen([find_executable('fleet_mission', 'fleet_mission'), 'campaign', str(path), '--out',
                             str(out), '--scheduler', address], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        orphans = _kill_while_flying(address, workers['w0'], out)
        output = proc.communicate(timeout=TIMEOUT_S)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, output
    assert 'on 2 Dask workers' in output
    table = rows(out)
    assert [r['status'] for r in table] == ['done'] * 3, output
    assert all(float(r['sim_time_s']) == DURATION_S for r in table)
    w1 = f':{workers["w1"].pid}'
    records = [json.loads((out / r['folder'] / 'run.json').read_text()) for r in table]
    assert all(r['worker'].endswith(w1) for r in records)    # the killed worker's run too
    # The killed worker's mission got SIGTERM (parent death) and stopped its nodes itself.
    gone, alive = psutil.wait_procs(orphans, timeout=60)
    assert not alive, [p.cmdline() for p in alive]
    assert orphans, 'the killed worker had no mission processes'
