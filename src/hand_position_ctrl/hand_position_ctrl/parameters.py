"""The hand-position controller's ROS parameters: every one it declares, with its default, unit and range.

The timeouts and the failsafe thrust may change while it runs; the rest is read at start-up.
"""
from __future__ import annotations

from typing import List

from auv_model.lauv import ACTUATIONS
from fleet_common.fleet_parameters import HAND_LENGTH, TIME_MODES
from fleet_common.parameter_spec import ParameterSpec
from fleet_common.sources import DEFAULT_CHECK_PERIOD_S, SIMULATOR_NODE, SUPERVISOR_NODE


def _start_up(name, default, description, low=None, high=None, **fields) -> ParameterSpec:
    return ParameterSpec(name, default, description, low, high, read_only=True, **fields)


CONTROLLER_PARAMETERS: List[ParameterSpec] = [
    _start_up('vehicle_model_file', '', 'LAUV parameter YAML the controller assumes; required'),
    HAND_LENGTH._replace(read_only=True),
    _start_up('actuation', 'moments', "'moments' (B = [e1 e5 e6]) or 'fins' (side forces in B)", choices=ACTUATIONS),
    _start_up('time_mode', 'lockstep', "'lockstep': answer each state with the command for its stamp; "
              "'realtime': answer at once with the latest mu", choices=TIME_MODES),
    ParameterSpec('mu_timeout_s', 1.0, 'mu older than this (by stamps) -> failsafe', 0.01, 60.0, unit='s'),
    ParameterSpec('mu_wait_s', 3.0, 'lockstep: wall time to wait for mu of the current stamp (once per outage: '
                  'after a wait the next states are answered at once until a mu comes)', 0.001, 10.0,
                  unit='s'),
    ParameterSpec('state_timeout_s', 1.0, 'realtime: no state for this long (wall) -> failsafe', 0.01, 60.0,
                  unit='s'),
    ParameterSpec('failsafe_thrust_n', 0.0, "thrust commanded in failsafe; at most the model's thrust_max_n",
                  0.0, 100.0, unit='N'),
    _start_up('end_time_s', 0.0, "the mission's last step: with exit_at_end, exit once it is answered; 0 = no end",
              0.0, 1e9, unit='s'),
    _start_up('exit_at_end', True, 'exit cleanly after answering the end_time_s state (nodes started by hand); '
              'fleet_mission sets it false and stops the nodes itself'),
    _start_up('expected_publishers.state', [SIMULATOR_NODE],
              'nodes that may publish odom and water_velocity ({vehicle} = this vehicle)'),
    _start_up('expected_publishers.hand_accel_cmd', [SUPERVISOR_NODE],
              'nodes that may publish hand_accel_cmd ({vehicle} = this vehicle)'),
    _start_up('strict_sources', False, 'another publisher on an input sends the controller to the failsafe output '
              'until it is restarted'),
    _start_up('source_check_period_s', DEFAULT_CHECK_PERIOD_S,
              'wall time between checks of who publishes on the inputs', 0.05, 60.0, unit='s'),
    _start_up('observer.enabled', False, 'disturbance observer on the hand acceleration'),
    _start_up('observer.time_constant_s', 1.0, 'observer low-pass time constant', 0.05, 100.0, unit='s'),
    _start_up('observer.max_accel_mps2', 0.2, 'observer estimate bound', 0.0, 10.0, unit='m/s^2'),
]
