"""The bench's messaging floor (fleet_bench.bench_tools.lockstep_floor) carries what it says a
lockstep step carries: per step, every stream once per vehicle, the markers every other step."""
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros


def test_the_floor_publishes_and_takes_one_step_s_messages_per_step(tmp_path, ros_env):
    vehicles, steps = 2, 40
    out = tmp_path / 'floor.json'
    result = subprocess.run([sys.executable, '-m', 'fleet_bench.bench_tools.lockstep_floor', '--vehicles',
                             str(vehicles), '--steps', str(steps), '--warmup', '10', '--out', str(out)],
                            env=ros_env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    floor = json.loads(out.read_text())
    # clock, tf, 3 states per vehicle; mu per vehicle, status, markers at 5 Hz; wrench and hand state per
    # vehicle; the recorder's progress
    published = 2 + 3 * vehicles + vehicles + 1 + 0.5 + 2 * vehicles + 1
    # supervisor: odom, water; controller: odom, water, mu; simulator: wrench, progress; the recorder:
    # the 6 streams of each vehicle, clock, tf, status, markers
    taken = 2 * vehicles + 3 * vehicles + vehicles + 1 + 6 * vehicles + 3 + 0.5
    assert floor['published_per_step'] == pytest.approx(published, abs=2 / steps)
    assert floor['taken_per_step'] == pytest.approx(taken, abs=2 / steps)
    assert floor['steps'] == steps and floor['rtf'] > 0 and floor['cpu_ms_per_step'] > 0
