"""Scenario files: the schema (type, range and meaning of every field), validation, and
the ROS parameter files each node gets. ROS-free.

A scenario is validated completely before any process starts. Every problem found is listed
in ``ScenarioError.errors`` (its message, ``str(err)``, is the first one); each names the field
(``vehicles.count``, ``environment.obstacles[0].radius_m``, ...) and what is allowed.
``fleet_mission`` exits with code 2 on it.
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import re
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np
import yaml

from auv_fleet_sim.navigation import NAVIGATION_FIELDS
from auv_fleet_sim.parameters import SIMULATOR_PARAMETERS
from fleet_common import sources as src
from fleet_common.parameter_spec import ParameterSpec, type_of
from fleet_comms import frames as comms_frames
from fleet_comms.parameters import LINK_PARAMETERS
from fleet_scenario import formation
from hand_position_ctrl.parameters import CONTROLLER_PARAMETERS
from nsb_controller.parameters import SUPERVISOR_LOOP_PARAMETERS, SUPERVISOR_PARAMETERS, TOPSIDE_PARAMETERS

REQUIRED = object()
#: A field left out is computed from other fields when the scenario is validated (its meaning says how).
COMPUTED = object()
#: The largest fleet a scenario may have (and the most controllers one process may host).
MAX_VEHICLES = 500
_NAME_RE = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')


class ScenarioError(ValueError):
    """An invalid scenario. ``errors``: every problem found, each 'field: what is wrong';
    the message (``str(err)``) is the first of them."""

    def __init__(self, errors):
        self.errors = [errors] if isinstance(errors, str) else list(errors)
        super().__init__(self.errors[0])


class _Problems:
    """The problems found so far, in the order found (each 'field: text')."""

    def __init__(self):
        self.errors: List[str] = []

    @contextlib.contextmanager
    def collect(self):
        """Record a ScenarioError raised in the block instead of propagating it."""
        try:
            yield
        except ScenarioError as err:
            self.errors.extend(err.errors)

    def ok(self, *fields: str) -> bool:
        """No problem found in these fields (nor in a section holding them, nor inside them)."""
        def related(a, b):
            return a == b or b.startswith((a + '.', a + '[')) or a.startswith((b + '.', b + '['))
        wheres = [e.partition(': ')[0] for e in self.errors]
        return not any(related(w, f) for w in wheres for f in fields)

    def raise_if_any(self):
        if self.errors:
            raise ScenarioError(self.errors)


@dataclasses.dataclass(frozen=True)
class Field:
    kind: str                      # float, int, bool, str, choice, vec3, vec3_list, str_list, obstacles, path,
    #                                pattern
    default: Any
    meaning: str
    low: Optional[float] = None    # numeric range, inclusive
    high: Optional[float] = None
    choices: Tuple[str, ...] = ()
    nullable: bool = False


#: mission.process_layout and mission.record_profile (fleet_mission run --layout / --record-profile).
PROCESS_LAYOUTS = ('per_node', 'grouped', 'single')
RECORD_PROFILES = ('all', 'states', 'minimal')
#: comms.mode: 'ideal' (every node sees the states and commands at once) or over the acoustic link.
COMMS_MODES = ('ideal', 'acoustic')
#: The node that sends the vehicles their mu over the acoustic link.
LINK_NODE = 'acoustic_link'


def F(low, high, default, meaning, nullable=False):
    return Field('float', default, meaning, low, high, nullable=nullable)


_NODE_SPECS = {'supervisor': SUPERVISOR_PARAMETERS, 'controller': CONTROLLER_PARAMETERS,
               'simulator': SIMULATOR_PARAMETERS, 'topside': TOPSIDE_PARAMETERS, 'link': LINK_PARAMETERS}


def node_spec(node: str, name: str) -> ParameterSpec:
    """The spec of one node parameter (node: supervisor, controller or simulator)."""
    for spec in _NODE_SPECS[node]:
        if spec.name == name:
            return spec
    raise KeyError(f'{node} declares no parameter {name}')


def P(node: str, name: str, meaning: Optional[str] = None) -> Field:
    """A scenario field that is one node parameter as it is: type, default, range and choices are the
    node's spec (the only place they are written); the meaning too unless the scenario says more."""
    spec = node_spec(node, name)
    kind = 'choice' if spec.choices else type_of(spec)
    text = meaning or spec.description
    if spec.unit and f'[{spec.unit}]' not in text:
        text += f' [{spec.unit}]'
    return Field(kind, spec.default, text, spec.low, spec.high, tuple(spec.choices))


# The schema. Every leaf is a Field; nested dicts are sections. Units are in the names.
SCHEMA: Dict[str, Any] = {
    'name': Field('str', REQUIRED, 'scenario name (output folder default, report title)'),
    'description': Field('str', '', 'free text'),
    'seed': P('simulator', 'seed', 'seed of every random draw of the mission (noise, losses, Monte Carlo '
              'draws): the same scenario and seed give the same lockstep mission'),
    'vehicles': {
        'count': Field('int', REQUIRED, 'number of vehicles n', 1, MAX_VEHICLES),
        'names': Field('str_list', None, 'vehicle names = topic namespaces (default auv0..auv<n-1>)',
                       nullable=True),
        'model': Field('str', '../vehicles/lauv_nominal.yaml',
                       'plant parameter file for the simulator (relative to the scenario file)'),
        'controller_model': Field('str', None, 'parameter file the controllers assume (default: model)',
                                  nullable=True),
        'actuation': P('controller', 'actuation', "actuators: 'moments' (pure moments) or 'fins' "
                       '(fin side forces in plant and controller)'),
        'hand_length_m': P('supervisor', 'hand_length_m', 'hand length h [m] of every vehicle (16)'),
        'controllers_per_process': Field('int', 1, 'hand-position controller nodes hosted per process '
                                         "(mission.process_layout 'grouped')", 1, MAX_VEHICLES),
    },
    'initial': {
        'barycenter_ned': Field('vec3', REQUIRED, 'initial barycenter of the hand points [m], world_ned'),
        'hand_offsets_ned': Field('vec3_list', COMPUTED,
                                  'initial hand positions relative to the barycenter [m], one per vehicle; '
                                  'left out: the formation slots turned to initial.heading_deg (level)'),
        'heading_deg': F(-180.0, 180.0, 0.0, 'initial heading of every vehicle [deg] (level attitude)'),
        'surge_mps': F(0.0, 3.0, 1.0, 'initial surge speed relative to water [m/s]'),
    },
    'environment': {
        'current_ned': Field('vec3', [0.0, 0.0, 0.0], 'constant irrotational current [m/s], world_ned', 0.0, 2.0),
        'obstacles': Field('obstacles', [], 'vertical cylinders: id, position_ned [m], velocity_ned [m/s], '
                           'radius_m, avoidance_radius_m (r_o)'),
    },
    'path': Field('path', REQUIRED, "desired path: {type: spiral|straight|ellipse|helix, <parameters>}"),
    'formation': {
        'offsets_path': Field('vec3_list', COMPUTED,
                              'formation slots p_f,i in the formation frame [m], one per vehicle, sum zero; '
                              'left out: generated from formation.pattern (give one of the two)'),
        'pattern': Field('pattern', None, 'generated slots instead of offsets_path: {type: line_abreast|grid, '
                         'spacing_m, columns} (fleet_scenario.formation)'),
    },
    'supervisor': {
        'rate_hz': P('supervisor', 'rate_hz', 'NSB update rate [Hz] (<= simulation.state_rate_hz)'),
        'd_colav_m': P('supervisor', 'd_colav_m'),
        'u_los_mps': P('supervisor', 'u_los_mps'),
        'lookahead_m': P('supervisor', 'lookahead_m'),
        'k_xi': P('supervisor', 'k_xi'),
        'max_vertical_speed_mps': P('supervisor', 'max_vertical_speed_mps'),
        'path_velocity': P('supervisor', 'path_velocity'),
        'state_timeout_s': P('supervisor', 'state_timeout_s'),
        'lockstep_wait_s': P('supervisor', 'lockstep_wait_s'),
        'realtime_update_delay_s': P('supervisor', 'realtime_update_delay_s'),
        'markers_rate_hz': P('supervisor', 'markers_rate_hz'),
        'gains': {name: P('supervisor', f'gains.{name}')
                  for name in ('lambda_p1', 'lambda_d1', 'lambda_p2', 'lambda_d2', 'v2_max', 'lambda_p3', 'lambda_i3')},
        'obstacle_avoidance': {name: P('supervisor', f'obstacle_avoidance.{name}')
                               for name in ('alpha_min_deg', 'cone_profile', 'blend_m', 'recovery_slope_rad_per_m',
                                            'exit_margin_deg', 'alpha_margin_deg')},
    },
    'controller': {
        'mu_timeout_s': P('controller', 'mu_timeout_s'),
        'mu_wait_s': P('controller', 'mu_wait_s'),
        'state_timeout_s': P('controller', 'state_timeout_s'),
        'failsafe_thrust_n': P('controller', 'failsafe_thrust_n'),
        'strict_sources': P('controller', 'strict_sources', 'a publisher on a controller input other than the '
                            'simulator (state) or the supervisor (mu) sends that controller to its failsafe output '
                            'until restarted, and fleet_mission ends the mission (exit 1) naming both'),
        'observer': {name: P('controller', f'observer.{name}')
                     for name in ('enabled', 'time_constant_s', 'max_accel_mps2')},
    },
    'simulation': {
        'time_mode': P('simulator', 'time_mode', "'lockstep' (deterministic, fast) or 'realtime'"),
        'physics_rate_hz': P('simulator', 'physics_rate_hz'),
        'state_rate_hz': P('simulator', 'state_rate_hz'),
        'lockstep_timeout_s': P('simulator', 'lockstep_timeout_s'),
        'obstacle_period_s': P('simulator', 'obstacle_period_s'),
        'startup_timeout_s': P('simulator', 'startup_timeout_s'),
        'recorder_max_lag_steps': P('simulator', 'recorder_max_lag_steps'),
    },
    'comms': {
        'mode': Field('choice', 'ideal', "'ideal': the supervisor reads every odom and commands every vehicle at "
                      "once (nsb_supervisor); 'acoustic': the topside supervisor (nsb_topside_supervisor) hears "
                      'the vehicles and sends them plans over the modelled link (acoustic_link)',
                      choices=COMMS_MODES),
        'planner': P('topside', 'planner'),
        'plan_horizon_s': P('topside', 'plan_horizon_s'),
        'stale_after_s': P('topside', 'stale_after_s'),
        'tdma': {name: P('link', f'tdma.{name}') for name in ('vehicle_slot_s', 'topside_slot_s')},
        'bit_rate_bps': P('link', 'bit_rate_bps'),
        'max_frame_bytes': P('link', 'max_frame_bytes'),
        'sound_speed_mps': P('link', 'sound_speed_mps'),
        'loss': {name: P('link', f'loss.{name}') for name in ('probability', 'near_range_m', 'max_range_m')},
        'topside_position_ned': Field('vec3', [0.0, 0.0, 0.0], "the topside modem's position [m], world_ned"),
        'fallback_after_s': P('link', 'fallback_after_s'),
    },
    'navigation': {name: P('simulator', f'navigation.{name}') for name in ('mode', *NAVIGATION_FIELDS)},
    'mission': {
        'duration_s': F(0.1, 1e6, REQUIRED, 'sim time limit [s]'),
        'end_xi': F(-1e9, 1e9, None, 'stop when the path parameter reaches this (null = time limit only)',
                    nullable=True),
        'record': Field('bool', True, 'record a rosbag2 (MCAP) of the mission'),
        'record_profile': Field('choice', 'all', "what the bag holds: 'all' (every topic), 'states' (the "
                                "fleet topics and each vehicle's odom, water_velocity and hand_state: no "
                                "commands, /tf or markers) or 'minimal' (odom, water_velocity, /clock, "
                                "/fleet/status, /fleet/path, /obstacles, /diagnostics)",
                                choices=RECORD_PROFILES),
        'process_layout': Field('choice', 'per_node', "how the nodes share processes: 'per_node' (one "
                                "process each, as ros2 run starts them), 'grouped' "
                                "(vehicles.controllers_per_process controllers per process) or 'single' "
                                '(every node and the recorder in one process on one executor: '
                                'fleet_container)', choices=PROCESS_LAYOUTS),
        'in_process_delivery': Field('bool', True, "the single layout: a message between two nodes of the "
                                     'container is handed over in process as its bytes, and goes over DDS '
                                     'only to readers outside it (false: every message through DDS, to '
                                     'measure what that costs)'),
        'wall_timeout_s': F(1.0, 1e6, None, 'abort if the mission takes longer than this wall time '
                            '(null = 10 x duration_s + 120)', nullable=True),
    },
}

PATTERN_FIELDS = {
    'type': Field('choice', REQUIRED, "'line_abreast' (one row across the track) or 'grid' (rows across the "
                  'track, one behind the other)', choices=formation.PATTERN_TYPES),
    'spacing_m': F(1e-3, 1e4, REQUIRED, 'distance between neighbouring slots [m] (more than supervisor.d_colav_m)'),
    'columns': Field('int', None, 'grid: slots per row (default ceil(sqrt(n))); not for line_abreast',
                     1, MAX_VEHICLES, nullable=True),
}

OBSTACLE_FIELDS = {
    'id': Field('str', REQUIRED, 'unique obstacle id'),
    'position_ned': Field('vec3', REQUIRED, 'axis point at t=0 [m]'),
    'velocity_ned': Field('vec3', [0.0, 0.0, 0.0], 'constant velocity [m/s]', 0.0, 20.0),
    'radius_m': F(1e-3, 1e4, REQUIRED, 'physical radius [m]'),
    'avoidance_radius_m': F(1e-3, 1e4, REQUIRED, 'avoidance radius r_o [m] (>= radius_m)'),
}


# ------------------------------------------------------------------ field checks
def _fail(where: str, text: str):
    raise ScenarioError(f'{where}: {text}')


def _number(where: str, value: Any, spec: Field, integer=False) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(where, f'expected {"an integer" if integer else "a number"}, got {value!r}')
    if integer and not float(value).is_integer():
        _fail(where, f'expected an integer, got {value!r}')
    if not math.isfinite(value):
        _fail(where, f'must be finite, got {value!r}')
    low = -math.inf if spec.low is None else spec.low
    high = math.inf if spec.high is None else spec.high
    if not (low <= value <= high):
        _fail(where, f'{value!r} is outside the allowed range [{low:g}, {high:g}] ({spec.meaning})')
    return int(value) if integer else float(value)


def _vec3(where: str, value: Any, limit: Optional[float] = None) -> List[float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        _fail(where, f'expected a list of 3 numbers [x, y, z], got {value!r}')
    out = []
    for k, c in enumerate(value):
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c):
            _fail(f'{where}[{k}]', f'expected a finite number, got {c!r}')
        out.append(float(c))
    if limit is not None and np.linalg.norm(out) > limit:
        _fail(where, f'magnitude {np.linalg.norm(out):.3g} exceeds {limit:g}')
    return out


def _check_field(where: str, value: Any, spec: Field, problems: '_Problems') -> Any:
    if value is None and spec.nullable:
        return None
    kind = spec.kind
    if kind == 'float':
        return _number(where, value, spec)
    if kind == 'int':
        return _number(where, value, spec, integer=True)
    if kind == 'bool':
        if not isinstance(value, bool):
            _fail(where, f'expected true or false, got {value!r}')
        return value
    if kind == 'str':
        if not isinstance(value, str):
            _fail(where, f'expected a string, got {value!r}')
        return value
    if kind == 'choice':
        if value not in spec.choices:
            _fail(where, f'{value!r} is not one of {list(spec.choices)}')
        return value
    if kind == 'vec3':
        return _vec3(where, value, spec.high)
    if kind == 'vec3_list':
        if not isinstance(value, (list, tuple)) or not value:
            _fail(where, f'expected a non-empty list of [x, y, z] entries, got {value!r}')
        return [_vec3(f'{where}[{k}]', v) for k, v in enumerate(value)]
    if kind == 'str_list':
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            _fail(where, f'expected a list of strings, got {value!r}')
        return list(value)
    if kind == 'obstacles':
        if not isinstance(value, (list, tuple)):
            _fail(where, f'expected a list of obstacles, got {value!r}')
        return [_check_section(f'{where}[{k}]', item, OBSTACLE_FIELDS, problems)
                for k, item in enumerate(value)]
    if kind == 'path':
        return _check_path(where, value)
    if kind == 'pattern':
        return _check_pattern(where, value, problems)
    raise AssertionError(kind)


def _check_section(where: str, data: Any, schema: Mapping[str, Any], problems: '_Problems') -> Dict[str, Any]:
    """The section with defaults filled in; a field with a problem is None (the problem is
    recorded in ``problems``, and checking goes on with the next field)."""
    prefix = f'{where}.' if where else ''
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        with problems.collect():
            _fail(where or 'scenario', f'expected a mapping, got {data!r}')
        return {key: None for key in schema}
    for key in data:
        if key not in schema:
            with problems.collect():
                _fail(f'{prefix}{key}', f'unknown field (allowed here: {", ".join(schema)})')
    out = {}
    for key, spec in schema.items():
        name = f'{prefix}{key}'
        out[key] = None
        if isinstance(spec, dict):
            out[key] = _check_section(name, data.get(key), spec, problems)
        elif key not in data:
            with problems.collect():
                if spec.default is REQUIRED:
                    _fail(name, f'required field is missing ({spec.meaning})')
                out[key] = None if spec.default is COMPUTED else copy.deepcopy(spec.default)
        else:
            with problems.collect():
                out[key] = _check_field(name, data[key], spec, problems)
    return out


def _check_pattern(where: str, value: Any, problems: '_Problems') -> Optional[Dict[str, Any]]:
    """A formation pattern's fields; None when one of them is wrong (recorded in ``problems``)."""
    if not isinstance(value, Mapping):
        _fail(where, f"expected a mapping {{type: {'|'.join(formation.PATTERN_TYPES)}, spacing_m: ...}}, "
              f'got {value!r}')
    before = len(problems.errors)
    pattern = _check_section(where, value, PATTERN_FIELDS, problems)
    if len(problems.errors) == before and pattern['type'] == 'line_abreast' and pattern['columns'] is not None:
        _fail(f'{where}.columns', 'only a grid has columns (a line abreast is one row)')
    return pattern if len(problems.errors) == before else None


def _check_path(where: str, value: Any) -> Dict[str, Any]:
    from nsb_controller.paths import path_from_config  # one definition of the path types
    if not isinstance(value, Mapping):
        _fail(where, f"expected a mapping with a 'type' key, got {value!r}")
    try:
        path_from_config(dict(value))
    except (ValueError, TypeError) as err:
        text = str(err)
        if text.startswith('path.'):
            text = text[len('path.'):]
            field, _, rest = text.partition(' ')
            _fail(f'{where}.{field}', rest)
        _fail(where, text)
    return dict(value)


# ------------------------------------------------------------------ whole-scenario checks
@dataclasses.dataclass
class Scenario:
    data: Dict[str, Any]                  # validated, defaults filled in
    source: Optional[Path]                # the file it came from
    vehicle_names: List[str]
    model_file: Path
    controller_model_file: Path

    @property
    def name(self) -> str:
        return self.data['name']

    @property
    def n(self) -> int:
        return len(self.vehicle_names)

    def initial_hand_positions(self) -> np.ndarray:
        init = self.data['initial']
        return np.asarray(init['barycenter_ned']) + np.asarray(init['hand_offsets_ned'])

    def initial_body_positions(self) -> np.ndarray:
        """eta = x1 - R L with a level attitude at the initial heading."""
        yaw = math.radians(self.data['initial']['heading_deg'])
        h = self.data['vehicles']['hand_length_m']
        return self.initial_hand_positions() - h * np.array([math.cos(yaw), math.sin(yaw), 0.0])


def _resolve(base: Optional[Path], where: str, value: str) -> Path:
    path = Path(value)
    if not path.is_absolute() and base is not None:
        path = base / path
    path = path.resolve()
    if not path.is_file():
        _fail(where, f'file {value!r} not found (resolved to {path})')
    try:
        from auv_model.params import load_params
        load_params(path)
    except ValueError as err:
        _fail(where, f'{path.name}: {err}')
    return path


def default_vehicle_names(n: int) -> List[str]:
    """Vehicle names when the scenario gives none: auv0 .. auv<n-1>."""
    return [f'auv{k}' for k in range(n)]


def _check_names(vehicles: Dict[str, Any], problems: _Problems) -> Optional[List[str]]:
    """The vehicle names (default auv0..), or None when they cannot be known."""
    if not problems.ok('vehicles.count', 'vehicles.names'):
        return None
    n = vehicles['count']
    names = vehicles['names'] if vehicles['names'] is not None else default_vehicle_names(n)
    valid = True
    with problems.collect():
        if len(names) != n:
            valid = False
            _fail('vehicles.names', f'{len(names)} names for vehicles.count = {n}')
    for k, name in enumerate(names):
        if not _NAME_RE.match(name):
            valid = False
            with problems.collect():
                _fail(f'vehicles.names[{k}]', f'{name!r} is not a valid ROS name (letters, digits, _; '
                      'starting with a letter)')
    if len(set(names)) != len(names):
        valid = False
        dup = sorted({x for x in names if names.count(x) > 1})
        with problems.collect():
            _fail('vehicles.names', f'duplicate vehicle names {dup}')
    return names if valid else None


def _check_models(vehicles: Dict[str, Any], base: Optional[Path], problems: _Problems):
    """(model file, controller model file); None for one that is missing or invalid."""
    model = controller_model = None
    if problems.ok('vehicles.model'):
        with problems.collect():
            model = _resolve(base, 'vehicles.model', vehicles['model'])
    if problems.ok('vehicles.controller_model'):
        with problems.collect():
            controller_model = (_resolve(base, 'vehicles.controller_model', vehicles['controller_model'])
                                if vehicles['controller_model'] else model)
    return model, controller_model


def _check_counts_and_slots(checked: Dict[str, Any], n: Optional[int], problems: _Problems) -> None:
    """One initial hand offset and one formation slot per vehicle; slots distinct, summing to zero.
    The fields left out are computed first: the slots from formation.pattern, the initial hand
    offsets from the slots."""
    _slots_from_pattern(checked, n, problems)
    _hand_offsets_from_slots(checked, problems)
    hand_offsets = checked['initial']['hand_offsets_ned']
    if n is not None and problems.ok('initial.hand_offsets_ned') and hand_offsets is not None and \
            len(hand_offsets) != n:
        with problems.collect():
            _fail('initial.hand_offsets_ned', f'{len(hand_offsets)} entries for vehicles.count = {n}')
    if not problems.ok('formation.offsets_path') or checked['formation']['offsets_path'] is None:
        return
    offsets = np.asarray(checked['formation']['offsets_path'], dtype=float)
    with problems.collect():
        if n is not None and len(offsets) != n:
            _fail('formation.offsets_path', f'{len(offsets)} entries for vehicles.count = {n}')
        if np.linalg.norm(offsets.sum(axis=0)) > 1e-6:
            _fail('formation.offsets_path',
                  f'offsets must sum to zero (they sum to {offsets.sum(axis=0).tolist()})')
        same = _first_close_pair(offsets, 1e-9)
        if same is not None:
            i, j = same
            _fail('formation.offsets_path', f'slots {i} and {j} are the same point {offsets[i].tolist()}')


def _first_close_pair(points: np.ndarray, tolerance: float) -> Optional[Tuple[int, int]]:
    """The first pair (i < j, in row order) of points closer than ``tolerance``, or None."""
    if len(points) < 2:
        return None
    ii, jj = np.triu_indices(len(points), 1)
    close = np.flatnonzero(np.linalg.norm(points[ii] - points[jj], axis=1) < tolerance)
    return (int(ii[close[0]]), int(jj[close[0]])) if close.size else None


def _slots_from_pattern(checked: Dict[str, Any], n: Optional[int], problems: _Problems) -> None:
    """formation.offsets_path from formation.pattern (fleet_scenario.formation) when it is given
    instead; exactly one of the two, and pattern slots farther apart than d_COLAV."""
    section = checked['formation']
    if not problems.ok('formation.offsets_path', 'formation.pattern'):
        return
    pattern = section['pattern']
    with problems.collect():
        if section['offsets_path'] is not None and pattern is not None:
            _fail('formation.pattern', 'give formation.offsets_path or formation.pattern, not both')
        if section['offsets_path'] is None and pattern is None:
            _fail('formation.offsets_path', 'required field is missing (the formation slots, one per vehicle); '
                  'or give formation.pattern instead')
        if pattern is None or n is None:
            return
        d_colav = checked['supervisor']['d_colav_m']
        if problems.ok('supervisor.d_colav_m') and pattern['spacing_m'] <= d_colav:
            _fail('formation.pattern.spacing_m', f'{pattern["spacing_m"]:g} m is not more than supervisor.d_colav_m '
                  f'= {d_colav:g} m: neighbouring slots would be closer than COLAV keeps two vehicles')
        section['offsets_path'] = formation.pattern_slots(pattern['type'], n, pattern['spacing_m'],
                                                          pattern['columns']).tolist()


def _hand_offsets_from_slots(checked: Dict[str, Any], problems: _Problems) -> None:
    """initial.hand_offsets_ned left out: the formation slots turned to the initial heading."""
    initial, slots = checked['initial'], checked['formation']['offsets_path']
    if initial['hand_offsets_ned'] is not None or slots is None or \
            not problems.ok('initial.hand_offsets_ned', 'initial.heading_deg', 'formation'):
        return
    initial['hand_offsets_ned'] = formation.hand_offsets_at_heading(slots, initial['heading_deg']).tolist()


def _check_obstacle_rules(obstacles: List[Dict[str, Any]], problems: _Problems) -> None:
    ids = [o['id'] for o in obstacles]
    for k, obstacle in enumerate(obstacles):
        where = f'environment.obstacles[{k}]'
        if problems.ok(f'{where}.id'):
            with problems.collect():
                if not obstacle['id']:
                    _fail(f'{where}.id', 'must not be empty')
                if ids.count(obstacle['id']) > 1:
                    _fail(f'{where}.id', f'duplicate obstacle id {obstacle["id"]!r}')
        if problems.ok(f'{where}.radius_m', f'{where}.avoidance_radius_m') and \
                obstacle['avoidance_radius_m'] < obstacle['radius_m']:
            with problems.collect():
                _fail(f'{where}.avoidance_radius_m',
                      f'{obstacle["avoidance_radius_m"]:g} is smaller than radius_m {obstacle["radius_m"]:g}')


def _check_rates(checked: Dict[str, Any], problems: _Problems) -> None:
    sim = checked['simulation']
    if problems.ok('simulation.physics_rate_hz', 'simulation.state_rate_hz'):
        ratio = sim['physics_rate_hz'] / sim['state_rate_hz']
        if abs(ratio - round(ratio)) > 1e-9:
            with problems.collect():
                _fail('simulation.state_rate_hz',
                      f'physics_rate_hz / state_rate_hz = {ratio:g} must be a whole number')
    if problems.ok('supervisor.rate_hz', 'simulation.state_rate_hz') and \
            checked['supervisor']['rate_hz'] > sim['state_rate_hz'] + 1e-9:
        with problems.collect():
            _fail('supervisor.rate_hz', f'{checked["supervisor"]["rate_hz"]:g} Hz is faster than '
                  f'simulation.state_rate_hz {sim["state_rate_hz"]:g} Hz')


def _check_start(scenario: 'Scenario', problems: _Problems) -> None:
    """No vehicle starts inside an obstacle or on top of another vehicle."""
    names = scenario.vehicle_names
    hands = scenario.initial_hand_positions()
    bodies = scenario.initial_body_positions()
    for k, obstacle in enumerate(scenario.data['environment']['obstacles']):
        center, radius = np.asarray(obstacle['position_ned'][:2]), obstacle['radius_m']
        inside_hand = np.linalg.norm(hands[:, :2] - center, axis=1) < radius
        inside = np.flatnonzero(inside_hand | (np.linalg.norm(bodies[:, :2] - center, axis=1) < radius))
        if inside.size:
            i = int(inside[0])
            label, point = ('hand', hands[i]) if inside_hand[i] else ('body', bodies[i])
            with problems.collect():
                _fail(f'environment.obstacles[{k}]',
                      f'obstacle {obstacle["id"]!r} overlaps the start of {names[i]} ({label} '
                      f'point {point.round(2).tolist()} is inside radius {radius:g} m)')
    same = _first_close_pair(hands, 1e-3)
    if same is not None:
        with problems.collect():
            _fail('initial.hand_offsets_ned', f'{names[same[0]]} and {names[same[1]]} start at the same point')


def validate(data: Any, source: Optional[Path] = None) -> Scenario:
    """Check every field and the cross-field rules; fill defaults. Raises ScenarioError listing
    every problem found (a rule is checked when the fields it needs are valid)."""
    problems = _Problems()
    checked = _check_section('', data, SCHEMA, problems)
    if data is not None and not isinstance(data, Mapping):
        problems.raise_if_any()          # not a scenario at all: nothing else to check
    vehicles = checked['vehicles']
    names = _check_names(vehicles, problems)
    base = source.parent if source is not None else None
    model, controller_model = _check_models(vehicles, base, problems)
    _check_counts_and_slots(checked, vehicles['count'] if problems.ok('vehicles.count') else None, problems)
    if problems.ok('environment.obstacles'):
        _check_obstacle_rules(checked['environment']['obstacles'], problems)
    _check_rates(checked, problems)
    _check_layout(checked, problems)
    _check_lockstep_waits(checked, problems)
    _check_comms(checked, problems)
    # The rules below need a complete scenario.
    problems.raise_if_any()
    scenario = Scenario(checked, source, names, model, controller_model)
    _check_start(scenario, problems)
    # The supervisor core validates the rest (path regularity, gains) the same way it will at run time.
    with problems.collect():
        try:
            from nsb_controller.parameters import mission_config_from_parameters
            mission_config_from_parameters(supervisor_parameters(scenario))
        except ValueError as err:
            _fail('supervisor', str(err))
    problems.raise_if_any()
    return scenario


def _check_layout(checked: Mapping[str, Any], problems: _Problems) -> None:
    """controllers_per_process says how the 'grouped' layout groups, in_process_delivery how the
    'single' one delivers; with another layout either would be ignored."""
    if not problems.ok('vehicles.controllers_per_process', 'mission.process_layout'):
        return
    layout = checked['mission']['process_layout']
    per_process = checked['vehicles']['controllers_per_process']
    if per_process != 1 and layout != 'grouped':
        with problems.collect():
            _fail('vehicles.controllers_per_process', f'{per_process} controllers per process needs '
                  f"mission.process_layout: grouped (it is {layout!r})")
    if not checked['mission']['in_process_delivery'] and layout != 'single':
        with problems.collect():
            _fail('mission.in_process_delivery', 'only the single layout delivers in process; false needs '
                  f"mission.process_layout: single (it is {layout!r})")


def _check_lockstep_waits(checked: Mapping[str, Any], problems: _Problems) -> None:
    """In lockstep each node waits for the one before it: the supervisor for the states, a controller
    for the supervisor's mu, the simulator for the controllers' commands. A wait no longer than the one
    it waits on gives up on a node that is itself still waiting, and the run depends on timing."""
    if not problems.ok('simulation', 'controller', 'supervisor', 'comms.mode'):
        return
    if checked['simulation']['time_mode'] != 'lockstep':
        return
    chain = [('controller.mu_wait_s', checked['controller']['mu_wait_s']),
             ('simulation.lockstep_timeout_s', checked['simulation']['lockstep_timeout_s'])]
    if checked['comms']['mode'] == 'ideal':      # (over the acoustic link the link sends mu, not the supervisor)
        chain.insert(0, ('supervisor.lockstep_wait_s', checked['supervisor']['lockstep_wait_s']))
    for (before, wait_before), (field, wait) in zip(chain, chain[1:]):
        if wait <= wait_before:
            with problems.collect():
                _fail(field, f'{wait:g} s must be longer than {before} ({wait_before:g} s), the wait it '
                      'waits on in lockstep')


def plan_steps(checked: Mapping[str, Any]) -> int:
    """The number of mu in each plan: the horizon at the state rate."""
    return max(1, int(round(checked['comms']['plan_horizon_s'] * checked['simulation']['state_rate_hz'])))


def _check_comms(checked: Mapping[str, Any], problems: _Problems) -> None:
    """An acoustic link must carry its frames: each fits the modem's frame and its slot, plans outlast a cycle."""
    comms = checked['comms']
    if comms['mode'] != 'acoustic' or not problems.ok('comms', 'simulation', 'vehicles.count', 'supervisor'):
        return
    n, steps = checked['vehicles']['count'], plan_steps(checked)
    bits_per_s, limit = comms['bit_rate_bps'], comms['max_frame_bytes']
    plan_bytes = comms_frames.plan_bytes(min(steps, comms_frames.MAX_PLAN_STEPS))
    cycle_s = n * comms['tdma']['vehicle_slot_s'] + comms['tdma']['topside_slot_s']
    rules = [
        ('comms.plan_horizon_s', steps <= comms_frames.MAX_PLAN_STEPS,
         f'{steps} steps at the state rate; a plan frame carries at most {comms_frames.MAX_PLAN_STEPS}'),
        ('comms.plan_horizon_s', plan_bytes <= limit,
         f'a plan of {steps} steps is {plan_bytes} bytes, more than comms.max_frame_bytes ({limit})'),
        ('comms.plan_horizon_s', comms['plan_horizon_s'] >= cycle_s,
         f'{comms["plan_horizon_s"]:g} s is shorter than the TDMA cycle ({cycle_s:g} s): every plan would run out'),
        ('comms.tdma.vehicle_slot_s', 8 * comms_frames.REPORT_BYTES / bits_per_s <= comms['tdma']['vehicle_slot_s'],
         f'a state report ({comms_frames.REPORT_BYTES} bytes) takes '
         f'{8 * comms_frames.REPORT_BYTES / bits_per_s:.3g} s at {bits_per_s:g} bit/s'),
        ('comms.tdma.topside_slot_s', n * 8 * plan_bytes / bits_per_s <= comms['tdma']['topside_slot_s'],
         f'{n} plan frames of {plan_bytes} bytes take {n * 8 * plan_bytes / bits_per_s:.3g} s at '
         f'{bits_per_s:g} bit/s'),
        ('supervisor.rate_hz', abs(checked['supervisor']['rate_hz'] - checked['simulation']['state_rate_hz']) < 1e-9,
         'over the acoustic link plans give one mu per state step: rate_hz must equal simulation.state_rate_hz'),
        ('supervisor.path_velocity', checked['supervisor']['path_velocity'] == 'ground',
         "over the acoustic link the reports carry the ground velocity: path_velocity must be 'ground'"),
        ('mission.process_layout', checked['mission']['process_layout'] != 'single',
         "the single-process layout has no acoustic link yet: use 'per_node' or 'grouped'"),
    ]
    for where, ok, text in rules:
        if not ok:
            with problems.collect():
                _fail(where, text)


#: A slot with less speed in hand than this at full thrust is named too.
FEASIBILITY_MARGIN_MPS = 0.05


def slot_speeds(scenario: Scenario, top_speed_mps: float):
    """nsb_controller.feasibility.slot_speeds over the path parameters the mission will cover."""
    from nsb_controller import feasibility
    from nsb_controller.parameters import mission_config_from_parameters
    from nsb_controller.paths import closest_xi
    _, config = mission_config_from_parameters(supervisor_parameters(scenario))
    start = config.xi0 if config.xi0 is not None else \
        closest_xi(config.path, scenario.initial_hand_positions().mean(axis=0))
    xi = feasibility.path_parameters(config.path, start, config.u_los, scenario.data['mission']['duration_s'])
    return feasibility.slot_speeds(config.path, config.formation_offsets_path, config.u_los,
                                   scenario.data['environment']['current_ned'], xi, top_speed_mps)


def feasibility_warnings(scenario: Scenario) -> List[str]:
    """Slots whose speed through the water along the path (nsb_controller.feasibility) exceeds, or
    comes within FEASIBILITY_MARGIN_MPS of, the vehicle's steady speed at full thrust."""
    from auv_model.info import steady_surge_speed
    from auv_model.lauv import LauvModel
    from auv_model.params import load_params
    params = load_params(scenario.model_file)
    top_speed = steady_surge_speed(LauvModel(params), params.thrust_max_n)
    warnings = []
    for s in slot_speeds(scenario, top_speed):
        if s.margin_mps < FEASIBILITY_MARGIN_MPS:
            warnings.append(
                f'formation.offsets_path[{s.slot}] ({scenario.vehicle_names[s.slot]}): holding the slot '
                f'needs up to {s.needed_mps:.2f} m/s through the water (at xi = {s.at_xi:.1f}) against '
                f'{top_speed:.2f} m/s at {params.thrust_max_n:g} N of thrust (margin {s.margin_mps:+.2f} m/s): '
                'its thrust may saturate there (estimated for a formation exactly on the path; LOS '
                'guidance cuts corners and needs a little less)')
    return warnings


def check_seed(where: str, value: Any) -> int:
    """A seed given outside the scenario file (``fleet_mission run --seed``), checked as the field is."""
    return _number(where, value, SCHEMA['seed'], integer=True)


def read_yaml_file(path: Path, what: str, error=None):
    """The YAML document of a scenario (or campaign, ``what``) file; ``error`` (ScenarioError by
    default) naming the file when it cannot be read or parsed."""
    error = error or ScenarioError
    try:
        text = path.read_text()
    except OSError as err:
        raise error(f'{what}: cannot read {path}: {err.strerror}') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise error(f'{what}: {path} is not valid YAML: {err}') from None


def load(path, overrides: Optional[Mapping[str, Any]] = None) -> Scenario:
    """The scenario of a file, with ``overrides`` ({'section.field': value}, e.g. from the command
    line) set before it is validated, so that they are checked as the file's own fields are."""
    path = Path(path)
    data = read_yaml_file(path, 'scenario')
    for dotted, value in (overrides or {}).items():
        *sections, field = dotted.split('.')
        target = data
        for key in sections:
            target = target.setdefault(key, {}) if isinstance(target, dict) else None
        if isinstance(target, dict):      # else the file's own section is wrong: validate names it
            target[field] = value
    return validate(data, path.resolve())


# ------------------------------------------------------------------ node parameters
def _flat_path(path_cfg: Mapping[str, Any]) -> Dict[str, Any]:
    out = {}
    for key, value in path_cfg.items():
        if isinstance(value, (list, tuple)):
            value = [float(v) for v in value]
        elif isinstance(value, bool):
            pass
        elif isinstance(value, int) and key != 'direction':
            value = float(value)
        out[f'path.{key}'] = value
    return out


def last_step_ns(scenario: Scenario) -> int:
    """Stamp of the mission's last step: duration_s rounded up to a whole state period."""
    period_ns = int(round(1e9 / scenario.data['simulation']['state_rate_hz']))
    duration_ns = int(round(scenario.data['mission']['duration_s'] * 1e9))
    return -(-duration_ns // period_ns) * period_ns


def supervisor_parameters(scenario: Scenario) -> Dict[str, Any]:
    d = scenario.data
    sup = d['supervisor']
    oa = sup['obstacle_avoidance']
    params = {
        'vehicles': list(scenario.vehicle_names),
        'hand_length_m': d['vehicles']['hand_length_m'],
        'rate_hz': sup['rate_hz'],
        'state_timeout_s': sup['state_timeout_s'],
        'formation.offsets_path': [float(c) for row in d['formation']['offsets_path'] for c in row],
        'd_colav_m': sup['d_colav_m'],
        'u_los_mps': sup['u_los_mps'],
        'lookahead_m': sup['lookahead_m'],
        'k_xi': sup['k_xi'],
        'max_vertical_speed_mps': sup['max_vertical_speed_mps'],
        'path_velocity': sup['path_velocity'],
        'lockstep_wait_s': sup['lockstep_wait_s'],
        'time_mode': d['simulation']['time_mode'],
        'realtime_update_delay_s': sup['realtime_update_delay_s'],
        'markers_rate_hz': sup['markers_rate_hz'],
        **{f'obstacle_avoidance.{name}': value for name, value in oa.items()},
        'xi0': math.nan,
        'end_time_s': last_step_ns(scenario) / 1e9,
        'expected_publishers.state': [src.SIMULATOR_NODE],
    }
    params.update({f'gains.{k}': v for k, v in sup['gains'].items()})
    params.update(_flat_path(d['path']))
    return params


def simulator_parameters(scenario: Scenario) -> Dict[str, Any]:
    d = scenario.data
    sim = d['simulation']
    n = scenario.n
    yaw = math.radians(d['initial']['heading_deg'])
    obstacles = d['environment']['obstacles']
    params = {
        'vehicles': list(scenario.vehicle_names),
        'vehicle_model_file': str(scenario.model_file),
        'actuation': d['vehicles']['actuation'],
        'physics_rate_hz': sim['physics_rate_hz'],
        'state_rate_hz': sim['state_rate_hz'],
        'time_mode': sim['time_mode'],
        'lockstep_timeout_s': sim['lockstep_timeout_s'],
        'obstacle_period_s': sim['obstacle_period_s'],
        'startup_timeout_s': sim['startup_timeout_s'],
        'recorder_max_lag_steps': sim['recorder_max_lag_steps'],
        'end_time_s': last_step_ns(scenario) / 1e9,
        # controller + supervisor read odometry; fleet_mission adds the recorder's handshake on its
        # command line, so this file starts a mission by hand as it is.
        'startup_state_readers': 2,
        'startup_truth_readers': 1 if d['comms']['mode'] == 'acoustic' else 0,
        'seed': d['seed'],
        'expected_publishers.wrench_cmd': [src.CONTROLLER_NODE],
        'current_ned': list(d['environment']['current_ned']),
        'initial.position_ned': [float(c) for row in scenario.initial_body_positions() for c in row],
        'initial.euler_rad': [c for _ in range(n) for c in (0.0, 0.0, yaw)],
        'initial.surge_mps': [d['initial']['surge_mps']] * n,
        **{f'navigation.{name}': value for name, value in d['navigation'].items()},
    }
    if obstacles:  # ROS parameter files cannot type an empty list: leave them out when empty
        params.update({
            'obstacles.ids': [o['id'] for o in obstacles],
            'obstacles.position_ned': [c for o in obstacles for c in o['position_ned']],
            'obstacles.velocity_ned': [c for o in obstacles for c in o['velocity_ned']],
            'obstacles.radius_m': [o['radius_m'] for o in obstacles],
            'obstacles.avoidance_radius_m': [o['avoidance_radius_m'] for o in obstacles],
        })
    return params


def controller_parameters(scenario: Scenario) -> Dict[str, Any]:
    d = scenario.data
    ctrl = d['controller']
    return {
        'vehicle_model_file': str(scenario.controller_model_file),
        'hand_length_m': d['vehicles']['hand_length_m'],
        'actuation': d['vehicles']['actuation'],
        'time_mode': d['simulation']['time_mode'],
        'mu_timeout_s': ctrl['mu_timeout_s'],
        'mu_wait_s': ctrl['mu_wait_s'],
        'state_timeout_s': ctrl['state_timeout_s'],
        'failsafe_thrust_n': ctrl['failsafe_thrust_n'],
        'observer.enabled': ctrl['observer']['enabled'],
        'observer.time_constant_s': ctrl['observer']['time_constant_s'],
        'observer.max_accel_mps2': ctrl['observer']['max_accel_mps2'],
        'end_time_s': last_step_ns(scenario) / 1e9,
        'expected_publishers.state': [src.SIMULATOR_NODE],
        'expected_publishers.hand_accel_cmd': [LINK_NODE if d['comms']['mode'] == 'acoustic' else src.SUPERVISOR_NODE],
        'strict_sources': ctrl['strict_sources'],
    }


def topside_parameters(scenario: Scenario) -> Dict[str, Any]:
    """The topside supervisor's: the supervisor's, and how it plans over the link."""
    comms, sim = scenario.data['comms'], scenario.data['simulation']
    mission = {name: value for name, value in supervisor_parameters(scenario).items()
               if name not in SUPERVISOR_LOOP_PARAMETERS}
    return {**mission, 'planner': comms['planner'], 'plan_horizon_s': comms['plan_horizon_s'],
            'stale_after_s': comms['stale_after_s'], 'state_rate_hz': sim['state_rate_hz']}


def link_parameters(scenario: Scenario) -> Dict[str, Any]:
    comms = scenario.data['comms']
    return {
        'vehicles': list(scenario.vehicle_names),
        'state_rate_hz': scenario.data['simulation']['state_rate_hz'],
        'tdma.vehicle_slot_s': comms['tdma']['vehicle_slot_s'],
        'tdma.topside_slot_s': comms['tdma']['topside_slot_s'],
        'bit_rate_bps': comms['bit_rate_bps'],
        'max_frame_bytes': comms['max_frame_bytes'],
        'sound_speed_mps': comms['sound_speed_mps'],
        **{f'loss.{name}': value for name, value in comms['loss'].items()},
        'topside_position_ned': list(comms['topside_position_ned']),
        'fallback_after_s': comms['fallback_after_s'],
        'seed': scenario.data['seed'],
        'end_time_s': last_step_ns(scenario) / 1e9,
    }


def write_params_file(path: Path, parameters: Mapping[str, Any], use_sim_time: bool) -> Path:
    """A ROS 2 parameter file whose ``/**`` block applies to every node of the process."""
    params = dict(parameters)
    params['use_sim_time'] = use_sim_time

    def clean(value):
        if isinstance(value, float) and math.isnan(value):
            return '.nan'
        return value

    body = {'/**': {'ros__parameters': {k: clean(v) for k, v in params.items()}}}
    text = yaml.safe_dump(body, sort_keys=False, default_flow_style=None)
    text = text.replace("'.nan'", '.nan')
    path.write_text(text)
    return path


def describe_schema() -> str:
    """The schema as text (``fleet_mission schema``): every field, its type, range, default, meaning."""
    lines: List[str] = []

    def walk(prefix: str, schema: Mapping[str, Any]):
        for key, spec in schema.items():
            name = f'{prefix}{key}'
            if isinstance(spec, dict):
                walk(f'{name}.', spec)
                continue
            kind = spec.kind
            if spec.low is not None and kind in ('float', 'int'):
                kind += f' in [{spec.low:g}, {spec.high:g}]'
            if spec.choices:
                kind += f' one of {list(spec.choices)}'
            default = 'required' if spec.default is REQUIRED else \
                'computed when left out' if spec.default is COMPUTED else f'default {spec.default!r}'
            lines.append(f'{name:48s} {kind}; {default}. {spec.meaning}')
    walk('', SCHEMA)
    walk('environment.obstacles[k].', OBSTACLE_FIELDS)
    walk('formation.pattern.', PATTERN_FIELDS)
    lines += _describe_path_types()
    return '\n'.join(lines)


def _describe_path_types() -> List[str]:
    """Each path type's own fields (path.<field>), from the path classes (one definition)."""
    from nsb_controller.paths import PATH_TYPES, parameter_meaning
    aliases: Dict[type, List[str]] = {}
    for name, cls in PATH_TYPES.items():
        aliases.setdefault(cls, []).append(name)
    lines = []
    for cls, names in aliases.items():
        also = f' (also: {", ".join(names[1:])})' if len(names) > 1 else ''
        formula = ' '.join((cls.__doc__ or '').split('\n\n')[0].split())
        lines.append(f'path with type: {names[0]}{also}: {formula}')
        for f in dataclasses.fields(cls):
            default = list(f.default) if isinstance(f.default, tuple) else f.default
            lines.append(f'  {"path." + f.name:46s} default {default!r}. {parameter_meaning(f)}')
    return lines
