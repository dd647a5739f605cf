"""The simulator's ROS parameters (fleet_sim): every one it declares, with its default, unit and range.

Only ``lockstep_timeout_s`` and ``faults.mute_odometry`` may change while it runs; the world is built
from the rest at start-up.
"""
from __future__ import annotations

from typing import List

from auv_model.lauv import ACTUATIONS
from fleet_common.fleet_parameters import PUBLISHER_DEPTH, TIME_MODES
from fleet_common.parameter_spec import ParameterSpec
from fleet_common.sources import CONTROLLER_NODE, DEFAULT_CHECK_PERIOD_S

from .navigation import NAVIGATION_FIELDS, NAVIGATION_MODES

_POSITIVE = (1e-6, 1e6)
_READERS = (0, 1000)


def _start_up(name, default, description, low=None, high=None, **fields) -> ParameterSpec:
    return ParameterSpec(name, default, description, low, high, read_only=True, **fields)


SIMULATOR_PARAMETERS: List[ParameterSpec] = [
    _start_up('vehicles', ['auv0', 'auv1', 'auv2'], 'vehicle names (topic namespaces)'),
    _start_up('vehicle_model_file', '', 'LAUV parameter YAML for the plant (config/vehicles/*.yaml); required'),
    _start_up('actuation', 'moments', 'plant actuators', choices=ACTUATIONS),
    _start_up('physics_rate_hz', 100.0, 'RK4 integration rate', 10.0, 2000.0, unit='Hz'),
    _start_up('state_rate_hz', 10.0, 'odometry/water velocity publish rate = lockstep step; a whole number of '
              'physics steps', 0.5, 200.0, unit='Hz'),
    _start_up('time_mode', 'lockstep', "'lockstep': each step waits for every vehicle's command; "
              "'realtime': paced by the wall clock", choices=TIME_MODES),
    ParameterSpec('lockstep_timeout_s', 5.0, 'wall time to wait for a missing command (once per outage: a '
                  'controller waited for in vain is not waited for again until it answers)', 0.05, 60.0, unit='s'),
    _start_up('startup_delay_s', 0.5, 'lockstep: wall time between checks of the links before the first state',
              *_POSITIVE, unit='s'),
    _start_up('startup_timeout_s', 30.0, 'start the clock anyway after this wall time without every link matched',
              *_POSITIVE, unit='s'),
    _start_up('startup_state_readers', 2, 'matched readers each odom topic needs before the first state '
              '(controller + supervisor = 2; a recorder announces itself, see wait_for_recorder)', *_READERS),
    _start_up('startup_water_readers', 1, 'matched readers each water_velocity topic needs before the first '
              'state (the controller = 1)', *_READERS),
    _start_up('startup_truth_readers', 0, 'matched readers each ground_truth/odom topic needs before the first '
              'state besides a recorder (the acoustic link = 1: the range sound travels)', *_READERS),
    _start_up('wait_for_recorder', False, 'wait for the recorder: its latched /fleet_recorder/ready (sent once it '
              'is matched to every topic it records) before the first step and, in lockstep, its '
              '/fleet_recorder/progress before each step (recorder_max_lag_steps)'),
    _start_up('recorder_records_tf', True, 'with wait_for_recorder: the recorder reads /tf too, so the first step '
              "also waits for its /tf reader (false for a record profile without /tf: 'states', 'minimal')"),
    _start_up('recorder_max_lag_steps', 10, "lockstep with wait_for_recorder: hold the next step while the "
              "recorder's /fleet_recorder/progress is more than this many steps behind (well below the "
              f"publishers' history of {PUBLISHER_DEPTH}, so a recorder short of CPU loses nothing; at least the "
              'supervisor period in steps)', 1, PUBLISHER_DEPTH // 2),
    _start_up('exit_at_end', True, 'exit cleanly once the end_time_s step is complete (nodes started by hand); '
              'fleet_mission sets it false and stops the nodes itself'),
    _start_up('seed', 0, "seed of the simulator's random generator (numpy default_rng): every random draw of the "
              'simulation comes from it, so a seed gives one mission', 0, 2**31 - 1),
    _start_up('end_time_s', 0.0, 'stop stepping at this sim time; 0 = never', 0.0, 1e9, unit='s'),
    _start_up('current_ned', [0.0, 0.0, 0.0], 'constant irrotational ocean current in world_ned', unit='m/s'),
    _start_up('initial.position_ned', [0.0, 0.0, 0.0, 0.0, -15.0, 0.0, 0.0, 15.0, 0.0],
              'body-origin positions in world_ned, 3 per vehicle', unit='m'),
    _start_up('initial.euler_rad', [0.0] * 9, 'roll, pitch, yaw per vehicle', unit='rad'),
    _start_up('initial.surge_mps', [1.0, 1.0, 1.0], 'surge speed relative to water per vehicle', unit='m/s'),
    _start_up('obstacles.ids', None, 'obstacle track ids (unset: no obstacles)', value_type='str[]'),
    _start_up('obstacles.position_ned', None, 'position at t=0, 3 per obstacle', unit='m', value_type='float[]'),
    _start_up('obstacles.velocity_ned', None, 'velocity, 3 per obstacle (unset: at rest)', unit='m/s',
              value_type='float[]'),
    _start_up('obstacles.radius_m', None, 'cylinder radius per obstacle', unit='m', value_type='float[]'),
    _start_up('obstacles.avoidance_radius_m', None, 'avoidance radius r_o per obstacle', unit='m',
              value_type='float[]'),
    _start_up('obstacle_period_s', 1.0, 'obstacle track publish period in sim time', 0.01, 100.0, unit='s'),
    _start_up('expected_publishers.wrench_cmd', [CONTROLLER_NODE],
              'nodes that may publish <v>/wrench_cmd ({vehicle} = the vehicle)'),
    _start_up('source_check_period_s', DEFAULT_CHECK_PERIOD_S,
              'wall time between checks of who publishes on the inputs', *_POSITIVE, unit='s'),
    _start_up('navigation.mode', 'ideal', "what <v>/odom carries: 'ideal' (the ground truth) or "
              "'dead_reckoning' (each vehicle's DVL/INS estimate, auv_fleet_sim.navigation; "
              '<v>/ground_truth/odom always carries the truth)', choices=NAVIGATION_MODES),
    *[_start_up(f'navigation.{name}', default, f'dead_reckoning: {meaning}', low, high, unit=unit)
      for name, (default, low, high, unit, meaning) in NAVIGATION_FIELDS.items()],
    ParameterSpec('faults.mute_odometry', None, 'fault injection (tests, drills): vehicles whose odom and '
                  'water_velocity are not published; settable at run time', value_type='str[]'),
]
