"""The simulator's two clocks, as its own process: in lockstep a controller that stops answering
costs one timeout per outage (not one per step) and is waited for again once it answers; in
real time the published stamps keep pace with the wall clock."""
import time

import numpy as np
import pytest

from faults_helpers import Diagnostics, sim_params, warning_lines
from harness import OdomLog, make_node, spin_until

pytestmark = pytest.mark.ros

NAMES = ['auv0', 'auv1']
DT_NS = 100_000_000


def test_a_silent_controller_costs_one_timeout_per_outage(procs, ros_in_test, tmp_path):
    """auv1 does not answer the states of steps 10-24 and 40-54. Each outage gives one timeout
    warning and one late command: after the first timeout the simulator stops waiting for auv1,
    and once auv1 answers again it waits for it again (hence the second timeout)."""
    from fleet_common import conversions as cv
    from fleet_common.qos import COMMAND_QOS, STATE_QOS
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    outages = [range(10, 25), range(40, 55)]
    node, executor = make_node(ros_in_test, 'intermittent')
    diagnostics = Diagnostics(node)
    log = OdomLog()
    pubs = {v: node.create_publisher(WrenchStamped, f'/{v}/wrench_cmd', COMMAND_QOS) for v in NAMES}

    def on_odom(v, msg):
        log.add(v, msg)
        t_ns = cv.stamp_to_ns(msg.header.stamp)
        if v == 'auv1' and any(t_ns // DT_NS in outage for outage in outages):
            return
        pubs[v].publish(cv.arrays_to_wrench(v, t_ns, [5.0, 0.0, 0.0]))

    for v in NAMES:
        node.create_subscription(Odometry, f'/{v}/odom', lambda m, v=v: on_odom(v, m), STATE_QOS)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim',
                           ['--params-file', str(sim_params(tmp_path, lockstep_timeout_s=0.3))])
    assert spin_until(executor, lambda: min(log.count(v) for v in NAMES) >= 71, 90, watch=[sim]), sim.log_tail()
    status = 'fleet_sim: auv1 actuators'
    # The diagnostics of 7.0 s (published with state 70) come after both outages.
    assert spin_until(executor, lambda: diagnostics.value('fleet_sim: inputs', 'sim time [s]') == '7.00', 30,
                      watch=[sim]), diagnostics.latest
    assert diagnostics.value(status, 'late commands') == '2', diagnostics.latest.get(status)
    assert diagnostics.value('fleet_sim: auv0 actuators', 'late commands') == '0'
    timeouts = warning_lines(sim.log_path, 'no command stamped')
    assert len(timeouts) == 2 and all('from auv1 within 0.3 s' in line for line in timeouts), timeouts
    stamps = [line.split('no command stamped ')[1].split(' s')[0] for line in timeouts]
    assert stamps == ['1.00', '4.00'], stamps            # the first silent step of each outage
    assert sim.log_path.read_text().count('auv1: commands are back') == 2
    steps = sorted(log.by_vehicle['auv1'])[:71]
    assert steps == [k * DT_NS for k in range(71)]       # and no step was skipped or repeated


def test_realtime_stamps_keep_pace_with_the_wall_clock(procs, ros_in_test, tmp_path):
    """In real time sim time advances with the wall clock: over a few seconds the published
    stamps and this process's monotonic clock advance alike (a generous tolerance: this checks
    the pacing, it is not a performance figure)."""
    from fleet_common import conversions as cv
    from fleet_common.qos import STATE_QOS
    from nav_msgs.msg import Odometry
    node, executor = make_node(ros_in_test, 'wall_watch')
    seen = []               # (monotonic receipt time [s], stamp [s])
    node.create_subscription(Odometry, '/auv0/odom', lambda m: seen.append(
        (time.monotonic(), cv.stamp_to_ns(m.header.stamp) * 1e-9)), STATE_QOS)
    # No controller answers here: start the clock at once instead of after the 30 s start-up timeout.
    params = sim_params(tmp_path, time_mode='realtime', startup_timeout_s=1.0)
    sim = procs.start_node('sim', 'auv_fleet_sim', 'fleet_sim', ['--params-file', str(params)])
    assert spin_until(executor, lambda: seen, 60, watch=[sim]), sim.log_tail()
    assert spin_until(executor, lambda: seen[-1][0] - seen[0][0] >= 5.0, 60, watch=[sim]), sim.log_tail()
    wall, stamp = np.array(seen).T
    rate = np.polyfit(wall - wall[0], stamp - stamp[0], 1)[0]           # sim seconds per wall second
    assert 0.8 < rate < 1.25, rate
    lag_s = (wall - wall[0]) - (stamp - stamp[0])
    assert np.median(np.abs(lag_s)) < 0.5, np.percentile(lag_s, [0, 50, 100])
    assert np.all(np.diff(stamp) > 0)
