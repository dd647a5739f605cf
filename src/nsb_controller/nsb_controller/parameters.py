"""The supervisor's ROS parameters: names, defaults, meaning, and the mapping to MissionConfig.

ROS-free: the node declares every entry of ``SUPERVISOR_PARAMETERS`` (with its
description and range) and hands the values, a flat ``{name: value}`` dict, to
``mission_config_from_parameters``. Invalid values raise ValueError naming the parameter.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, List, Mapping, Tuple

import numpy as np

from fleet_common.fleet_parameters import HAND_LENGTH, TIME_MODES
from fleet_common.parameter_spec import ParameterSpec, check
from fleet_common.sources import DEFAULT_CHECK_PERIOD_S, SIMULATOR_NODE

from .nsb import PATH_VELOCITIES, MissionConfig, NsbGains
from .obstacle_avoidance import CONE_PROFILES
from .paths import _PATH_TYPES, parameter_meaning


_G = NsbGains()
_M = {f.name: f.default for f in dataclasses.fields(MissionConfig)}   # the core's defaults, written once there


def _start_up(name, default, description, low=None, high=None, **fields) -> ParameterSpec:
    """A parameter read at start-up only (refused while the node runs)."""
    return ParameterSpec(name, default, description, low, high, read_only=True, **fields)


def _gain(name: str, meaning: str) -> ParameterSpec:
    return ParameterSpec(f'gains.{name}', getattr(_G, name), meaning, 1e-9, 1e3)


SUPERVISOR_PARAMETERS: List[ParameterSpec] = [
    _start_up('vehicles', ['auv0', 'auv1', 'auv2'], 'vehicle names, in formation slot order'),
    HAND_LENGTH,          # shared with the controller (fleet_common.fleet_parameters)
    ParameterSpec('rate_hz', 10.0, 'supervisor update rate (by state stamps)', 0.1, 200.0, unit='Hz'),
    ParameterSpec('state_timeout_s', 1.0, 'a vehicle whose odometry is older than this is stale', 0.01, 60.0,
                  unit='s'),
    ParameterSpec('lockstep_wait_s', 2.0, 'wall time to wait for missing odometry of a step (once per outage: a '
                  'vehicle waited for in vain is not waited for again until its odometry comes)', 0.001, 10.0,
                  unit='s'),
    _start_up('time_mode', 'lockstep', "'lockstep': update as soon as a step's odometry is in (every step waits "
              "for it); 'realtime': realtime_update_delay_s later", choices=TIME_MODES),
    ParameterSpec('realtime_update_delay_s', 0.01, "realtime: wall time from a step's last odometry to the update. "
                  'The controllers answer each state with the latest mu, so on a shared machine (one container, '
                  'few cores) they answer first; mu is still in long before the next state. 0 = at once',
                  0.0, 0.05, unit='s'),
    ParameterSpec('markers_rate_hz', 5.0, 'rate of /fleet/markers', 0.0, 100.0, unit='Hz'),
    ParameterSpec('end_time_s', 0.0, 'the mission\'s last step: with exit_at_end, exit once its update is '
                  'published; 0 = no end', 0.0, 1e9, unit='s'),
    ParameterSpec('exit_at_end', True, 'exit cleanly after the end_time_s update (nodes started by hand); '
                  'fleet_mission sets it false and stops the nodes itself'),
    _start_up('expected_publishers.state', [SIMULATOR_NODE],
              'nodes that may publish /<v>/odom, /<v>/water_velocity and /obstacles ({vehicle} = the vehicle)'),
    _start_up('source_check_period_s', DEFAULT_CHECK_PERIOD_S,
              'wall time between checks of who publishes on the inputs', 0.05, 60.0, unit='s'),
    ParameterSpec('formation.offsets_path', [0.0, 10.0, 5.0, 0.0, -10.0, 5.0, 0.0, 0.0, -10.0],
                  'slot offsets p_f,i in the formation frame, 3 per vehicle; must sum to zero (24)-(25)', unit='m'),
    ParameterSpec('d_colav_m', _M['d_colav'], 'inter-vehicle collision avoidance distance d_COLAV (20)-(21)',
                  0.1, 1e4, unit='m'),
    ParameterSpec('u_los_mps', _M['u_los'], 'path-following speed U_LOS (32)', 0.01, 10.0, unit='m/s'),
    ParameterSpec('lookahead_m', _M['delta_0'], 'LOS look-ahead Delta_0 (34)', 0.1, 1e4, unit='m'),
    ParameterSpec('k_xi', _M['k_xi'], 'path-parameter update gain k_xi (39)', 0.0, 100.0),
    ParameterSpec('max_vertical_speed_mps', 0.0, 'limit on the vertical LOS speed, 0 = no limit (keeps pitch '
                  'flyable)', 0.0, 10.0, unit='m/s'),
    _start_up('path_velocity', _M['path_velocity'],
              "barycenter velocity the path task (31) damps: 'ground' (needs ground velocity, e.g. DVL bottom "
              "lock) or 'relative' (the paper's: through the water, /<v>/water_velocity; p_v absorbs the current)",
              choices=PATH_VELOCITIES),
    ParameterSpec('xi0', math.nan, 'initial path parameter; NaN = closest path point to the barycenter'),
    _gain('lambda_p1', 'COLAV stiffness Lambda_p1 (23)'),
    _gain('lambda_d1', 'COLAV damping Lambda_d1 (23)'),
    _gain('lambda_p2', 'formation stiffness Lambda_p2 (28)'),
    _gain('lambda_d2', 'formation damping Lambda_d2 (28)'),
    _gain('v2_max', 'formation acceleration saturation v_2max (28)'),
    _gain('lambda_p3', 'path velocity gain Lambda_p3 (31)'),
    _gain('lambda_i3', 'path integral gain Lambda_i3 (31)'),
    ParameterSpec('obstacle_avoidance.alpha_min_deg', math.degrees(_M['alpha_min_rad']),
                  'activation cone angle alpha_min (41)', 0.01, 89.9, unit='deg'),
    ParameterSpec('obstacle_avoidance.cone_profile', _M['cone_profile'],
                  "cone angle law: 'c1' (smooth, default) or 'paper' (asin, eq. (41))", choices=CONE_PROFILES),
    ParameterSpec('obstacle_avoidance.blend_m', _M['cone_blend_m'], 'c1 profile: blend width outside r_o + r_f',
                  1e-3, 1e3, unit='m'),
    ParameterSpec('obstacle_avoidance.recovery_slope_rad_per_m', _M['cone_recovery_slope'],
                  'c1 profile: extra cone angle per metre inside r_o + r_f', 0.0, 10.0, unit='rad/m'),
    ParameterSpec('obstacle_avoidance.exit_margin_deg', math.degrees(_M['oa_exit_margin_rad']),
                  'hysteresis on leaving the collision cone', 0.0, 45.0, unit='deg'),
    ParameterSpec('obstacle_avoidance.alpha_margin_deg', math.degrees(_M['oa_alpha_margin_rad']),
                  'hysteresis on alpha_min', 0.0, 45.0, unit='deg'),
    _start_up('path.type', 'spiral', 'path shape', choices=tuple(sorted(_PATH_TYPES))),
]


#: nsb_supervisor's loop over the per-step odometry (rates, waits, input checks, markers): the topside
#: supervisor plans on the link's requests instead and does not have these.
SUPERVISOR_LOOP_PARAMETERS = ('rate_hz', 'state_timeout_s', 'lockstep_wait_s', 'time_mode',
                              'realtime_update_delay_s', 'markers_rate_hz', 'expected_publishers.state',
                              'source_check_period_s')

#: The topside supervisor (nsb_topside_supervisor, over the acoustic link): the supervisor's mission, gains
#: and end, and how it plans (nsb_controller.predictive).
TOPSIDE_PARAMETERS: List[ParameterSpec] = [spec for spec in SUPERVISOR_PARAMETERS
                                           if spec.name not in SUPERVISOR_LOOP_PARAMETERS] + [
    _start_up('planner', 'predictive', "'predictive' (reports rolled forward, the NSB run ahead into plans of mu) "
              "or 'naive' (the last reports as they are, one update per TDMA cycle, its mu held)",
              choices=('predictive', 'naive')),
    _start_up('plan_horizon_s', 8.0, 'length of each plan (at the state rate): it should outlast a lost plan, '
              'at least two TDMA cycles', 0.1, 600.0, unit='s'),
    _start_up('stale_after_s', 20.0, 'a vehicle whose last report is older than this is stale (left out of '
              'formation and path, still avoided at its predicted position)', 0.1, 1e4, unit='s'),
    _start_up('state_rate_hz', 10.0, "the simulator's state rate: plans give one mu per state step", 0.5, 200.0,
              unit='Hz'),
]


def path_parameter_specs(path_type: str) -> List[ParameterSpec]:
    """``path.<field>`` parameters of one path type, from the path class's fields and defaults."""
    if path_type not in _PATH_TYPES:
        raise ValueError(f'parameter path.type: {path_type!r} is not one of {sorted(_PATH_TYPES)}')
    specs = []
    for field in dataclasses.fields(_PATH_TYPES[path_type]):
        default = field.default
        if default is None:
            default = math.nan          # optional value: NaN = unset
        elif isinstance(default, tuple):
            default = [float(v) for v in default]
        elif isinstance(default, bool):
            pass
        elif isinstance(default, int):
            default = int(default)
        else:
            default = float(default)
        specs.append(ParameterSpec(f'path.{field.name}', default,
                                   f'{path_type} path: {parameter_meaning(field)}'))
    return specs


def validate_parameter(spec: ParameterSpec, value: Any) -> None:
    """Type, range and choices (fleet_common.parameter_spec.check): ValueError naming the parameter."""
    check(spec, value)


def mission_config_from_parameters(values: Mapping[str, Any]) -> Tuple[List[str], MissionConfig]:
    """Flat parameter values -> (vehicle names, MissionConfig). Raises ValueError naming the parameter."""
    for spec in SUPERVISOR_PARAMETERS:
        if spec.name in values:
            validate_parameter(spec, values[spec.name])
    vehicles = [str(v) for v in values['vehicles']]
    n = len(vehicles)
    if n == 0 or len(set(vehicles)) != n or not all(vehicles):
        raise ValueError(f'parameter vehicles: need unique, non-empty names (got {vehicles})')
    offsets = np.asarray(values['formation.offsets_path'], dtype=float)
    if offsets.size != 3 * n:
        raise ValueError(f'parameter formation.offsets_path: need 3 values per vehicle ({3 * n} for {n}), '
                         f'got {offsets.size}')
    path_type = values['path.type']
    path: Dict[str, Any] = {'type': path_type}
    for spec in path_parameter_specs(path_type):
        value = values.get(spec.name, spec.default)
        key = spec.name[len('path.'):]
        if isinstance(value, float) and math.isnan(value):
            continue                     # unset optional
        path[key] = tuple(value) if isinstance(value, (list, tuple)) else value
    gains = {name[len('gains.'):]: values[name] for name in values if name.startswith('gains.')}
    oa = 'obstacle_avoidance.'
    xi0 = values.get('xi0', math.nan)
    vertical = values.get('max_vertical_speed_mps', 0.0)
    try:
        config = MissionConfig(
            formation_offsets_path=offsets.reshape(n, 3), path=path, gains=gains,
            d_colav=values['d_colav_m'], u_los=values['u_los_mps'], delta_0=values['lookahead_m'],
            k_xi=values['k_xi'], alpha_min_rad=math.radians(values[oa + 'alpha_min_deg']),
            cone_profile=values[oa + 'cone_profile'], cone_blend_m=values[oa + 'blend_m'],
            cone_recovery_slope=values[oa + 'recovery_slope_rad_per_m'],
            oa_exit_margin_rad=math.radians(values[oa + 'exit_margin_deg']),
            oa_alpha_margin_rad=math.radians(values[oa + 'alpha_margin_deg']),
            max_vertical_speed_mps=vertical if vertical > 0 else None,
            path_velocity=values.get('path_velocity', 'ground'),
            xi0=None if math.isnan(xi0) else xi0)
    except ValueError as err:
        text = str(err)
        # MissionConfig names its own fields; say which ROS parameter that is.
        for field, parameter in (('formation_offsets_path', 'formation.offsets_path'),
                                 ('d_colav', 'd_colav_m'), ('u_los', 'u_los_mps'),
                                 ('delta_0', 'lookahead_m')):
            text = text.replace(field, parameter)
        if not text.startswith('parameter '):
            text = f'parameter {text}'
        raise ValueError(text) from None
    return vehicles, config
