"""fleet_mission: run a scenario through the real multi-process ROS 2 graph, record it, report it.

    fleet_mission run SCENARIO.yaml [--out DIR] [--seed N] [--no-record] [--quiet] [--foxglove [PORT]]
                                    [--network MODE] [--layout per_node|grouped|single]
                                    [--record-profile all|states|minimal]
    fleet_mission record SCENARIO.yaml --out DIR [--seed N] [--network MODE]
    fleet_mission report RUN_DIR_OR_BAG [--out DIR]
    fleet_mission validate SCENARIO.yaml
    fleet_mission schema
    fleet_mission campaign FILE.yaml [--out DIR] [--workers N] [--scheduler ADDR] [--engine graph|core]
    fleet_mission campaign-report DIR

Exit codes: 0 mission completed; 1 a node failed or the mission was aborted; 2 invalid
scenario or arguments (nothing was started); 130 interrupted by Ctrl-C / SIGTERM (the
recording and report are still written).

Network (``--network``): ``local`` (default) binds every DDS socket of the mission to the loopback
interface; ``multi-host`` uses subnet discovery, for nodes on other machines (see README,
"Security and isolation").
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import sys
from pathlib import Path
from typing import Optional

from fleet_scenario import scenario as scn
from .mission import Interrupted, MissionFailed, MissionRun, Progress, StopRequest
from .processes import NETWORK_MODES, describe_exit, network_environment

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_INTERRUPTED = 0, 1, 2, 130
RUN_MARKER = 'mission.json'


def _prepare_out_dir(out: Path) -> None:
    if out.exists():
        entries = list(out.iterdir())
        if entries and not (out / RUN_MARKER).exists() and not (out / 'params').exists():
            raise scn.ScenarioError(f'--out: {out} exists and is not a previous mission run; '
                                    'refusing to overwrite it')
        for entry in entries:  # a previous run of ours: replace it
            shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
    out.mkdir(parents=True, exist_ok=True)


def _overrides(args) -> dict:
    """The scenario fields the command line sets (--layout, --record-profile)."""
    overrides = {}
    if args.layout is not None:
        overrides['mission.process_layout'] = args.layout
    if args.record_profile is not None:
        overrides['mission.record_profile'] = args.record_profile
    return overrides


def run(args) -> int:
    try:
        scenario = scn.load(args.scenario, _overrides(args))
        if args.seed is not None:
            scenario.data['seed'] = scn.check_seed('--seed', args.seed)
        out = Path(args.out or Path('runs') / scenario.name).resolve()
        _prepare_out_dir(out)
    except scn.ScenarioError as err:
        print(f'fleet_mission: invalid scenario: {err}', file=sys.stderr)
        return EXIT_INVALID
    record = scenario.data['mission']['record'] and not args.no_record
    problem = _live_view_problem(args.foxglove, record)
    if problem:
        print(f'fleet_mission: --foxglove: {problem}', file=sys.stderr)
        return EXIT_INVALID
    (out / 'scenario.yaml').write_text(Path(args.scenario).read_text())
    for warning in scn.feasibility_warnings(scenario):
        print(f'fleet_mission: warning: {warning}', file=sys.stderr)
    if args.foxglove is not None and not args.quiet:
        print(f'{scenario.name}: live view on ws://localhost:{args.foxglove} (Foxglove: Open connection, '
              'Foxglove WebSocket)', file=sys.stderr)
    exit_code, outcome = _fly(scenario, out, record, args.quiet, args.foxglove, args.network)
    if outcome.failed is not None:
        print(f'fleet_mission: {outcome.exit_reason}. Last lines of its log ({outcome.failed.log_path}):',
              file=sys.stderr)
        print('\n'.join('    ' + line for line in outcome.failed.log_tail(15).splitlines()), file=sys.stderr)
    elif exit_code != EXIT_OK:
        print(f'fleet_mission: {outcome.exit_reason}', file=sys.stderr)
    mission = {'scenario': scenario.name, 'seed': scenario.data['seed'], 'exit_reason': outcome.exit_reason,
               'exit_code': exit_code, 'wall_time_total_s': outcome.wall_time_s,
               'ros_domain_id': outcome.domain_id, 'network': args.network, 'recorded': record,
               'node_exit_codes': outcome.node_exit_codes, 'node_cpu_time_s': outcome.node_cpu_time_s,
               **_mission_timeline(out / 'bag' if record else None, outcome.clock_timeline)}
    (out / RUN_MARKER).write_text(json.dumps(mission, indent=2) + '\n')
    metrics = None
    if record:
        metrics = _write_report(out, scenario, outcome.exit_reason)
        if metrics is None:
            exit_code = exit_code or EXIT_FAILED
    _print_summary(out, scenario, metrics, outcome.exit_reason, args.quiet)
    return exit_code


def _live_view_problem(port: Optional[int], record: bool) -> Optional[str]:
    """Why ``--foxglove PORT`` cannot work (checked before any node starts), or None."""
    if port is None:
        return None
    if not record:
        return 'the live view streams what the recorder records: drop --no-record (or record: false)'
    from .live_view import LiveViewError, check_port_free, foxglove_module
    try:
        foxglove_module()
        check_port_free(port)
    except LiveViewError as err:
        return str(err)
    return None


def _mission_timeline(bag: Optional[Path], from_clock: dict) -> dict:
    """mission.json's timeline: how the bag is logged, the wall time and real-time factor of the
    simulated span (the recorder's, else the orchestrator's own view of /clock)."""
    recorded = {}
    if bag is not None and (bag / 'metadata.yaml').is_file():
        import yaml
        info = yaml.safe_load((bag / 'metadata.yaml').read_text()).get('rosbag2_bagfile_information', {})
        recorded = dict(info.get('custom_data') or {})
    custom, source = (recorded, 'recorder') if 'real_time_factor' in recorded else (from_clock, 'orchestrator')

    def number(key):
        try:
            return float(custom[key])
        except (KeyError, ValueError):
            return None
    return {'bag_log_time': recorded.get('log_time'),
            'sim_time_s': number('sim_time_s'), 'sim_wall_time_s': number('sim_wall_time_s'),
            'real_time_factor': number('real_time_factor'), 'timeline_from': source}


def _fly(scenario: scn.Scenario, out: Path, record: bool, quiet: bool, foxglove_port: Optional[int] = None,
         network: str = 'local'):
    """Run the mission with SIGINT/SIGTERM turned into a clean stop; (exit code, outcome)."""
    stop_request = StopRequest()
    old_handlers = {s: signal.signal(s, lambda signum, _frame: stop_request.request(signum))
                    for s in (signal.SIGINT, signal.SIGTERM)}
    progress = Progress(sys.stderr.isatty() and not quiet)
    exit_code, exit_reason, failed = EXIT_OK, 'unknown', None
    mission = None
    try:
        mission = MissionRun(scenario, out, record, scenario.data['seed'], progress, foxglove_port, network,
                             stop_request)
        mission.start()
        exit_reason = mission.follow()
    except Interrupted:
        exit_reason = f'interrupted by {signal.Signals(stop_request.signal).name}'
        exit_code = EXIT_INTERRUPTED
    except MissionFailed as err:
        exit_code, failed = EXIT_FAILED, err.failed
        exit_reason = f'node {failed.name} {describe_exit(failed.poll())}' if failed is not None else str(err)
    finally:
        # No second Ctrl-C or SIGTERM while the nodes are stopped: dying here would leave them
        # running (a campaign worker that dies sends its mission one SIGTERM, maybe just now).
        for sig in old_handlers:
            signal.signal(sig, signal.SIG_IGN)
        progress.done()
        outcome = mission.stop() if mission is not None else None
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
    outcome.exit_reason, outcome.failed = exit_reason, failed
    return exit_code, outcome


def _write_report(out: Path, scenario: scn.Scenario, exit_reason: str) -> Optional[dict]:
    from fleet_analysis.report import write_report
    try:
        return write_report(out / 'bag', out, d_colav_m=scenario.data['supervisor']['d_colav_m'],
                            scenario_name=scenario.name, exit_reason=exit_reason)
    except Exception as err:  # a report failure must not hide the mission's own outcome
        print(f'fleet_mission: could not write the report from {out / "bag"}: {err}', file=sys.stderr)
        return None


def _fmt(value, unit='', digits=3):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    return f'{value:.{digits}f}{unit}'


def _print_summary(out: Path, scenario, metrics, exit_reason, quiet):
    """The summary of a run (``fleet_mission run`` and ``report``); ``scenario`` may be None."""
    if quiet:
        return
    name = scenario.name if scenario is not None else (metrics or {}).get('scenario') or 'mission'
    print(f'{name}: {exit_reason + "; " if exit_reason else ""}output in {out}')
    if not metrics:
        return
    sim_s, rtf = metrics.get('sim_time_s'), metrics.get('real_time_factor')
    # The real-time factor is over the simulated span only; the bag's wall span also holds the
    # start-up (latched messages recorded before the clock starts).
    sim_wall_s = sim_s / rtf if sim_s is not None and rtf else None
    print(f'  sim {_fmt(sim_s, " s", 1)} in {_fmt(sim_wall_s, " s", 1)} wall (real-time factor '
          f'{_fmt(rtf, "", 1)}); recording {_fmt(metrics.get("wall_time_s"), " s", 1)} wall with start-up')
    print(f'  final formation error {_fmt(metrics.get("formation_error_final_m"), " m")}, '
          f'final path error {_fmt(metrics.get("path_error_final_m"), " m")}')
    print(f'  min inter-vehicle distance {_fmt(metrics.get("min_inter_vehicle_distance_m"), " m", 2)}, '
          f'min obstacle clearance {_fmt(metrics.get("min_obstacle_clearance_m"), " m", 2)}, '
          f'max angular rate {_fmt(metrics.get("max_angular_rate_rad_s"), " rad/s")}')
    print(f'  thrust saturated {_saturation_text(metrics.get("thrust_saturated_s"))}')
    theorem4 = _theorem4_text(metrics.get('theorem4'))
    if theorem4:
        print(f'  {theorem4}')
    if metrics.get('deterministic') is False:
        print('  NOT deterministic: ' + _nondeterminism_text(metrics.get('nondeterminism') or []))


#: The summary shows this many reasons a run is not deterministic, each cut at REASON_CHARS (a
#: 200-vehicle run that lost steps has a reason per stream, 800 of them); metrics.json has them all.
SUMMARY_REASONS = 4
REASON_CHARS = 160


def _nondeterminism_text(reasons) -> str:
    """The first SUMMARY_REASONS reasons, each at most REASON_CHARS long, and how many are left out."""
    shown = [reason if len(reason) <= REASON_CHARS else reason[:REASON_CHARS - 1].rstrip() + '…'
             for reason in reasons[:SUMMARY_REASONS]]
    left = len(reasons) - len(shown)
    cut = left or any(len(reason) > REASON_CHARS for reason in reasons[:SUMMARY_REASONS])
    return '; '.join(shown) + (f'; and {left} more' if left else '') + \
        (" (all in metrics.json, 'nondeterminism')" if cut else '')


def _theorem4_text(theorem4) -> Optional[str]:
    """'Theorem 4: holds|does not hold (alpha_bar_y .., alpha_bar_z .. at x2_bar .. m/s)', or None."""
    if not theorem4 or not theorem4.get('available') or theorem4.get('sufficient_condition_holds') is None:
        return None
    verdict = 'holds' if theorem4['sufficient_condition_holds'] else 'does not hold'
    return (f'Theorem 4: {verdict} (alpha_bar_y {_fmt(theorem4.get("alpha_bar_y"), "", 2)}, alpha_bar_z '
            f'{_fmt(theorem4.get("alpha_bar_z"), "", 2)} at x2_bar {_fmt(theorem4.get("x2_bar_mps"), " m/s", 2)})')


def _saturation_text(saturated) -> str:
    """'0 s', or the total and the vehicles that saturated, e.g. '0.5 s (auv0 0.5 s)'."""
    if not saturated or saturated.get('total') is None:
        return 'n/a'
    per = [f'{name} {seconds:g} s' for name, seconds in (saturated.get('per_vehicle') or {}).items() if seconds]
    return f'{saturated["total"]:g} s' + (f' ({", ".join(per)})' if per else '')


def report(args) -> int:
    from fleet_analysis.report import write_report
    target = Path(args.target).resolve()
    bag = target / 'bag' if (target / 'bag').is_dir() else target
    out = Path(args.out).resolve() if args.out else (target if bag != target else target.parent)
    d_colav = None
    name = None
    exit_reason = None
    scenario_file = out / 'scenario.yaml'
    if scenario_file.is_file():
        try:
            sc = scn.load(scenario_file)
            d_colav, name = sc.data['supervisor']['d_colav_m'], sc.name
        except scn.ScenarioError:
            pass
    if (out / RUN_MARKER).is_file():
        exit_reason = json.loads((out / RUN_MARKER).read_text()).get('exit_reason')
    if not (bag / 'metadata.yaml').is_file():
        print(f'fleet_mission: {bag} is not a rosbag2 folder (no metadata.yaml)', file=sys.stderr)
        return EXIT_INVALID
    out.mkdir(parents=True, exist_ok=True)
    metrics = write_report(bag, out, d_colav_m=d_colav, scenario_name=name, exit_reason=exit_reason)
    for note in metrics.get('notes') or []:
        print(f'fleet_mission: report: {note}', file=sys.stderr)
    _print_summary(out, None, metrics, exit_reason, quiet=False)
    drawn = [f for f in (metrics.get('figures') or {}).values() if f]
    print(f'  written: metrics.json{"".join(", " + f for f in drawn)}')
    return EXIT_OK


def validate(args) -> int:
    """Every problem of the scenario, one line each (``fleet_mission run`` names the first)."""
    try:
        sc = scn.load(args.scenario)
    except scn.ScenarioError as err:
        for problem in err.errors:
            print(f'fleet_mission: invalid scenario: {problem}', file=sys.stderr)
        if len(err.errors) > 1:
            print(f'fleet_mission: {args.scenario}: {len(err.errors)} problems', file=sys.stderr)
        return EXIT_INVALID
    print(f'{args.scenario}: valid ({sc.n} vehicles: {", ".join(sc.vehicle_names)})')
    for warning in scn.feasibility_warnings(sc):
        print(f'fleet_mission: warning: {warning}', file=sys.stderr)
    return EXIT_OK


def record(args) -> int:
    """Record a mission whose nodes are started by hand, as ``run`` would: DIR/bag, DIR/scenario.yaml."""
    import subprocess
    from .mission import recorder_command
    try:
        scenario = scn.load(args.scenario)
        seed = scn.check_seed('--seed', args.seed) if args.seed is not None else scenario.data['seed']
        out = Path(args.out).resolve()
        _prepare_out_dir(out)
    except scn.ScenarioError as err:
        print(f'fleet_mission: invalid scenario: {err}', file=sys.stderr)
        return EXIT_INVALID
    (out / 'scenario.yaml').write_text(Path(args.scenario).read_text())
    print(f'recording into {out / "bag"}; start fleet_sim with -p wait_for_recorder:=true. '
          'The recorder stops by itself at the last step; then: fleet_mission report ' + str(out), file=sys.stderr)
    try:
        return subprocess.run(recorder_command(scenario, out / 'bag', seed),
                              env=network_environment(dict(os.environ), args.network == 'local')).returncode
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='fleet_mission', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    p_run = sub.add_parser('run', help='run a scenario end to end')
    p_run.add_argument('scenario')
    p_run.add_argument('--out', help='output folder (default runs/<scenario name>)')
    p_run.add_argument('--no-record', action='store_true', help='do not record a bag (no report)')
    p_run.add_argument('--seed', type=int, help="seed of the mission's random draws (overrides the scenario's)")
    p_run.add_argument('--quiet', action='store_true', help='no progress line and no summary')
    p_run.add_argument('--foxglove', nargs='?', type=int, const=8765, default=None, metavar='PORT',
                       help='watch the mission live: a Foxglove WebSocket server on ws://localhost:PORT '
                            '(default 8765) streams every recorded topic')
    network_help = ("'local' (default): every DDS socket on the loopback interface; 'multi-host': subnet "
                    'discovery (with your own FASTRTPS_DEFAULT_PROFILES_FILE, if set)')
    p_run.add_argument('--network', choices=NETWORK_MODES, default='local', help=network_help)
    p_run.add_argument('--layout', choices=scn.PROCESS_LAYOUTS, default=None,
                       help='how the nodes share processes (overrides mission.process_layout): per_node, '
                            'grouped or single (every node and the recorder in one process)')
    p_run.add_argument('--record-profile', choices=scn.RECORD_PROFILES, default=None,
                       help='what the bag holds (overrides mission.record_profile): all, states or minimal')
    p_run.set_defaults(func=run)
    p_rec = sub.add_parser('record', help='record a mission whose nodes you start by hand (as run records)')
    p_rec.add_argument('scenario')
    p_rec.add_argument('--out', required=True, help='folder for bag/ and scenario.yaml (fleet_mission report DIR)')
    p_rec.add_argument('--seed', type=int, help='the seed the nodes were started with (default: the scenario\'s)')
    p_rec.add_argument('--network', choices=NETWORK_MODES, default='local', help=network_help)
    p_rec.set_defaults(func=record)
    p_rep = sub.add_parser('report', help='recompute metrics.json and the figures from a bag')
    p_rep.add_argument('target', help='a run folder (with bag/) or a rosbag2 folder')
    p_rep.add_argument('--out', help='where to write (default: the run folder)')
    p_rep.set_defaults(func=report)
    p_val = sub.add_parser('validate', help='check a scenario file and exit')
    p_val.add_argument('scenario')
    p_val.set_defaults(func=validate)
    p_sch = sub.add_parser('schema', help='print every scenario field with type, range and meaning')
    p_sch.set_defaults(func=lambda a: print(scn.describe_schema()) or EXIT_OK)
    from .campaign.command import add_subcommands   # campaign, campaign-report (exit codes there)
    add_subcommands(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
