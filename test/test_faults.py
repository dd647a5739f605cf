"""Faults during a running mission, through the real multi-process graph.

a. one vehicle's odometry muted for 3 s of wall time (fault injection through the simulator's
   parameter service) during `fleet_mission run`: flagged stale, the others commanded, back
   after it, the mission completes;
b. the supervisor killed: controllers go to the failsafe output by their mu timeout, the
   simulator keeps stepping;
c. the simulator killed and restarted: controllers and supervisor accept the new clock and
   the new run proceeds;
d. a controller killed: the simulator reports it and keeps going; `fleet_mission run`
   reports it and exits 1.
In every case the recording is readable and holds the messages up to the fault.

Graphs b-d that must outlive the fault are assembled here from the parameters
fleet_scenario.scenario generates (the orchestrator, by design, stops a mission whose node died;
tests a and d also run through `fleet_mission run`, on this test's reserved domain id so that
the test process can join the graph).
"""
import json
import os
import signal
import time

import numpy as np
import pytest

from faults_helpers import (QUICK_LOCKSTEP, Graph, MissionDomain, child_pid_with_arg, finish, fleet_mission_popen,
                            mission_json, read_bag, scenario_file, set_parameter, stamp_s)
from harness import make_node, spin_until

pytestmark = pytest.mark.ros

NAMES = ['auv0', 'auv1', 'auv2']


def _kill(proc_or_pid):
    pid = proc_or_pid if isinstance(proc_or_pid, int) else proc_or_pid.pid
    os.kill(pid, signal.SIGKILL)


def _by_stamp(messages):
    return sorted(((stamp_s(m), m) for _, m in messages), key=lambda x: x[0])


# ---------------------------------------------------------------------------------------------- a
def test_muted_odometry_flags_the_vehicle_stale_and_the_mission_completes(ros_domain, ros_in_test, tmp_path):
    from fleet_common import conversions as cv
    from fleet_common.qos import STATUS_QOS
    from rosgraph_msgs.msg import Clock
    from fleet_msgs.msg import FleetStatus
    duration = 120.0
    scenario = scenario_file(tmp_path, **{'mission.duration_s': duration, 'supervisor.state_timeout_s': 0.3,
                                          **QUICK_LOCKSTEP})
    out = tmp_path / 'run'
    domain = MissionDomain(ros_domain, tmp_path / 'locks')
    node, executor = make_node(ros_in_test, 'fault_injector')
    clock, status = [], []      # live, lossy (this process may lag behind the mission): pacing only
    node.create_subscription(Clock, '/clock', lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9), 50)
    node.create_subscription(FleetStatus, '/fleet/status', status.append, STATUS_QOS)
    mission = fleet_mission_popen(scenario, out, env=domain.env)
    try:
        # (relative pacing: discovery of the simulator can take seconds on a loaded machine)
        assert spin_until(executor, lambda: clock and status, 90, watch=[mission]), \
            f'mission not running: {mission.poll()}'
        assert spin_until(executor, lambda: clock[-1] >= clock[0] + 2.0, 30, watch=[mission])
        refused = set_parameter(executor, node, '/fleet_sim/set_parameters', 'faults.mute_odometry', ['auv7'])
        assert not refused.successful and 'unknown vehicles' in refused.reason
        muted = set_parameter(executor, node, '/fleet_sim/set_parameters', 'faults.mute_odometry', ['auv1'])
        assert muted.successful, muted.reason
        t_mute = clock[-1]
        n_status = len(status)
        # At least 3 s of wall time without auv1, and until this (possibly lagging) node saw it flagged.
        muted_at = time.monotonic()
        spin_until(executor, lambda: time.monotonic() - muted_at >= 3.0 and any(
            list(s.stale_vehicles) == ['auv1'] for s in status[n_status:]), 30, watch=[mission])
        unmuted = set_parameter(executor, node, '/fleet_sim/set_parameters', 'faults.mute_odometry', [])
        assert unmuted.successful, unmuted.reason
        t_unmute = clock[-1]
        assert t_unmute < duration - 5.0, f'the outage lasted until {t_unmute} s of a {duration} s mission'
        during = status[n_status:]
        assert any(list(s.stale_vehicles) == ['auv1'] for s in during), [list(s.stale_vehicles) for s in during]
        assert all(set(s.stale_vehicles) <= {'auv1'} for s in during)
        stdout, stderr = finish(mission, 180)
    finally:
        if mission.poll() is None:      # a failed assertion above: Ctrl-C it, it stops its nodes
            finish(mission, 1)
        domain.close()
    assert mission.returncode == 0, stdout + stderr
    assert mission_json(out)['exit_reason'] == 'time limit'
    assert mission_json(out)['ros_domain_id'] == ros_domain

    # The recording: readable, a gap in auv1's odometry only, stale during it and not after.
    topics = ['/auv0/odom', '/auv1/odom', '/fleet/status'] + [f'/{v}/hand_accel_cmd' for v in NAMES]
    counts, msgs = read_bag(out / 'bag', topics)
    t0 = [stamp_s(m) for _, m in msgs['/auv0/odom']]
    t1 = sorted(stamp_s(m) for _, m in msgs['/auv1/odom'])
    assert max(t0) == pytest.approx(duration, abs=0.05) and max(t1) == pytest.approx(duration, abs=0.05)
    gaps = np.diff(t1)
    k = int(np.argmax(gaps))
    gap_start, gap_end = t1[k], t1[k + 1]
    # (the live clock lags behind the mission, so it bounds the outage from below)
    assert gaps[k] > 1.0 and gap_start >= t_mute - 0.2 and gap_end >= t_unmute - 0.2, (gap_start, gap_end)
    # auv0's odometry never stopped (a few samples may be lost by the recorder under load)
    during_gap = [t for t in t0 if gap_start < t < gap_end]
    assert len(during_gap) >= 0.8 * (gap_end - gap_start) / 0.1, (len(during_gap), gap_start, gap_end)
    statuses = _by_stamp(msgs['/fleet/status'])
    inside = [(t, s) for t, s in statuses if gap_start + 0.3 + 0.15 < t < gap_end]
    after = [s for t, s in statuses if t > gap_end + 0.15]
    assert inside and all(list(s.stale_vehicles) == ['auv1'] for _, s in inside)
    assert after and all(not s.stale_vehicles for s in after)
    assert all(list(s.vehicle_names) == NAMES for _, s in statuses)
    # During the outage auv1's mu is zero (stale), the others' finite and non-zero.
    stale_stamps = {round(t, 3) for t, _ in inside}
    for v in NAMES:
        values = [cv.accel_to_array(m) for _, m in msgs[f'/{v}/hand_accel_cmd']
                  if round(stamp_s(m), 3) in stale_stamps]
        assert len(values) >= 0.8 * len(stale_stamps), v       # (the recorder may lose a few under load)
        if v == 'auv1':
            assert all(np.array_equal(x, np.zeros(3)) for x in values)
        else:
            assert all(np.all(np.isfinite(x)) for x in values) and all(np.linalg.norm(x) > 0 for x in values)
    sim_log = (out / 'logs' / 'fleet_sim.log').read_text()
    assert "odometry muted for ['auv1']" in sim_log and 'odometry muted for nobody' in sim_log
    assert 'auv1: commands are back' in sim_log


# ---------------------------------------------------------------------------------------------- b
def test_killed_supervisor_sends_controllers_to_failsafe_and_the_sim_keeps_stepping(procs, ros_in_test, tmp_path):
    mu_timeout, failsafe_thrust = 0.5, 2.0
    graph = Graph(procs, ros_in_test, tmp_path, **{'mission.duration_s': 200.0,
                                                   'controller.mu_timeout_s': mu_timeout,
                                                   'controller.failsafe_thrust_n': failsafe_thrust})
    graph.start()
    assert graph.run_for(3.0), graph.dead()
    _kill(graph.supervisor)
    graph.supervisor.popen.wait(10)
    t_kill = graph.clock[-1]
    # The simulator keeps stepping: sim time goes on well past the controllers' mu timeout.
    assert graph.run_for(6.0), (graph.clock[-1:], graph.dead())
    alive = [p for p in graph.processes if p is not graph.supervisor]
    assert all(p.poll() is None for p in alive), graph.dead()
    logs = {v: graph.controllers[v].log_path.read_text() for v in NAMES}   # before the shutdown
    graph.stop_recorder()

    counts, msgs = read_bag(graph.bag, [f'/{v}/{t}' for v in NAMES for t in ('hand_accel_cmd', 'hand_state',
                                                                             'wrench_cmd')] + ['/fleet/status'])
    last_status = max(stamp_s(m) for _, m in msgs['/fleet/status'])
    assert t_kill - 1.0 <= last_status <= t_kill + 3.0          # recorded up to the fault
    for v in NAMES:
        last_mu = max(stamp_s(m) for _, m in msgs[f'/{v}/hand_accel_cmd'])
        assert last_status - 0.05 <= last_mu <= last_status + 0.35   # mu goes out first, then status
        hand = _by_stamp(msgs[f'/{v}/hand_state'])
        t_failsafe = min(t for t, m in hand if m.failsafe and t > last_mu)
        # The controller may have got one more mu than the recorder (the supervisor died sending it).
        assert mu_timeout < t_failsafe - last_mu <= mu_timeout + 0.2 + 1e-6, (v, last_mu, t_failsafe)
        held = [m for t, m in hand if last_mu < t < t_failsafe]
        failsafe = [m for t, m in hand if t >= t_failsafe]
        assert held and not any(m.failsafe for m in held), v          # held mu until the timeout ...
        assert len(failsafe) > 30 and all(m.failsafe for m in failsafe), v   # ... then failsafe, and it stays
        for m in failsafe:
            assert (m.thrust_n, m.pitch_moment_nm, m.yaw_moment_nm) == (failsafe_thrust, 0.0, 0.0)
        wrenches = [m for t, m in _by_stamp(msgs[f'/{v}/wrench_cmd']) if t >= t_failsafe]
        assert len(wrenches) >= 0.8 * len(failsafe)
        for m in wrenches:
            assert (m.wrench.force.x, m.wrench.torque.y, m.wrench.torque.z) == (failsafe_thrust, 0.0, 0.0)
        assert max(stamp_s(m) for _, m in msgs[f'/{v}/wrench_cmd']) >= t_kill + 5.0
        assert 'failsafe output' in logs[v] and 'Traceback' not in logs[v]


# ---------------------------------------------------------------------------------------------- c
def test_restarted_simulator_is_accepted_on_its_new_clock(procs, ros_in_test, tmp_path):
    from fleet_common.qos import STATE_QOS
    from nav_msgs.msg import Odometry
    graph = Graph(procs, ros_in_test, tmp_path, **{'mission.duration_s': 200.0, **QUICK_LOCKSTEP})
    odom = []       # (wall time it was published (DDS source time), stamp)
    graph.node.create_subscription(Odometry, '/auv0/odom', lambda m, info: odom.append(
        (info['source_timestamp'], stamp_s(m))), STATE_QOS)
    graph.start()
    # Far ahead of where the new run is checked, even if this node matches the new simulator's
    # publishers seconds late (each endpoint is matched on its own; on a loaded machine ~3 s).
    assert graph.run_for(60.0), graph.dead()
    old_sim = graph.sim
    _kill(old_sim)
    old_sim.popen.wait(10)
    restart_wall_ns = time.time_ns()       # everything the old simulator sent was published before
    clocks = lambda: list(zip(graph.clock_sent_ns, graph.clock))   # noqa: E731
    new_run = lambda pairs: [t for sent, t in pairs if sent >= restart_wall_ns]   # noqa: E731
    graph.start_sim('fleet_sim_restarted')
    # The new run proceeds: 5 s of the new timeline (its stamps start over below the old ones).
    assert graph.spin_until(lambda: any(t >= 5.0 for t in new_run(odom)) and any(t >= 5.0 for t in new_run(clocks())),
                            90), (graph.clock[-3:], odom[-3:], graph.dead())
    t_old = max(t for sent, t in clocks() if sent < restart_wall_ns)
    new_clock, new_odom = new_run(clocks()), new_run(odom)
    for new in (new_clock, new_odom):
        assert all(t < t_old for t in new) and all(b >= a for a, b in zip(new, new[1:])), (t_old, new[:3], new[-3:])
    assert all(p.poll() is None for p in graph.processes if p is not old_sim), graph.dead()
    graph.stop_recorder()

    # The recording holds the old run up to the fault and the new run's commands: mu, wrenches,
    # hand states and status from the (unrestarted) supervisor and controllers on the new clock.
    topics = [f'/{v}/{t}' for v in NAMES for t in ('hand_accel_cmd', 'wrench_cmd', 'hand_state')]
    counts, msgs = read_bag(graph.bag, topics + ['/fleet/status', '/auv0/odom'])

    def split(topic):
        """Before and after the topic's stamps start over. One node publishes each topic, so the
        bag has its messages in the order they were sent (the recorder may lag behind: its receive
        times do not separate the runs)."""
        stamps = [(stamp_s(m), m) for _, m in msgs[topic]]
        k = next((i for i in range(1, len(stamps)) if stamps[i][0] < stamps[i - 1][0] - 1.0), len(stamps))
        return [t for t, _ in stamps[:k]], sorted(stamps[k:], key=lambda x: x[0])

    assert max(split('/auv0/odom')[0]) >= t_old - 1.0
    for topic in topics + ['/fleet/status']:
        before, after = split(topic)
        assert before and max(before) >= t_old - 1.0, topic            # the old run, up to the fault
        assert after and after[-1][0] >= 2.0, (topic, [t for t, _ in after[-3:]])   # the new run
        assert all(t < t_old for t, _ in after), topic                 # nothing stamped on the old clock
    for v in NAMES:
        _, after = split(f'/{v}/hand_state')
        assert not after[-1][1].failsafe
        for t, m in after:
            assert np.all(np.isfinite([m.thrust_n, m.pitch_moment_nm, m.yaw_moment_nm, m.position_ned.x]))
        assert 'starting over on the new clock' in graph.controllers[v].log_path.read_text()
    _, status_after = split('/fleet/status')
    assert not status_after[-1][1].stale_vehicles
    assert 'restarting the supervisor state on the new clock' in graph.supervisor.log_path.read_text()


# ---------------------------------------------------------------------------------------------- d
def test_killed_controller_is_reported_by_the_simulator_which_keeps_going(procs, ros_in_test, tmp_path):
    graph = Graph(procs, ros_in_test, tmp_path, **{'mission.duration_s': 200.0, **QUICK_LOCKSTEP})
    graph.start()
    assert graph.run_for(3.0), graph.dead()
    victim = graph.controllers['auv1']
    _kill(victim)
    victim.popen.wait(10)
    t_kill = graph.clock[-1]
    assert graph.run_for(6.0), (graph.clock[-1:], graph.dead())
    assert all(p.poll() is None for p in graph.processes if p is not victim), graph.dead()
    sim_log = graph.sim.log_path.read_text()
    assert any('no command stamped' in line and 'auv1' in line for line in sim_log.splitlines()), sim_log[-2000:]
    graph.stop_recorder()

    counts, msgs = read_bag(graph.bag, ['/auv0/wrench_cmd', '/auv1/wrench_cmd', '/auv2/wrench_cmd',
                                        '/auv1/odom', '/fleet/status', '/diagnostics'])
    last_auv1 = max(stamp_s(m) for _, m in msgs['/auv1/wrench_cmd'])
    assert t_kill - 1.0 <= last_auv1 <= t_kill + 3.0                          # recorded up to the fault
    for v in ('auv0', 'auv2'):
        assert max(stamp_s(m) for _, m in msgs[f'/{v}/wrench_cmd']) >= t_kill + 5.0
    assert max(stamp_s(m) for _, m in msgs['/auv1/odom']) >= t_kill + 5.0       # still simulated
    after = [s for _, s in msgs['/fleet/status'] if stamp_s(s) > t_kill]
    assert after and not any(s.stale_vehicles for s in after)                   # its odometry still flows
    late = [int(dict((kv.key, kv.value) for kv in st.values)['late commands'])
            for _, d in msgs['/diagnostics'] for st in d.status if st.name == 'fleet_sim: auv1 actuators']
    assert late and max(late) >= 1


def test_killed_controller_fails_the_orchestrated_mission_clearly(ros_domain, ros_in_test, tmp_path):
    from rosgraph_msgs.msg import Clock
    scenario = scenario_file(tmp_path, **{'mission.duration_s': 200.0})
    out = tmp_path / 'run'
    domain = MissionDomain(ros_domain, tmp_path / 'locks')
    node, executor = make_node(ros_in_test, 'clock_watch')
    clock = []
    node.create_subscription(Clock, '/clock', lambda m: clock.append(m.clock.sec + m.clock.nanosec * 1e-9), 50)
    mission = fleet_mission_popen(scenario, out, env=domain.env)
    try:
        assert spin_until(executor, lambda: clock and clock[-1] >= 4.0, 90, watch=[mission]), mission.poll()
        pid = child_pid_with_arg(mission.pid, '__ns:=/auv1')
        assert pid is not None, 'controller process of auv1 not found'
        t_kill = clock[-1]
        _kill(pid)
        stdout, stderr = finish(mission, 120)
    finally:
        if mission.poll() is None:      # a failed assertion above: Ctrl-C it, it stops its nodes
            finish(mission, 1)
        domain.close()
    assert mission.returncode == 1, stdout + stderr
    assert 'hand_position_controller_auv1' in stderr and 'SIGKILL' in stderr, stderr
    info = mission_json(out)
    assert 'hand_position_controller_auv1' in info['exit_reason']
    assert info['node_exit_codes']['hand_position_controller_auv1'] == -signal.SIGKILL
    counts, msgs = read_bag(out / 'bag', ['/auv0/odom', '/auv1/wrench_cmd'])
    assert max(stamp_s(m) for _, m in msgs['/auv0/odom']) >= t_kill - 0.5      # recorded up to the fault
    assert max(stamp_s(m) for _, m in msgs['/auv1/wrench_cmd']) >= t_kill - 0.5
    metrics = json.loads((out / 'metrics.json').read_text())
    assert t_kill - 0.5 <= metrics['sim_time_s'] < 200.0


# ---------------------------------------------------------------------------------------------- late observer
def test_an_observer_joining_after_the_end_still_learns_the_end_time(procs, ros_domain, ros_in_test, tmp_path):
    """`fleet_mission run` ends a mission when its monitor sees /clock reach the duration. On a
    loaded machine DDS discovery of the just started simulator can take ~3 s of wall time, while
    a short lockstep mission can finish sooner; the simulator then holds and publishes nothing
    more, and the orchestrator waited for its wall timeout (10 x duration + 120 s), then failed a
    completed mission (seen with two simultaneous 20 s missions). The last /clock must reach an
    observer that joins late (the simulator's /clock is transient local, and so is the monitor's
    subscription)."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from fleet_mission.mission import Monitor
    from faults_helpers import sim_params
    names = ['auv0', 'auv1']
    node, executor = make_node(ros_in_test, 'responder')
    pubs = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in names}
    for v in names:
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: pubs[v].publish(
            cv.arrays_to_wrench(v, cv.stamp_to_ns(m.header.stamp), [5.0, 0.0, 0.0])), STATE_QOS)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, end_time_s=2.0))])
    assert spin_until(executor, lambda: 'end time 2 s reached' in sim.log_path.read_text(), 60, watch=[sim]), \
        sim.log_tail()
    monitor = Monitor(procs.env)           # joins the graph only now
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and (monitor.sim_time_s or 0.0) < 2.0:
            monitor.spin(0.05)
        assert monitor.sim_time_s == pytest.approx(2.0), 'a late monitor never learns that the simulation ended'
    finally:
        monitor.close()
    assert sim.poll() is None
