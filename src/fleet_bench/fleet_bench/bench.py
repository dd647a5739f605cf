"""auv-fleet benchmark: what the ROS 2 graph costs, against the same work in one process.

    python -m fleet_bench.bench --out runs/bench [--quick] [--only PHASES] [--wait-idle S]

Every figure is measured in this run (nothing is copied from earlier runs); the table is printed
and written to OUT/bench.txt, the figures to OUT/bench.json. Goals are printed next to the
figures with PASS/MISS; nothing is asserted. Phases (default order):

  micro      nsb_step_us, sim_step_us for n = 3, 10, 30, 50, 100, 200 (in process, no ROS)
  core       core_rtf: the paper mission closed in one process with the same core code
  roundtrip  bare_roundtrip_ms: ping/echo between two plain rclpy processes (SingleThreadedExecutor)
  roundtrip_events  the same with rclpy's EventsExecutor (what the nodes spin on), for comparison
  roundtrip_paced   the EventsExecutor ping/echo at the state rate (10 Hz): the floor under
             realtime_latency (both processes idle between pings, as in real-time mode)
  floor      lockstep_floor_rtf[n]: the mission's graph in one process with nodes that only pass
             pre-serialized messages on (bench_tools.lockstep_floor), for 3 and 200 vehicles: what the
             single layout would reach if the nodes computed nothing
  lockstep   lockstep_rtf: the paper mission through ``fleet_mission run`` (recorded; metrics.json)
  lockstep_single  lockstep_rtf_single: the same in one fleet_container, and lockstep_rtf_single_dds
             without its in-process delivery (in_process_speedup: the ratio of the two)
  live_view  live_view_rtf_cost: the same with and without the Foxglove server (--foxglove, no client)
  probe      the same mission without the recorder, watched by a passive probe: RTF and the
             per-hop latencies of one lockstep step (simulator -> supervisor -> controller -> simulator)
  fleet50    lockstep_rtf_50: 50 vehicles in formation through the graph (controllers grouped), no recorder
  fleet50_recorded  the same with the recorder, as `make mission` would run it (full mode only, shorter)
  fleet200   lockstep_rtf_200: config/scenarios/fleet_200.yaml (200 vehicles), a short span of it through
             `fleet_mission run` recorded with the 'states' profile, in the layouts 'grouped' (50
             controllers per process) and 'single'; the best of the two (full mode only)
  realtime   realtime_latency_ms_p50/p99: real-time mode, state stamp -> command, third observer
  campaign   campaign_missions_per_hour (graph and core engine): `fleet_mission campaign` of 4 paper
             missions one at a time and two at once (--workers 1 / 2), and the parallel speed-up

While a mission runs, the bench reads its processes' CPU time from /proc (Linux), so it can say
which node the time goes to, and how much CPU other work on the machine took meanwhile.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import yaml

from .bench_tools import core_loop, lockstep_floor, procwatch
from .bench_tools.campaign_bench import run_campaign_bench
from .bench_tools.determinism_check import run_determinism
from .bench_tools import scenarios as bscn
from fleet_mission.processes import ProcessGroup, find_executable, reserve_domain_id, ros_environment

NS = (3, 10, 30, 50, 100, 200)
#: The fleets the second growth exponent is fitted over: where the per-vehicle work dominates.
NS_TAIL = (50, 100, 200)
PHASES = ('micro', 'core', 'roundtrip', 'roundtrip_events', 'roundtrip_paced', 'floor', 'lockstep', 'lockstep_single',
          'live_view', 'determinism', 'probe', 'fleet50', 'fleet50_recorded', 'fleet200', 'realtime',
          'realtime_grouped', 'realtime_single', 'campaign')
#: The layouts the real-time latency is measured in (phase name suffix -> mission.process_layout).
REALTIME_LAYOUTS = {'': 'per_node', '_grouped': 'grouped', '_single': 'single'}

#: The fleets the messaging floor is measured for, and its steps per fleet size (full, quick).
FLOOR_STEPS = {3: (4000, 1000), 200: (100, 30)}
FULL = dict(roundtrips=2000, roundtrip_warmup=200, paced_roundtrips=300, paper_s=400.0, probe_s=400.0, core_s=400.0,
            nsb_steps=300, sim_repeats=150, fleet_n=50, fleet_s=60.0, fleet_rec_s=30.0, fleet200_s=10.0,
            realtime_s=60.0, campaign_s=400.0)
QUICK = dict(roundtrips=500, roundtrip_warmup=100, paced_roundtrips=100, paper_s=60.0, probe_s=60.0, core_s=100.0,
             nsb_steps=100, sim_repeats=50, fleet_n=50, fleet_s=10.0, fleet_rec_s=0.0, fleet200_s=0.0,
             realtime_s=20.0, campaign_s=30.0)

# Goals (printed, never asserted).
GOALS = {
    'lockstep_rtf': ('>=', 25.0),
    'lockstep_rtf_single': ('>=', 50.0),
    'graph_overhead_ratio': ('<=', 2.0),
    'nsb_step_us[50]': ('<=', 2000.0),
    'nsb_growth_exponent': ('<=', 2.2),     # "~n^2 or better": 2 plus a little fitting slack
    'lockstep_rtf_50': ('>=', 1.0),
    'lockstep_rtf_200': ('>=', 1.0),
    'realtime_latency_ms_p99': ('<=', 5.0),
    'realtime_latency_ms_p99_best': ('<=', 5.0),
    'live_view_rtf_cost': ('<=', 0.10),
}
FOREIGN_WARN = 0.10     # other work above 10 % of the machine during a phase: say so
#: How the 200-vehicle mission is recorded and the layouts it is flown in (lockstep_rtf_200: the best).
FLEET200_PROFILE = 'states'
FLEET200_LAYOUTS = ('grouped', 'single')
FLEET200_CONTROLLERS_PER_PROCESS = 50          # grouped: 4 controller processes


# ---------------------------------------------------------------------------- helpers
def _pct(values, q) -> Optional[float]:
    return float(np.percentile(values, q)) if len(values) else None


class Phase:
    """Wall time, our CPU (this process and every reaped descendant) and the machine's busy time."""

    def __init__(self, name: str):
        self.name = name

    def __enter__(self) -> 'Phase':
        self.t0, self.c0, self.b0 = time.monotonic(), self._own(), procwatch.machine_busy_s()
        return self

    @staticmethod
    def _own() -> float:
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def __exit__(self, *exc) -> None:
        self.wall_s = time.monotonic() - self.t0
        self.own_cpu_s = self._own() - self.c0
        busy = procwatch.machine_busy_s() - self.b0
        self.foreign_cpu_s = max(0.0, busy - self.own_cpu_s)
        ncpu = os.cpu_count() or 1
        self.foreign_share = self.foreign_cpu_s / (ncpu * self.wall_s) if self.wall_s > 0 else 0.0

    def as_dict(self) -> dict:
        return {'wall_s': round(self.wall_s, 2), 'own_cpu_s': round(self.own_cpu_s, 2),
                'foreign_cpu_s': round(self.foreign_cpu_s, 2), 'foreign_share': round(self.foreign_share, 3)}


def foreign_load(seconds: float = 1.0) -> float:
    """Share of the machine used by others over ``seconds`` while this process sleeps."""
    b0, c0 = procwatch.machine_busy_s(), Phase._own()
    time.sleep(seconds)
    busy = procwatch.machine_busy_s() - b0 - (Phase._own() - c0)
    return max(0.0, busy) / ((os.cpu_count() or 1) * seconds)


def wait_idle(limit_s: float, log) -> Optional[float]:
    """Wait (up to limit_s) until others use < 10 % of the machine; returns the last share seen."""
    if limit_s <= 0:
        return None
    deadline = time.monotonic() + limit_s
    share = foreign_load(1.0)
    while share > FOREIGN_WARN and time.monotonic() < deadline:
        log(f'  waiting for the machine: other work uses {100 * share:.0f} % of it')
        share = foreign_load(2.0)
    return share


def machine_info() -> dict:
    info = {'nproc': os.cpu_count(), 'python': platform.python_version(),
            'platform': platform.platform(), 'numpy': np.__version__,
            'OPENBLAS_CORETYPE': os.environ.get('OPENBLAS_CORETYPE'),
            'OPENBLAS_NUM_THREADS': os.environ.get('OPENBLAS_NUM_THREADS')}
    try:
        info['affinity_cpus'] = len(os.sched_getaffinity(0))
    except AttributeError:
        pass
    try:
        with open('/proc/cpuinfo') as fh:
            for line in fh:
                if line.startswith('model name'):
                    info['cpu_model'] = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        from importlib.metadata import version
        info['rclpy'] = version('ros-rclpy')
    except Exception:
        pass
    try:
        info['rmw'] = os.environ.get('RMW_IMPLEMENTATION') or 'rmw_fastrtps_cpp (default)'
        try:
            from fleet_common import spin as node_spin
            info['node_executor'] = os.environ.get('AUV_FLEET_EXECUTOR') or \
                f'{getattr(node_spin, "EXECUTORS", ("?",))[0]} (fleet_common.spin default)'
        except ImportError:
            info['node_executor'] = 'rclpy.spin (SingleThreadedExecutor)'
        info['loadavg_start'] = list(os.getloadavg())
    except OSError:
        pass
    try:
        root = bscn.repo_root()
        head = subprocess.run(['git', '-C', str(root), 'rev-parse', '--short', 'HEAD'], capture_output=True,
                              text=True, timeout=10)
        dirty = subprocess.run(['git', '-C', str(root), 'status', '--porcelain', '--untracked-files=no'],
                               capture_output=True, text=True, timeout=10)
        info['git_head'] = head.stdout.strip() or None
        info['git_dirty_files'] = len([x for x in dirty.stdout.splitlines() if x.strip()])
    except (OSError, subprocess.SubprocessError, FileNotFoundError):
        pass
    return info


def fleet_mission_executable() -> str:
    try:
        return find_executable('fleet_mission', 'fleet_mission')
    except FileNotFoundError:
        exe = shutil.which('fleet_mission')
        if exe:
            return exe
        raise


# ---------------------------------------------------------------------------- phases
def run_micro(cfg, root: Path) -> dict:
    from auv_model.lauv import LauvModel
    from auv_model.params import load_params
    model = LauvModel(load_params(root / bscn.NOMINAL_MODEL))
    nsb, sim = {}, {}
    for n in NS:
        nsb[n] = core_loop.nsb_step_us(n, steps=cfg['nsb_steps'])
        sim[n] = core_loop.sim_step_us(n, model, repeats=cfg['sim_repeats'])
    out = {'nsb': nsb, 'sim': sim, 'hand_command_us_n1': core_loop.hand_command_us(model, 1)}
    for name, series in (('nsb', nsb), ('sim', sim)):
        for suffix, ns in (('', NS), ('_tail', NS_TAIL)):
            out[f'{name}_growth_exponent{suffix}'] = core_loop.fit_exponent(ns, [series[n]['median_us'] for n in ns])
    return out


def run_core(cfg, root: Path) -> dict:
    from fleet_scenario import scenario as scn
    scenario = scn.load(root / bscn.PAPER_SCENARIO)
    return core_loop.core_mission(scenario, cfg['core_s'])


def run_roundtrip(cfg, work: Path, executor: str = 'single', period_s: float = 0.0) -> dict:
    label = executor + (f'_every_{period_s:g}s' if period_s else '')
    count = cfg['paced_roundtrips'] if period_s else cfg['roundtrips']
    out_file = work / 'roundtrip' / f'rtt_{label}.json'
    if out_file.exists():
        out_file.unlink()
    with reserve_domain_id() as reservation:
        env = ros_environment(reservation.domain_id)
        with ProcessGroup(work / 'roundtrip', env) as group:
            group.start(f'echo_{label}', [sys.executable, '-m', 'fleet_bench.bench_tools.pingpong', 'echo',
                                          '--executor', executor])
            ping = group.start(f'ping_{label}', [
                sys.executable, '-m', 'fleet_bench.bench_tools.pingpong', 'ping', '--executor', executor,
                '--count', str(count), '--warmup', str(cfg['roundtrip_warmup']), '--period', str(period_s),
                '--out', str(out_file)])
            try:
                ping.popen.wait(60.0 + count * (0.05 + period_s))
            except subprocess.TimeoutExpired:
                pass
        if not out_file.is_file():
            raise RuntimeError(f'ping produced no result; see {ping.log_path}:\n{ping.log_tail()}')
    data = json.loads(out_file.read_text())
    rtt_ms = np.asarray(data['rtt_us']) * 1e-3
    return {'median_ms': float(np.median(rtt_ms)), 'p99_ms': _pct(rtt_ms, 99), 'p90_ms': _pct(rtt_ms, 90),
            'min_ms': float(rtt_ms.min()), 'mean_ms': float(rtt_ms.mean()), 'count': int(rtt_ms.size),
            'lost': data['lost'], 'ping_cpu_ms_per_roundtrip': 1e3 * data['ping_cpu_s'] / max(1, rtt_ms.size)}


def run_floor(quick: bool, work: Path) -> Dict[int, dict]:
    """bench_tools.lockstep_floor for each fleet size of FLOOR_STEPS, each in its own process and domain."""
    results = {}
    for vehicles, (full_steps, quick_steps) in FLOOR_STEPS.items():
        out_file = work / 'floor' / f'floor_{vehicles}.json'
        out_file.parent.mkdir(parents=True, exist_ok=True)
        if out_file.exists():
            out_file.unlink()
        steps = quick_steps if quick else full_steps
        with reserve_domain_id() as reservation:
            with ProcessGroup(work / 'floor', ros_environment(reservation.domain_id)) as group:
                floor = group.start(f'floor_{vehicles}', [
                    sys.executable, '-m', 'fleet_bench.bench_tools.lockstep_floor', '--vehicles', str(vehicles),
                    '--steps', str(steps), '--warmup', str(max(10, steps // 20)), '--out', str(out_file)])
                try:
                    floor.popen.wait(60.0 + lockstep_floor.time_limit_s(vehicles, steps))   # + start-up
                except subprocess.TimeoutExpired:
                    pass
        if not out_file.is_file():
            raise RuntimeError(f'lockstep_floor produced no result; see {floor.log_path}:\n{floor.log_tail()}')
        results[vehicles] = json.loads(out_file.read_text())
    return results


def _sim_command_latency(sim_log: Path) -> Optional[dict]:
    """Real time: the simulator's own state stamp -> command received figures (its end-time log line)."""
    try:
        text = sim_log.read_text(errors='replace')
    except OSError:
        return None
    found = re.findall(r'state stamp -> command received: p50 ([0-9.]+) ms, p99 ([0-9.]+) ms over (\d+)', text)
    if not found:
        return None
    p50, p99, count = found[-1]
    return {'p50': float(p50), 'p99': float(p99), 'count': int(count)}


def _probe_latencies(probe: dict, vehicle: str = 'auv0') -> dict:
    """Per stamp t: receive times (probe clock) of odom(t), mu(t), wrench(t) and odom(t + period)."""
    topics = probe.get('topics', {})
    odom = {int(k): v for k, v in topics.get(f'/{vehicle}/odom', {}).items()}
    mu = {int(k): v for k, v in topics.get(f'/{vehicle}/hand_accel_cmd', {}).items()}
    wrench = {int(k): v for k, v in topics.get(f'/{vehicle}/wrench_cmd', {}).items()}
    stamps = sorted(odom)
    out = {'odom_count': len(odom), 'mu_count': len(mu), 'wrench_count': len(wrench)}

    def series(a, b, shift=False):
        vals = []
        for i, t in enumerate(stamps):
            if shift:
                if i + 1 >= len(stamps) or t not in a:
                    continue
                vals.append((odom[stamps[i + 1]] - a[t]) * 1e-6)
            elif t in a and t in b:
                vals.append((b[t] - a[t]) * 1e-6)
        return vals

    out['odom_to_wrench_ms'] = series(odom, wrench)
    out['odom_to_mu_ms'] = series(odom, mu)
    out['mu_to_wrench_ms'] = series(mu, wrench)
    out['wrench_to_next_odom_ms'] = series(wrench, None, shift=True)
    out['odom_period_ms'] = [(odom[b] - odom[a]) * 1e-6 for a, b in zip(stamps, stamps[1:])]
    return out


def _summary(values: List[float]) -> Optional[dict]:
    if not values:
        return None
    v = np.asarray(values)
    return {'p50': float(np.median(v)), 'p90': _pct(v, 90), 'p99': _pct(v, 99), 'max': float(v.max()),
            'mean': float(v.mean()), 'count': int(v.size)}


def _supervise(cli: subprocess.Popen, watcher: procwatch.TreeWatcher, duration_s: float, name: str, log,
               after_end_s: float = 120.0, stall_s: float = 30.0, sim_label: str = 'fleet_sim') -> Optional[str]:
    """Wait for ``fleet_mission run``; interrupt it (SIGINT: it still writes its outputs) when it hangs.

    Hang = the simulator's CPU time stands still for ``stall_s`` between its start and end log lines
    (a lockstep simulator works every step), or the command is still there ``after_end_s`` after the
    simulator logged its end time, or an overall limit of 120 s + 4 x the mission's sim time."""
    limit = time.monotonic() + 120.0 + 4.0 * duration_s
    last_cpu, last_change = None, time.monotonic()
    reason = None
    while cli.poll() is None:
        time.sleep(0.5)
        now = time.monotonic()
        snaps = watcher.snapshots
        sim_cpu = sum(v for pid, v in list(watcher.last_cpu.items())
                      if watcher.labels.get(pid, '').startswith(sim_label))
        if sim_cpu != last_cpu:
            last_cpu, last_change = sim_cpu, now
        if 'sim_ended' in snaps and now - snaps['sim_ended']['wall'] > after_end_s:
            reason = f'still running {after_end_s:g} s after the simulator reached its end time'
        elif 'sim_started' in snaps and 'sim_ended' not in snaps and now - last_change > stall_s:
            reason = f'simulator CPU time stood still for {stall_s:g} s (stalled)'
        elif now > limit:
            reason = f'no end after {120.0 + 4.0 * duration_s:g} s'
        if reason:
            log(f'  {name}: {reason}; interrupting fleet_mission run')
            cli.send_signal(signal.SIGINT)
            try:
                cli.wait(90.0)
            except subprocess.TimeoutExpired:
                cli.kill()
                cli.wait()
            break
    return reason


def run_mission(name: str, scenario_file: Path, work: Path, record: bool, probe: bool, probe_clock: bool,
                duration_s: float, log, extra_args=(), layout: str = 'per_node') -> dict:
    """``fleet_mission run`` as a subprocess, watched from /proc, optionally with the latency probe;
    ``layout`` 'single' runs it in one fleet_container (``--layout single``), whose log the simulator's is."""
    mission_dir = work / 'missions' / name
    if mission_dir.exists():
        shutil.rmtree(mission_dir)   # ours; the cli recreates it (and the log triggers must not see old logs)
    mission_dir.parent.mkdir(parents=True, exist_ok=True)
    argv = [fleet_mission_executable(), 'run', str(scenario_file), '--out', str(mission_dir), '--quiet']
    if not record:
        argv.append('--no-record')
    argv += list(extra_args) + (['--layout', layout] if layout == 'single' else [])
    sim_process = 'fleet_container' if layout == 'single' else 'fleet_sim'
    cli_log = work / f'{name}.cli.log'
    probe_file = work / f'{name}.probe.json'
    if probe_file.exists():
        probe_file.unlink()
    probe_group: Dict[str, ProcessGroup] = {}

    def start_probe(domain_id: int) -> None:
        group = ProcessGroup(work / f'{name}.probe_logs', ros_environment(domain_id))
        cmd = [sys.executable, '-m', 'fleet_bench.bench_tools.latency_probe', '--out', str(probe_file),
               '--vehicles', 'auv0']
        if probe_clock:
            cmd.append('--clock')
        group.start('latency_probe', cmd)
        probe_group['g'] = group

    sim_log = mission_dir / 'logs' / f'{sim_process}.log'
    t0 = time.monotonic()
    with open(cli_log, 'wb') as fh:
        cli = subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    watcher = procwatch.TreeWatcher(cli.pid, triggers={
        'sim_started': procwatch.log_contains(sim_log, 'simulating '),
        'sim_ended': procwatch.log_contains(sim_log, 'end time ')}, on_domain=start_probe if probe else None)
    watcher.start()
    interrupted = None
    try:
        interrupted = _supervise(cli, watcher, duration_s, name, log, sim_label=sim_process)
    except KeyboardInterrupt:
        cli.send_signal(signal.SIGINT)
        cli.wait(60.0)
        raise
    finally:
        watcher.stop()
        if 'g' in probe_group:
            probe_group['g'].stop_all()
    result: dict = {'exit_code': cli.returncode, 'command_wall_s': time.monotonic() - t0, 'record': record,
                    'mission_dir': str(mission_dir), 'sim_duration_s': duration_s,
                    'sim_reached_end': 'sim_ended' in watcher.snapshots}
    if interrupted:
        result['bench_interrupted'] = interrupted
    _mission_outputs(result, mission_dir, record, cli_log)
    _watched_outputs(result, watcher, sim_log, duration_s)
    if probe:
        _probe_outputs(result, probe_file)
    return result


def _watched_outputs(result: dict, watcher: procwatch.TreeWatcher, sim_log: Path, duration_s: float) -> None:
    """The CPU the mission's processes spent between the simulator's start and end, and its latency line."""
    cpu = watcher.cpu_between('sim_started', 'sim_ended')
    if cpu is not None:
        result['cpu'] = _cpu_shares(cpu, duration_s)
    sim_latency = _sim_command_latency(sim_log)
    if sim_latency:
        result['sim_command_latency'] = sim_latency


def _mission_outputs(result: dict, mission_dir: Path, record: bool, cli_log: Path) -> None:
    """What the mission wrote: mission.json's exit reason, the bag's message count, key metrics."""
    mission_file = mission_dir / 'mission.json'
    if mission_file.is_file():
        mission = json.loads(mission_file.read_text())
        result['exit_reason'] = mission.get('exit_reason')
        result['mission_wall_time_total_s'] = mission.get('wall_time_total_s')
    metrics_file = mission_dir / 'metrics.json'
    bag_meta = mission_dir / 'bag' / 'metadata.yaml'
    if record and bag_meta.is_file():
        import yaml
        info = yaml.safe_load(bag_meta.read_text()).get('rosbag2_bagfile_information', {})
        result['messages_recorded'] = info.get('message_count')
    if record and metrics_file.is_file():
        m = json.loads(metrics_file.read_text())
        result['metrics'] = {k: m.get(k) for k in (
            'sim_time_s', 'wall_time_s', 'real_time_factor', 'formation_error_final_m', 'path_error_final_m',
            'formation_error_final_supervisor_m', 'path_error_final_supervisor_m', 'min_inter_vehicle_distance_m',
            'min_obstacle_clearance_m', 'colav_active_s', 'obstacle_avoidance_active_s', 'max_angular_rate_rad_s',
            'deterministic')}
    if result['exit_code'] != 0:
        tail = cli_log.read_text(errors='replace').splitlines()[-10:] if cli_log.is_file() else []
        result['cli_log_tail'] = tail


def _cpu_shares(cpu: dict, duration_s: float) -> dict:
    """The watcher's CPU figures per 0.1 s step, and the shares of the machine (ours, other work)."""
    steps = max(1, int(round(duration_s * 10)))
    ncpu = os.cpu_count() or 1
    cpu['cpu_ms_per_step'] = {k: 1e3 * v / steps for k, v in sorted(cpu['per_process_cpu_s'].items())}
    cpu['foreign_cpu_s'] = max(0.0, cpu['machine_busy_s'] - cpu['tree_cpu_s'])
    cpu['foreign_share'] = cpu['foreign_cpu_s'] / (ncpu * cpu['wall_s']) if cpu['wall_s'] > 0 else 0.0
    cpu['machine_share_used_by_mission'] = cpu['tree_cpu_s'] / (ncpu * cpu['wall_s']) if cpu['wall_s'] > 0 \
        else 0.0
    return cpu


def _probe_outputs(result: dict, probe_file: Path) -> None:
    """The latency probe's per-hop latencies and its /clock span (the RTF it saw)."""
    if not probe_file.is_file():
        result['probe_error'] = 'the probe wrote no result (did the mission start?)'
        return
    data = json.loads(probe_file.read_text())
    result['probe_cpu_s'] = data.get('probe_cpu_s')
    lat = _probe_latencies(data)
    result['latency'] = {k: (_summary(v) if isinstance(v, list) else v) for k, v in lat.items()}
    clock = data.get('clock')
    if clock and clock.get('first') and clock.get('last') and clock['last'][0] > clock['first'][0]:
        (w0, s0), (w1, s1) = clock['first'], clock['last']
        result['clock'] = {'count': clock['count'], 'sim_span_s': (s1 - s0) * 1e-9, 'last_s': s1 * 1e-9,
                           'wall_span_s': (w1 - w0) * 1e-9, 'rtf': (s1 - s0) / (w1 - w0)}


def run_live_view(cfg, scen_dir: Path, work: Path, root: Path, log, pairs: int = 2) -> dict:
    """The paper mission with and without the Foxglove server (no client), alternated so that a
    change of machine load hits both: cost = 1 - RTF with / RTF without (median over the pairs)."""
    import socket
    scenario = bscn.paper_variant(scen_dir / 'paper_live_view.yaml', cfg['paper_s'], root=root)
    runs = {'without': [], 'with': []}
    for k in range(pairs):
        for kind in ('without', 'with'):
            extra = ()
            if kind == 'with':
                with socket.socket() as probe:
                    probe.bind(('127.0.0.1', 0))
                    extra = ('--foxglove', str(probe.getsockname()[1]))
            run = run_mission(f'live_view_{kind}_{k}', scenario, work, record=True, probe=False,
                              probe_clock=False, duration_s=cfg['paper_s'], log=log, extra_args=extra)
            runs[kind].append((run.get('metrics') or {}).get('real_time_factor'))
            log(f'  live view {kind} server, run {k + 1}: RTF {_fmt(runs[kind][-1])}')
    result = {'rtf_without': runs['without'], 'rtf_with': runs['with'], 'pairs': pairs,
              'log_us_no_client': live_view_log_us()}
    ratios = [w / wo for w, wo in zip(runs['with'], runs['without']) if w and wo]
    if len(ratios) == pairs:
        result['rtf_cost'] = 1.0 - float(np.median(ratios))
    else:
        result['error'] = f'missing RTF: with {runs["with"]}, without {runs["without"]}'
    return result


def live_view_log_us(messages: int = 50_000) -> float:
    """CPU [us] the recorder spends per message handing it to the live view with no client
    connected (in process: robust to other load on the machine, unlike the RTF pairs)."""
    import socket
    from fleet_mission.live_view import LiveView
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        port = probe.getsockname()[1]
    view = LiveView(port)
    data, definition = bytes(700), 'float64[85] values'     # an odometry's size
    try:
        t0 = time.process_time()
        for k in range(messages):
            view.log(f'/auv{k % 10}/odom', 'nav_msgs/msg/Odometry', definition, data, k)
        return (time.process_time() - t0) / messages * 1e6
    finally:
        view.close()


# ---------------------------------------------------------------------------- report
def _fmt(value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    if isinstance(value, (bool, int, np.integer)):
        return str(value)
    a = abs(value)
    if a == 0:
        return '0'
    if a >= 1000:
        return f'{value:.0f}'
    if a >= 10:
        return f'{value:.1f}'
    if a >= 0.01:
        return f'{value:.3f}'
    return f'{value:.2e}'


def _goal(key: str, value) -> str:
    if key not in GOALS:
        return ''
    op, target = GOALS[key]
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return f'goal {op} {target:g}: n/a'
    ok = value >= target if op == '>=' else value <= target
    return f'goal {op} {target:g}: {"PASS" if ok else "MISS"}'


def build_table(res: dict) -> List[str]:
    lines = []
    row = lambda name, value, unit='', goal_key=None: lines.append(  # noqa: E731
        f'  {name:34s} {_fmt(value):>12s} {unit:10s} {_goal(goal_key or name, value)}')
    lines.append(f'auv-fleet bench ({res["machine"]["mode"]}): {res["machine"]["nproc"]} cores, '
                 f'Python {res["machine"]["python"]}, {res["machine"].get("cpu_model", "")}')
    lines.append('')
    row('bare_roundtrip_ms (median)', res.get('bare_roundtrip_ms'), 'ms')
    row('bare_roundtrip_ms_p99', res.get('bare_roundtrip_ms_p99'), 'ms')

    def median_and_p99(label, stats):
        if stats:
            row(f'  ({label}: median)', stats['median_ms'], 'ms')
            row(f'  ({label}: p99)', stats['p99_ms'], 'ms')

    median_and_p99('EventsExecutor', res.get('details', {}).get('roundtrip_events'))
    row('lockstep_rtf', res.get('lockstep_rtf'), 'x')
    row('lockstep_step_ms', res.get('lockstep_step_ms'), 'ms')
    row('lockstep_rtf_single', res.get('lockstep_rtf_single'), 'x')
    row('  (the same, every message through DDS)', res.get('lockstep_rtf_single_dds'), 'x')
    row('in_process_speedup', res.get('in_process_speedup'), 'x')
    row('live_view_rtf_cost', res.get('live_view_rtf_cost'), '')
    row('  (live view, per message, no client)', res.get('live_view_log_us'), 'us CPU')
    row('  (live view share of the step CPU)', res.get('live_view_cpu_share'), '')
    row('graph_overhead_ratio', res.get('graph_overhead_ratio'), '')
    if res.get('details', {}).get('graph_overhead_ratio_vs_events_roundtrip'):
        row('  (vs EventsExecutor round trip)', res['details']['graph_overhead_ratio_vs_events_roundtrip'], '')
    row('core_rtf', res.get('core_rtf'), 'x')
    _floor_rows(res, row, lines)
    det = res.get('details', {}).get('determinism')
    if det:
        lines.append(
            f"  {'determinism (two runs, ' + str(det['steps']) + ' steps)':34s} "
            f"runs {'identical' if det['runs_identical'] else 'DIFFER: ' + det['first_difference']}; "
            "graph vs closed loop "
            f"{'identical' if det['graph_equals_closed_loop'] else 'DIFFER: ' + det['first_state_difference']}")
    core_s = res.get('config', {}).get('core_s') or 0
    for label, key in (('core final formation error', 'core_formation_error_final_m'),
                       ('core final path error', 'core_path_error_final_m')):
        value = res.get(key)
        row(label, value, 'm', 'x')
        if value is not None and core_s >= 400:
            lines[-1] += f'sanity < 0.05 m: {"ok" if value < 0.05 else "NOT OK"}'
        elif value is not None:
            lines[-1] += f'(at t = {core_s:g} s, not converged yet; the check needs the 400 s mission)'
    _scaling_rows(res, row, lines)
    _realtime_rows(res, row, lines)
    median_and_p99('bare round trip at 10 Hz', res.get('details', {}).get('roundtrip_paced'))
    for engine in ('graph', 'core'):
        row(f'campaign_missions_per_hour[{engine}]', (res.get('campaign_missions_per_hour') or {}).get(engine), '/h')
        row('  (one at a time)', (res.get('campaign_missions_per_hour_one_at_a_time') or {}).get(engine), '/h')
        row(f'campaign_parallel_speedup[{engine}]', (res.get('campaign_parallel_speedup') or {}).get(engine), 'x')
    lines += _where_the_time_goes(res.get('details', {}))
    lines += _warnings(res)
    return lines


def _floor_rows(res: dict, row, lines: List[str]) -> None:
    """The messaging floor per fleet size, with its CPU and deliveries per step (build_table's rows)."""
    for n, floor in (res.get('details', {}).get('floor') or {}).items():
        row(f'lockstep_floor_rtf[{n}]', floor['rtf'], 'x')
        lines[-1] += (f"{floor['cpu_ms_per_step']:.2f} ms CPU/step, {floor['published_per_step']:.0f} published "
                      f"+ {floor['taken_per_step']:.0f} taken")


def _scaling_rows(res: dict, row, lines: List[str]) -> None:
    """Per-step costs against n, the growth exponents and the large-fleet RTFs (build_table's rows)."""
    for key, unit in (('nsb_step_us', 'us'), ('sim_step_us', 'us'), ('sim_step_us_per_vehicle', 'us/veh')):
        values = res.get(key) or {}
        for n in NS:
            row(f'{key}[{n}]', values.get(n), unit, f'{key}[{n}]')
    for name in ('nsb', 'sim'):
        row(f'{name}_growth_exponent', res.get(f'{name}_growth_exponent'), f'(n^k, {NS[0]}..{NS[-1]})')
        row(f'{name}_growth_exponent_tail', res.get(f'{name}_growth_exponent_tail'),
            f'(n^k, {NS_TAIL[0]}..{NS_TAIL[-1]})')
    row('lockstep_rtf_50', res.get('lockstep_rtf_50'), 'x')
    row('lockstep_rtf_200', res.get('lockstep_rtf_200'), 'x')
    for layout, run in (res.get('details', {}).get('fleet200') or {}).items():
        metrics = run.get('metrics') or {}
        row(f'  (layout {layout}, profile {FLEET200_PROFILE})', metrics.get('real_time_factor'), 'x')
        if not metrics.get('deterministic'):
            lines[-1] += 'recording incomplete (deterministic false)'


def _realtime_rows(res: dict, row, lines: List[str]) -> None:
    """The real-time latency of every layout measured, and the best (build_table's rows)."""
    row('realtime_latency_ms_p50', res.get('realtime_latency_ms_p50'), 'ms')
    row('realtime_latency_ms_p99', res.get('realtime_latency_ms_p99'), 'ms')
    for suffix in REALTIME_LAYOUTS:
        if suffix:
            row(f'realtime_latency_ms_p50{suffix}', res.get(f'realtime_latency_ms_p50{suffix}'), 'ms')
            row(f'realtime_latency_ms_p99{suffix}', res.get(f'realtime_latency_ms_p99{suffix}'), 'ms')
    row('realtime_latency_ms_p99_best', res.get('realtime_latency_ms_p99_best'), 'ms')
    if res.get('realtime_best_layout'):
        lines[-1] += f" ({res['realtime_best_layout']})"


def _where_the_time_goes(d: dict) -> List[str]:
    lines = ['', 'where the time goes']
    missions = [(name, d.get(name)) for name in ('lockstep', 'lockstep_single', 'lockstep_single_dds', 'probe',
                                                 'fleet50', 'fleet50_recorded')]
    missions += [(f'fleet200 {layout}', run) for layout, run in (d.get('fleet200') or {}).items()]
    missions += [(f'realtime{suffix}', d.get(f'realtime{suffix}')) for suffix in REALTIME_LAYOUTS]
    for name, mission in missions:
        if mission:
            lines += _mission_lines(name, mission, d.get('core') or {})
    core = d.get('core')
    if core:
        ps = core['per_step_us']
        lines.append(f'  core loop per 0.1 s step: NSB {ps["nsb"]:.0f} us, '
                     f'hand controller {ps["hand_controller"]:.0f} us, '
                     f'physics {ps["physics"]:.0f} us, glue {ps["glue"]:.0f} us')
    lines += _single_step_split(d)
    if 'micro' in d and 'hand_command_us_n1' in d['micro']:
        lines.append('  hand controller command (1 vehicle, as a node calls it): '
                     f'{d["micro"]["hand_command_us_n1"]:.0f} us')
    return lines


def _single_step_split(d: dict) -> List[str]:
    """The single layout's CPU per step against the core loop's computation and, through DDS, the
    messaging floor."""
    floor, core = (d.get('floor') or {}).get(3), d.get('core')
    lines = []
    for key in ('lockstep_single_dds', 'lockstep_single'):
        cpu = ((d.get(key) or {}).get('cpu') or {}).get('cpu_ms_per_step')
        over_dds = key.endswith('_dds')
        if not (cpu and core and (floor or not over_dds)):
            continue
        step_ms, compute_ms = sum(cpu.values()), 1e-3 * sum(core['per_step_us'].values())
        if over_dds:
            rest_ms = step_ms - floor['cpu_ms_per_step'] - compute_ms
            lines.append(f'  {key} CPU per step {step_ms:.2f} ms = messaging floor {floor["cpu_ms_per_step"]:.2f} + '
                         f'core computation {compute_ms:.2f} + the rest {rest_ms:.2f} (encode, decode, checks, '
                         'diagnostics, the bag); the floor and the computation alone would give RTF '
                         f'{100.0 / (floor["cpu_ms_per_step"] + compute_ms):.0f}')
        else:
            lines.append(f'  {key} CPU per step {step_ms:.2f} ms = core computation {compute_ms:.2f} + the rest '
                         f'{step_ms - compute_ms:.2f} (encode, decode, checks, diagnostics, the bag, the in-process '
                         'delivery, and /clock and /fleet/status over DDS for fleet_mission); the computation '
                         f'alone would give RTF {100.0 / compute_ms:.0f}')
    return lines


def _mission_lines(name: str, mission: dict, core: dict) -> List[str]:
    """A mission phase's wall time, RTF, errors, CPU per node and per-hop latencies."""
    lines = []
    cpu = mission.get('cpu')
    head = f'  {name}: command {mission.get("command_wall_s", 0):.1f} s wall, exit {mission.get("exit_code")}'
    if 'clock' in mission:
        head += f', RTF by /clock probe {mission["clock"]["rtf"]:.2f}'
    if mission.get('metrics', {}).get('real_time_factor'):
        head += f', RTF by recorder {mission["metrics"]["real_time_factor"]:.2f}'
    lines.append(head)
    met = mission.get('metrics') or {}
    if met.get('formation_error_final_supervisor_m') is not None:
        same = core.get('sim_time_s') == met.get('sim_time_s')
        # the supervisor's own figures, as the core loop reports them
        lines.append(f'    graph final formation / path error {met["formation_error_final_supervisor_m"]:.2e} / '
                     f'{met["path_error_final_supervisor_m"]:.2e} m (supervisor)' +
                     (f' (core loop, same mission: {core["formation_error_final_m"]:.2e} / '
                      f'{core["path_error_final_m"]:.2e} m)' if same and core else ''))
    if cpu:
        parts = ', '.join(f'{k} {v:.2f}' for k, v in cpu['cpu_ms_per_step'].items())
        lines.append(f'    CPU ms per 0.1 s step: {parts}')
        lines.append(f'    mission used {100 * cpu["machine_share_used_by_mission"]:.0f} % of the machine; '
                     f'other work {100 * cpu["foreign_share"]:.0f} %')
    lat = mission.get('latency') or {}
    keys = ('odom_to_mu_ms', 'odom_to_wrench_ms') if name.startswith('realtime') else \
        ('odom_to_mu_ms', 'mu_to_wrench_ms', 'wrench_to_next_odom_ms', 'odom_to_wrench_ms')
    hops = [(k, lat.get(k)) for k in keys]
    hops = [f'{k[:-3]} p50 {v["p50"]:.2f} / p99 {v["p99"]:.2f} ms' for k, v in hops if v]
    if hops:
        lines.append('    auv0 hops (probe): ' + '; '.join(hops))
    sim_lat = mission.get('sim_command_latency')
    if sim_lat:
        lines.append(f'    simulator: state stamp -> command received p50 {sim_lat["p50"]:.2f} / p99 '
                     f'{sim_lat["p99"]:.2f} ms over {sim_lat["count"]} commands')
    return lines


def _warnings(res: dict) -> List[str]:
    lines = []
    warn = [f'{k} ({100 * v["foreign_share"]:.0f} %)' for k, v in res.get('phases', {}).items()
            if v.get('foreign_share', 0) > FOREIGN_WARN]
    if warn:
        lines.append('')
        lines.append('WARNING: other work used more than 10 % of the machine during: ' + ', '.join(warn) +
                     '; those figures are disturbed (see phases in bench.json).')
    for k, v in (res.get('warnings') or {}).items():
        lines.append(f'WARNING in phase {k}: {v}')
    for k, v in (res.get('errors') or {}).items():
        lines.append(f'ERROR in phase {k}: {v}')
    return lines


NOTES = {
    'bare_roundtrip_ms': 'median publish -> reply-callback time of geometry_msgs/AccelStamped between two plain '
                         'rclpy processes (fleet_bench.bench_tools.pingpong ping/echo, own ROS domain id, '
                         'SingleThreadedExecutor spin_once, reliable keep-last 10) after warm-up; p99 alongside.',
    'bare_roundtrip_ms_events': 'details.roundtrip_events: the same ping/echo with rclpy.experimental.EventsExecutor '
                                '(the executor fleet_common.spin gives the nodes); '
                                'details.graph_overhead_ratio_vs_events_roundtrip uses it as the floor instead.',
    'bare_roundtrip_paced': 'details.roundtrip_paced: the EventsExecutor ping/echo with one ping every 0.1 s '
                            '(absolute deadlines), so both processes are idle between pings as the nodes are in '
                            'real-time mode: each round trip pays two wake-ups of idle processes. It is the floor '
                            'under realtime_latency (state -> command is one such round trip plus the work).',
    'lockstep_rtf': 'paper_spiral through `fleet_mission run` (recorder on): metrics.json real_time_factor = sim '
                    'span / wall span of /clock at the recorder (its metadata; the bag is on sim time). '
                    'lockstep_step_ms = 100 / lockstep_rtf (wall ms per 0.1 s step). '
                    'graph_overhead_ratio = lockstep_step_ms / (1.5 x bare_roundtrip_ms): '
                    'a step needs sim -> supervisor -> controller -> sim, 1.5 round trips.',
    'live_view_rtf_cost': 'the paper mission (recorder on) with and without `--foxglove PORT` (the Foxglove server '
                          'in the recorder, no client connected), alternated twice: 1 - RTF with / RTF without, '
                          'median of the pairs (details.live_view has every RTF); on a shared machine the pairs '
                          'are noisy, so also live_view_log_us = CPU per message handed to the server with no '
                          'client (in process), and live_view_cpu_share = that x messages recorded per step / '
                          'CPU of the whole graph per step (lockstep phase).',
    'lockstep_probe': 'details.probe: the same mission with --no-record, watched by a passive probe '
                      '(bench_tools.latency_probe, raw subscriptions to /clock and auv0 odom, hand_accel_cmd, '
                      'wrench_cmd): RTF from /clock, and per step the hops odom(t)->mu(t) (supervisor), '
                      'mu(t)->wrench(t) (controller), wrench(t)->odom(t+0.1) (simulator), all as received by the '
                      'probe.',
    'in_process_speedup': 'lockstep_rtf_single / lockstep_rtf_single_dds: the lockstep phase\'s mission in one '
                          'fleet_container, with the in-process delivery (the default) and then with '
                          'mission.in_process_delivery false (every message through Fast DDS inside the process); '
                          'the two runs back to back, so the machine\'s load is about the same for both.',
    'lockstep_floor_rtf': 'details.floor: bench_tools.lockstep_floor, the lockstep graph of n vehicles (the topics, '
                          'types, QoS, raw publish and take of the single layout, the recorder\'s readers on every '
                          'stream and its progress) in one process on the nodes\' executor, each node only passing '
                          'pre-serialized default messages on: 0.1 s / wall time per step. The single layout\'s '
                          'step costs at least this floor plus what the nodes compute (core loop), encode, decode '
                          'and write.',
    'core_rtf': 'the paper mission in one process, no ROS (fleet_mission.closed_loop.ClosedLoop): what every node '
                'computes, through the same functions, in lockstep order; the controllers one vehicle at a time, '
                'as the nodes do (a batched solve differs in the last bits). Final formation/path error are the '
                'NSB outputs at the last step.',
    'determinism': 'details.determinism: the paper mission flown twice in a row through `fleet_mission run`; every '
                   'stepped stream (odom, water_velocity, hand_accel_cmd, wrench_cmd, hand_state, /fleet/status) '
                   'compared message by message (raw CDR), metrics.json compared apart from wall-clock fields, and '
                   'the first run\'s odometry compared with ClosedLoop bit for bit.',
    'nsb_step_us': 'median NsbSupervisor.step for n vehicles on a 15 m grid (no COLAV, d_COLAV 10 m), straight '
                   'path, no obstacles; the fleet moves as ideal double integrators between steps.',
    'sim_step_us': 'median LauvModel.rk4_substeps(10 x 10 ms) for the whole fleet = one 0.1 s publish period of '
                   'physics; sim_step_us_per_vehicle = that / n. Exponents: log-log least squares over n = 3..200 '
                   '(*_growth_exponent) and over n = 50..200 (*_growth_exponent_tail: where the per-vehicle and '
                   'per-pair work, not the fixed cost of a call, dominates).',
    'lockstep_rtf_50': '50 vehicles in a 15 m grid formation on a straight path (10 controllers per process), '
                       'through `fleet_mission run --no-record`; RTF from the passive /clock probe, so the figure '
                       'is the control graph of docs/DESIGN.md section 1 alone. details.fleet50_recorded (full mode, '
                       'shorter) is the same mission with the recorder (250 topics), RTF from its metrics.json. '
                       'No obstacles; spacing 15 m > d_COLAV, so neither COLAV nor obstacle avoidance is active.',
    'lockstep_rtf_200': 'config/scenarios/fleet_200.yaml (200 vehicles in a 10 x 20 grid 15 m apart on a straight '
                        'line) for config.fleet200_s of sim time through `fleet_mission run --record-profile states`, '
                        'in the layouts grouped (50 controllers per process: 4 controller processes) and single '
                        '(one process); the better RTF (metrics.json, the recorder\'s /clock span), the layout in '
                        'lockstep_rtf_200_layout, both in details.fleet200. Full mode only.',
    'realtime_latency_ms': 'paper mission in simulation.time_mode realtime (--no-record), 3 vehicles. The '
                           'simulator measures it: for the first command of each vehicle answering a state it '
                           'published, receipt time (CLOCK_MONOTONIC) - the state stamp as wall time (the timer tick '
                           'at which sim time reached it), so it includes the physics and publishing before the '
                           'state goes out. p50/p99 over every command of the mission (its end-time log line, also in '
                           '/diagnostics). details.realtime.latency has what a passive probe process sees '
                           '(odom receipt -> wrench receipt for auv0, and odom -> mu: in real time the '
                           'controller answers at once with the latest mu, the supervisor is not on the path).',
    'campaign_missions_per_hour': 'details.campaign: `fleet_mission campaign` of 4 paper missions (config.campaign_s '
                                  'of sim time each, lambda_p2 0.2 / 0.22 / 0.25 / 0.28) on the embedded Dask '
                                  'LocalCluster with --workers 2 (two missions at once), graph and core engine: '
                                  'missions / wall time of the whole command (cluster start, missions, report). '
                                  '_one_at_a_time: the same with --workers 1; campaign_parallel_speedup = the '
                                  'one-at-a-time wall time / the two-at-once wall time.',
    'disturbance': 'phases.<phase>.foreign_share = CPU time used by other processes on the machine during the '
                   'phase / (nproc x wall time). Above 0.10 the table warns: the machine is shared, figures of that '
                   'phase are slower than this code on an idle machine. --wait-idle S waits for a quiet machine.',
    'cpu': 'details.<mission>.cpu: utime+stime of every node process from /proc between the simulator log lines '
           '"simulating" and "end time" (includes the simulator start-up wait), per 0.1 s step; foreign_share = '
           'CPU used by other processes on the machine / (nproc x wall).',
}


# ---------------------------------------------------------------------------- main
def _parse_args(argv):
    parser = argparse.ArgumentParser(prog='fleet_bench.bench', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default='runs/bench', help='output folder (bench.json, bench.txt, work/)')
    parser.add_argument('--quick', action='store_true', help='shorter missions, fewer repeats (~2 min)')
    parser.add_argument('--only', default=None, help=f'comma-separated phases to run ({",".join(PHASES)})')
    parser.add_argument('--wait-idle', type=float, default=0.0,
                        help='before each ROS phase wait up to this many seconds for other work to stop')
    args = parser.parse_args(argv)
    args.phases = PHASES if not args.only else tuple(p.strip() for p in args.only.split(',') if p.strip())
    unknown = [p for p in args.phases if p not in PHASES]
    if unknown:
        parser.error(f'unknown phases {unknown}; choose from {", ".join(PHASES)}')
    return args


def _log(text):
    print(text, file=sys.stderr, flush=True)


class BenchRun:
    """One run of the benchmark: the phases asked for, in PHASES order, each recording its figures
    into ``res`` (``details``, ``errors``, ``warnings``); one phase failing does not lose the others."""

    def __init__(self, args):
        self.args = args
        self.cfg = QUICK if args.quick else FULL
        self.out = Path(args.out).resolve()
        self.work = self.out / 'work'
        self.work.mkdir(parents=True, exist_ok=True)
        self.scen_dir = self.work / 'scenarios'
        self.root = bscn.repo_root()
        self.t0 = time.monotonic()
        machine = machine_info()
        machine['mode'] = 'quick' if args.quick else 'full'
        machine['foreign_load_at_start'] = round(foreign_load(1.0), 3)
        self.machine = machine
        self.res: dict = {'machine': machine, 'config': dict(self.cfg), 'phases': {}, 'details': {}, 'errors': {},
                          'warnings': {}}
        self.details, self.errors, self.warnings = self.res['details'], self.res['errors'], self.res['warnings']
        self.lock = self.rt_events = None

    def phase(self, name, fn, ros=True):
        """Run one phase if it was asked for: its value, or None (not asked for, or failed)."""
        if name not in self.args.phases:
            return None
        if ros and self.args.wait_idle > 0:
            wait_idle(self.args.wait_idle, _log)
        _log(f'[{time.monotonic() - self.t0:6.1f} s] {name} ...')
        try:
            with Phase(name) as ph:
                value = fn()
        except Exception as err:   # one phase failing must not lose the others
            self.errors[name] = f'{type(err).__name__}: {err}'
            _log(f'  {name} failed: {self.errors[name]}')
            return None
        self.res['phases'][name] = ph.as_dict()
        _log(f'  {name}: {ph.wall_s:.1f} s' + (f' (other work {100 * ph.foreign_share:.0f} % of the machine)'
                                               if ph.foreign_share > FOREIGN_WARN else ''))
        return value

    def run(self) -> int:
        for step in (self.micro, self.core, self.roundtrips, self.floor, self.lockstep, self.lockstep_single,
                     self.live_view, self.determinism, self.probe, self.fleet50, self.fleet50_recorded, self.fleet200,
                     self.realtime, self.realtime_layouts, self.campaign):
            step()
        return self.finish()

    def _paper(self, name: str, duration_s: float, time_mode: str = 'lockstep'):
        return bscn.paper_variant(self.scen_dir / f'{name}.yaml', duration_s, time_mode, root=self.root)

    def micro(self):
        micro = self.phase('micro', lambda: run_micro(self.cfg, self.root), ros=False)
        if not micro:
            return
        res = self.res
        self.details['micro'] = micro
        res['nsb_step_us'] = {n: micro['nsb'][n]['median_us'] for n in NS}
        res['sim_step_us'] = {n: micro['sim'][n]['median_us'] for n in NS}
        res['sim_step_us_per_vehicle'] = {n: micro['sim'][n]['per_vehicle_us'] for n in NS}
        for key in ('nsb_growth_exponent', 'sim_growth_exponent', 'nsb_growth_exponent_tail',
                    'sim_growth_exponent_tail'):
            res[key] = micro[key]
        if any(micro['nsb'][n]['colav_active'] for n in NS):
            self.errors['micro'] = 'COLAV became active in the nsb micro benchmark (it should not)'

    def core(self):
        core = self.phase('core', lambda: run_core(self.cfg, self.root), ros=False)
        if core:
            self.details['core'] = core
            self.res['core_rtf'] = core['rtf']
            self.res['core_formation_error_final_m'] = core['formation_error_final_m']
            self.res['core_path_error_final_m'] = core['path_error_final_m']

    def roundtrips(self):
        cfg, work = self.cfg, self.work
        rt = self.phase('roundtrip', lambda: run_roundtrip(cfg, work, 'single'))
        self.rt_events = self.phase('roundtrip_events', lambda: run_roundtrip(cfg, work, 'events'))
        if self.rt_events:
            self.details['roundtrip_events'] = self.rt_events
        rt_paced = self.phase('roundtrip_paced', lambda: run_roundtrip(cfg, work, 'events', period_s=0.1))
        if rt_paced:
            self.details['roundtrip_paced'] = rt_paced
        if rt:
            self.details['roundtrip'] = rt
            self.res['bare_roundtrip_ms'] = rt['median_ms']
            self.res['bare_roundtrip_ms_p99'] = rt['p99_ms']

    def floor(self):
        floor = self.phase('floor', lambda: run_floor(self.args.quick, self.work))
        if floor:
            self.details['floor'] = floor
            self.res['lockstep_floor_rtf'] = {n: result['rtf'] for n, result in floor.items()}

    def lockstep(self):
        cfg, res = self.cfg, self.res
        lock = self.lock = self.phase('lockstep', lambda: run_mission(
            'paper_lockstep', self._paper('paper_lockstep', cfg['paper_s']), self.work, record=True, probe=False,
            probe_clock=False, duration_s=cfg['paper_s'], log=_log))
        if not lock:
            return
        self.details['lockstep'] = lock
        rtf = (lock.get('metrics') or {}).get('real_time_factor')
        if rtf and lock['sim_reached_end']:
            res['lockstep_rtf'] = rtf
            res['lockstep_step_ms'] = 100.0 / rtf
            if res.get('bare_roundtrip_ms'):
                res['graph_overhead_ratio'] = res['lockstep_step_ms'] / (1.5 * res['bare_roundtrip_ms'])
            if self.rt_events:
                self.details['graph_overhead_ratio_vs_events_roundtrip'] = \
                    res['lockstep_step_ms'] / (1.5 * self.rt_events['median_ms'])
        if lock['exit_code'] != 0 or not rtf:
            self.errors['lockstep'] = f'mission exit {lock["exit_code"]} ({lock.get("exit_reason")})' + \
                (f'; bench: {lock["bench_interrupted"]}' if lock.get('bench_interrupted') else '') + \
                ('' if rtf else '; no RTF')

    def lockstep_single(self):
        """The lockstep phase's mission, recorded, with every node in one fleet_container: with the
        in-process delivery (the default) and, right after, without it (everything through DDS)."""
        paper_s = self.cfg['paper_s']
        runs = self.phase('lockstep_single', lambda: {
            key: run_mission(f'paper_lockstep_{key}', scenario, self.work, record=True, probe=False,
                             probe_clock=False, duration_s=paper_s, log=_log, layout='single')
            for key, scenario in (('single', self._paper('paper_lockstep', paper_s)),
                                  ('single_dds', self._paper_over_dds('paper_lockstep_dds', paper_s)))})
        if not runs:
            return
        for key, single in runs.items():
            self.details[f'lockstep_{key}'] = single
            rtf = (single.get('metrics') or {}).get('real_time_factor')
            if rtf and single['sim_reached_end']:
                self.res[f'lockstep_rtf_{key}'] = rtf
            if single['exit_code'] != 0 or not rtf:
                self.errors[f'lockstep_{key}'] = f'mission exit {single["exit_code"]} ({single.get("exit_reason")})'
            elif self.lock and self.lock.get('metrics') and single['metrics'] != {
                    **self.lock['metrics'], 'wall_time_s': single['metrics']['wall_time_s'],
                    'real_time_factor': rtf}:
                self.errors[f'lockstep_{key}'] = 'the single layout gave other metrics than the per-node one'
        if self.res.get('lockstep_rtf_single') and self.res.get('lockstep_rtf_single_dds'):
            self.res['in_process_speedup'] = self.res['lockstep_rtf_single'] / self.res['lockstep_rtf_single_dds']

    def _paper_over_dds(self, name: str, duration_s: float) -> Path:
        """The lockstep paper scenario with mission.in_process_delivery false."""
        path = self._paper(name, duration_s)
        data = yaml.safe_load(path.read_text())
        data['mission']['in_process_delivery'] = False
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    def live_view(self):
        live = self.phase('live_view', lambda: run_live_view(self.cfg, self.scen_dir, self.work, self.root, _log))
        if not live:
            return
        res = self.res
        self.details['live_view'] = live
        if live.get('rtf_cost') is not None:
            res['live_view_rtf_cost'] = live['rtf_cost']
        res['live_view_log_us'] = live['log_us_no_client']
        cpu = (self.lock or {}).get('cpu') if self.lock else None
        if cpu and cpu.get('cpu_ms_per_step'):
            # Messages per step the recorder writes, over the CPU the whole graph spends per step.
            steps = max(1, int(round(self.cfg['paper_s'] * 10)))
            written = (self.lock.get('messages_recorded') or 0) / steps
            if written:
                res['live_view_cpu_share'] = written * live['log_us_no_client'] * 1e-3 / \
                    sum(cpu['cpu_ms_per_step'].values())
        if live.get('error'):
            self.errors['live_view'] = live['error']

    def determinism(self):
        det = self.phase('determinism', lambda: run_determinism(
            self._paper('paper_determinism', self.cfg['paper_s']), self.work, _log))
        if not det:
            return
        self.details['determinism'] = det
        self.res['determinism_runs_identical'] = det['runs_identical']
        self.res['determinism_graph_equals_closed_loop'] = det['graph_equals_closed_loop']
        if not (det['runs_identical'] and det['graph_equals_closed_loop'] and not det['metrics_differing']):
            self.errors['determinism'] = (f"runs: {det['first_difference'] or 'identical'}; metrics differing: "
                                          f"{det['metrics_differing'] or 'none'}; graph vs closed loop: "
                                          f"{det['first_state_difference'] or 'identical'}")

    def probe(self):
        probe_s = self.cfg['probe_s']
        probe = self.phase('probe', lambda: run_mission(
            'paper_lockstep_probe', self._paper('paper_lockstep_probe', probe_s), self.work, record=False,
            probe=True, probe_clock=True, duration_s=probe_s, log=_log))
        if probe:
            self.details['probe'] = probe
            if probe['exit_code'] != 0:
                self.errors['probe'] = f'mission exit {probe["exit_code"]} ({probe.get("exit_reason")})' + \
                    (f'; bench: {probe["bench_interrupted"]}' if probe.get('bench_interrupted') else '')

    def _formation(self, name: str, duration_s: float, record: bool):
        n50 = self.cfg['fleet_n']
        scenario = bscn.formation_scenario(self.scen_dir / f'{name}.yaml', n50, duration_s,
                                           controllers_per_process=10, root=self.root)
        return run_mission(name, scenario, self.work, record=record, probe=not record, probe_clock=not record,
                           duration_s=duration_s, log=_log)

    def fleet50(self):
        fleet = self.phase('fleet50', lambda: self._formation(f'formation_{self.cfg["fleet_n"]}',
                                                              self.cfg['fleet_s'], record=False))
        if not fleet:
            return
        self.details['fleet50'] = fleet
        # Unrecorded, the mission is stopped once /clock reaches its end: that can come before the
        # simulator logs the last step answered (its 'end time' line), so the probe's clock counts too:
        # the last stamp it saw (it may have joined after the first ones, with 50 vehicles to discover).
        clock_reached_end = 'clock' in fleet and fleet['clock']['last_s'] >= self.cfg['fleet_s'] - 0.1 - 1e-9
        if 'clock' in fleet and (fleet['sim_reached_end'] or clock_reached_end):
            self.res['lockstep_rtf_50'] = fleet['clock']['rtf']
        if fleet['exit_code'] != 0 or 'clock' not in fleet:
            self.errors['fleet50'] = f'mission exit {fleet["exit_code"]} ({fleet.get("exit_reason")})' + \
                (f'; bench: {fleet["bench_interrupted"]}' if fleet.get('bench_interrupted') else '') + \
                ('' if 'clock' in fleet else '; no /clock seen by the probe')

    def fleet50_recorded(self):
        if self.cfg['fleet_rec_s'] <= 0:
            return
        fleet_rec = self.phase('fleet50_recorded', lambda: self._formation(
            f'formation_{self.cfg["fleet_n"]}_recorded', self.cfg['fleet_rec_s'], record=True))
        if fleet_rec:
            self.details['fleet50_recorded'] = fleet_rec
            if fleet_rec['exit_code'] != 0:
                self.warnings['fleet50_recorded'] = f'mission exit {fleet_rec["exit_code"]} ' \
                                                    f'({fleet_rec.get("exit_reason")})'

    def fleet200(self):
        duration_s = self.cfg['fleet200_s']
        if duration_s <= 0:
            return
        scenarios = {layout: bscn.scenario_variant(bscn.FLEET_200_SCENARIO, self.scen_dir / f'fleet_200_{layout}.yaml',
                                                   duration_s, root=self.root, layout=layout,
                                                   controllers_per_process=FLEET200_CONTROLLERS_PER_PROCESS)
                     for layout in FLEET200_LAYOUTS}
        runs = self.phase('fleet200', lambda: {layout: run_mission(
            f'fleet_200_{layout}', scenarios[layout], self.work, record=True, probe=False, probe_clock=False,
            duration_s=duration_s, log=_log, extra_args=('--record-profile', FLEET200_PROFILE), layout=layout)
            for layout in FLEET200_LAYOUTS})
        if not runs:
            return
        self.details['fleet200'] = runs
        rtfs = {layout: (run.get('metrics') or {}).get('real_time_factor') for layout, run in runs.items()
                if run['sim_reached_end'] and run['exit_code'] == 0}
        rtfs = {layout: rtf for layout, rtf in rtfs.items() if rtf}
        # A recording that lost steps is not the mission: the best of the complete ones when there are any.
        complete = [layout for layout in rtfs if (runs[layout].get('metrics') or {}).get('deterministic')]
        if rtfs:
            best = max(complete or rtfs, key=rtfs.get)
            self.res['lockstep_rtf_200'], self.res['lockstep_rtf_200_layout'] = rtfs[best], best
        if rtfs and not complete:
            self.warnings['fleet200'] = 'no layout recorded the mission completely (metrics.json deterministic false)'
        failed = [f'{layout}: mission exit {run["exit_code"]} ({run.get("exit_reason")})' +
                  (f'; bench: {run["bench_interrupted"]}' if run.get('bench_interrupted') else '')
                  for layout, run in runs.items() if layout not in rtfs]
        if failed:
            self.errors['fleet200'] = '; '.join(failed)

    def _realtime_with_retry(self, suffix: str = ''):
        # One retry: a failed attempt is reported (warnings.realtime, details.realtime.failed_attempts; its
        # logs stay in work/missions/paper_realtime), not hidden.
        failed = []
        realtime_s = self.cfg['realtime_s']
        layout = REALTIME_LAYOUTS[suffix]
        scenario = bscn.paper_variant(self.scen_dir / f'paper_realtime{suffix}.yaml', realtime_s, 'realtime',
                                      root=self.root, process_layout=layout)
        for attempt in range(2):
            r = run_mission(f'paper_realtime{suffix}' + ('_retry' if attempt else ''), scenario, self.work,
                            record=False, probe=True, probe_clock=False, duration_s=realtime_s, log=_log,
                            layout=layout)
            if r['exit_code'] == 0 and r.get('sim_reached_end'):
                break
            failed.append({k: r.get(k) for k in ('exit_code', 'exit_reason', 'bench_interrupted', 'cli_log_tail')})
            _log(f'  realtime attempt {attempt + 1} failed: {r.get("exit_reason")}')
        r['failed_attempts'] = failed
        return r

    def realtime(self, suffix: str = ''):
        """The real-time paper mission in one layout (REALTIME_LAYOUTS): state stamp -> command."""
        name = f'realtime{suffix}'
        real = self.phase(name, lambda: self._realtime_with_retry(suffix))
        if not real:
            return
        self.details[name] = real
        lat = real.get('sim_command_latency')
        if real['failed_attempts']:
            self.warnings[name] = f'{len(real["failed_attempts"])} failed attempt(s): ' + \
                '; '.join(str(f.get('exit_reason')) for f in real['failed_attempts'])
        if lat and real['exit_code'] == 0:
            self.res[f'realtime_latency_ms_p50{suffix}'] = lat['p50']
            self.res[f'realtime_latency_ms_p99{suffix}'] = lat['p99']
        elif not lat:
            self.errors[name] = (self.errors.get(name, '') + f'; no latency samples (mission exit '
                                 f'{real["exit_code"]}, {real.get("exit_reason")})').lstrip('; ')

    def realtime_layouts(self):
        """The other layouts' real-time latency, and the best of all layouts measured."""
        for suffix in REALTIME_LAYOUTS:
            if suffix:
                self.realtime(suffix)
        measured = {REALTIME_LAYOUTS[s]: self.res[f'realtime_latency_ms_p99{s}'] for s in REALTIME_LAYOUTS
                    if self.res.get(f'realtime_latency_ms_p99{s}') is not None}
        if measured:
            best = min(measured, key=measured.get)
            self.res['realtime_latency_ms_p99_best'] = measured[best]
            self.res['realtime_best_layout'] = best

    def campaign(self):
        camp = self.phase('campaign', lambda: run_campaign_bench(self.root / bscn.PAPER_SCENARIO,
                                                                 self.cfg['campaign_s'], self.work, _log))
        if not camp:
            return
        res = self.res
        self.details['campaign'] = camp
        res['campaign_missions_per_hour'] = {e: camp[e]['two_at_once']['missions_per_hour'] for e in ('graph', 'core')}
        res['campaign_missions_per_hour_one_at_a_time'] = {
            e: camp[e]['one_at_a_time']['missions_per_hour'] for e in ('graph', 'core')}
        res['campaign_parallel_speedup'] = {e: camp[e]['speedup'] for e in ('graph', 'core')}

    def finish(self) -> int:
        """Goals, the table (printed and OUT/bench.txt) and OUT/bench.json; 1 if a phase had an error."""
        res, machine = self.res, self.machine
        machine['loadavg_end'] = list(os.getloadavg())
        machine['bench_wall_s'] = round(time.monotonic() - self.t0, 1)
        machine['date'] = datetime.datetime.now().astimezone().isoformat(timespec='seconds')
        res['notes'] = dict(NOTES)
        res['goals'] = {k: _goal(k, res.get(k) if '[' not in k else (res.get('nsb_step_us') or {}).get(50))
                        for k in GOALS}
        for key in ('errors', 'warnings'):
            if not res[key]:
                del res[key]
        table = build_table(res)
        table.append('')
        table.append(f'bench wall time {machine["bench_wall_s"]:.0f} s; figures in {self.out / "bench.json"}')
        text = '\n'.join(table)
        print(text)
        (self.out / 'bench.txt').write_text(text + '\n')
        (self.out / 'bench.json').write_text(json.dumps(res, indent=2, default=_json_default) + '\n')
        return 0 if not res.get('errors') else 1


def main(argv=None) -> int:
    return BenchRun(_parse_args(argv)).run()


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f'not JSON serializable: {type(value)}')


if __name__ == '__main__':
    sys.exit(main())
