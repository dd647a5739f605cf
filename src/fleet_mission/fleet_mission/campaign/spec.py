"""Campaign files: parsing, the grid / random / repeat expansion into runs, and their keys. Pure
(no ROS, no Dask); every generated scenario is validated with ``fleet_scenario.scenario.validate``.

A campaign file (YAML)::

    name: paper_current_sweep          # letters, digits, _
    description: free text
    base: ../scenarios/paper_spiral.yaml   # a scenario file (relative to this file) or an inline mapping
    set:                               # fixed changes to the base, by dotted path
      mission.duration_s: 400
    grid:                              # full factorial over the listed values (file order = nesting order)
      supervisor.gains.lambda_p2: [0.1, 0.25]
      current_speed_mps: [0.0, 0.3]    # not a scenario field: a variable that `derive` uses
    derive:                            # scenario fields computed from variables
      environment.current_ned: {polar_ned: [current_speed_mps, current_direction_deg, 0.0]}
    random:                            # `runs` draws from a generator seeded with `seed`
      seed: 1
      runs: 50
      invalid: stop                    # an invalid draw: stop (exit 2, default) or record it as a failed run
      fields:
        initial.heading_deg: {uniform: [-30, 30]}
        initial.barycenter_ned: {normal: {std: [10, 10, 2]}}      # mean: the base scenario's value
        vehicles.model: {choice: [../vehicles/lauv_nominal.yaml, ../vehicles/lauv_vsim.yaml]}
    repeat: {runs: 3, seed: 5}         # each run again with per-mission seeds drawn from `seed` (or: repeat: 3)
    success:                           # thresholds on metrics.json numbers (dotted into nested ones)
      min_inter_vehicle_distance_m: '>= 9'
    metrics: [formation_error_final_m, min_inter_vehicle_distance_m]   # the report's key metrics
    record: false                      # keep each run's bag (the metrics are computed from it either way)
    run_figures: true                  # each run's own trajectories.png / timeseries.png

Dotted paths: ``section.field``, ``environment.obstacles[0].radius_m``, ``initial.hand_offsets_ned[1]``,
``environment.current_ned[2]``, ``path.<parameter>``. Runs = grid points x random draws x repeats
(the same draws at every grid point). A distribution's parameters may be lists (one draw per element);
``relative: true`` adds the draw to the base value. Derive functions: ``polar_ned: [speed, direction_deg,
down]`` -> ``[speed cos(direction), speed sin(direction), down]`` (direction from north towards east),
``vector: [x, y, z]``, ``scale: [x, factor, offset]`` -> ``x * factor + offset`` (a scalar: slot lengths
from one TDMA cycle); their arguments are variable names or numbers.

Each run is keyed by a hash of its resolved scenario (with the content of its vehicle files), the
engine, whether its bag is kept, and the code version: the same run in a rerun has the same key,
and its folder is ``runs/<key[:12]>``. Two grid points that give the same scenario (a current of
0 m/s in every direction) are one mission, flown once, whose result both rows show.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import operator
import re
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import yaml

from fleet_scenario import scenario as scn

TOP_KEYS = ('name', 'description', 'base', 'set', 'grid', 'derive', 'random', 'repeat', 'success',
            'metrics', 'record', 'run_figures')
#: Scenario fields holding a file path: a campaign value is relative to the campaign file.
FILE_FIELDS = ('vehicles.model', 'vehicles.controller_model')
#: The report's key metrics when the file names none: (metric, 'low' or 'high' is bad).
DEFAULT_METRICS = {
    'formation_error_final_m': 'high', 'path_error_final_m': 'high', 'min_inter_vehicle_distance_m': 'low',
    'min_obstacle_clearance_m': 'low', 'max_angular_rate_rad_s': 'high', 'max_pitch_deg': 'high',
}
ENGINES = ('graph', 'core')
_OPS = {'>=': operator.ge, '<=': operator.le, '>': operator.gt, '<': operator.lt, '==': operator.eq}
_THRESHOLD_RE = re.compile(r'^\s*(>=|<=|==|>|<)\s*([-+0-9.eE]+|inf|-inf)\s*$')
_NAME_RE = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_STEP_RE = re.compile(r'^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$')


class CampaignError(ValueError):
    """An invalid campaign file or generated scenario; ``errors``: every problem, each naming where."""

    def __init__(self, errors):
        self.errors = [errors] if isinstance(errors, str) else list(errors)
        super().__init__(self.errors[0])


@dataclasses.dataclass(frozen=True)
class Threshold:
    metric: str
    op: str
    value: float

    def passes(self, x: Optional[float]) -> bool:
        return x is not None and math.isfinite(x) and _OPS[self.op](x, self.value)

    @property
    def bad_direction(self) -> str:
        """Which side is worse: 'low' for >= / >, 'high' for <= / <, 'high' for ==."""
        return 'low' if self.op in ('>=', '>') else 'high'

    def __str__(self) -> str:
        return f'{self.metric} {self.op} {self.value:g}'


@dataclasses.dataclass
class Run:
    index: int                    # position in the expansion (file order)
    key: str                      # sha256 hex of the resolved run
    varied: Dict[str, Any]        # field or variable -> the value of this run (as written / drawn)
    seed: int
    data: Optional[Dict[str, Any]]  # the scenario, vehicle files absolute; None if invalid
    problem: Optional[str] = None   # why the scenario is invalid (random.invalid: record)
    same_as: Optional[int] = None   # an earlier run with the same key (e.g. current 0 in every direction):
    #                                 flown once, its result is this run's too

    @property
    def run_id(self) -> str:
        return self.key[:12]


@dataclasses.dataclass
class Campaign:
    name: str
    description: str
    source: Optional[Path]
    engine: str
    runs: List[Run]
    axes: List[str]               # grid keys, in nesting order
    random_fields: List[str]
    thresholds: List[Threshold]
    metrics: Dict[str, str]       # key metric -> 'low' / 'high' is bad
    record: bool
    run_figures: bool
    code_version: str


# ------------------------------------------------------------------ dotted paths
def parse_path(dotted: str) -> List[Any]:
    """'environment.obstacles[0].radius_m' -> ['environment', 'obstacles', 0, 'radius_m']."""
    steps: List[Any] = []
    for part in str(dotted).split('.'):
        match = _STEP_RE.match(part)
        if not match:
            raise CampaignError(f'{dotted}: not a dotted field path')
        steps.append(match.group(1))
        steps.extend(int(k) for k in re.findall(r'\[(\d+)\]', match.group(2)))
    return steps


def is_scenario_field(dotted: str) -> bool:
    return parse_path(dotted)[0] in scn.SCHEMA


def check_field_path(dotted: str) -> None:
    """Raise CampaignError unless the path names a scenario field (or an element of one)."""
    steps = parse_path(dotted)
    spec: Any = scn.SCHEMA
    for k, step in enumerate(steps):
        if isinstance(spec, dict) and isinstance(step, str):
            if step not in spec:
                where = '.'.join(s for s in steps[:k] if isinstance(s, str)) or 'scenario'
                raise CampaignError(f'{dotted}: unknown scenario field {step!r} (in {where}: {", ".join(spec)})')
            spec = spec[step]
        elif isinstance(spec, scn.Field):
            rest = steps[k:]
            if spec.kind == 'path' and isinstance(step, str):
                return                                    # path parameters: checked with the scenario
            if spec.kind in ('vec3', 'vec3_list', 'str_list') and all(isinstance(s, int) for s in rest):
                return
            if spec.kind == 'obstacles' and isinstance(step, int):
                spec = dict(scn.OBSTACLE_FIELDS)
                continue
            raise CampaignError(f'{dotted}: {spec.kind} field has no part {step!r}')
        else:
            raise CampaignError(f'{dotted}: {step!r} does not name a field here')


def set_field(data: Dict[str, Any], dotted: str, value: Any) -> None:
    """Set a dotted path in a scenario mapping (sections created as needed; list elements must exist)."""
    steps = parse_path(dotted)
    node: Any = data
    for k, step in enumerate(steps[:-1]):
        nxt = steps[k + 1]
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                raise CampaignError(f'{dotted}: the base scenario has no element [{step}] here')
            node = node[step]
            continue
        if node.get(step) is None:
            if isinstance(nxt, int):
                raise CampaignError(f'{dotted}: the base scenario has no list {step!r} to index')
            node[step] = {}
        node = node[step]
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise CampaignError(f'{dotted}: the base scenario has no element [{last}]')
    elif not isinstance(node, dict):
        raise CampaignError(f'{dotted}: {last!r} is inside a value that is not a mapping')
    node[last] = copy.deepcopy(value)


def get_field(data: Mapping[str, Any], dotted: str, default: Any = None) -> Any:
    node: Any = data
    for step in parse_path(dotted):
        try:
            node = node[step]
        except (KeyError, IndexError, TypeError):
            return default
    return node


# ------------------------------------------------------------------ distributions and derived fields
def _numbers(where: str, value: Any) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CampaignError(f'{where}: expected a number or a list of numbers, got {value!r}') from None
    if not np.all(np.isfinite(arr)):
        raise CampaignError(f'{where}: must be finite, got {value!r}')
    return arr


def _as_value(arr: np.ndarray) -> Any:
    return float(arr) if arr.ndim == 0 else arr.tolist()


class Distribution:
    """One random field: ``draw(rng)`` -> a value for the scenario (floats, lists, or a choice)."""

    def __init__(self, where: str, spec: Any, base_value: Any):
        if not isinstance(spec, Mapping):
            raise CampaignError(f'{where}: expected {{uniform: ...}}, {{normal: ...}} or {{choice: [...]}}, '
                                f'got {spec!r}')
        kinds = [k for k in ('uniform', 'normal', 'choice') if k in spec]
        unknown = [k for k in spec if k not in ('uniform', 'normal', 'choice', 'relative')]
        if len(kinds) != 1 or unknown:
            raise CampaignError(f'{where}: give exactly one of uniform, normal, choice (and optionally '
                                f'relative: true), got {sorted(spec)}')
        self.kind, params = kinds[0], spec[kinds[0]]
        self.relative = spec.get('relative', False)
        if not isinstance(self.relative, bool):
            raise CampaignError(f'{where}.relative: expected true or false, got {self.relative!r}')
        if self.kind == 'choice':
            if not isinstance(params, list) or not params:
                raise CampaignError(f'{where}.choice: expected a non-empty list of values, got {params!r}')
            if self.relative:
                raise CampaignError(f'{where}: relative does not apply to choice')
            self.values = params
            return
        needs_base = self.relative or (self.kind == 'normal' and isinstance(params, Mapping)
                                       and 'mean' not in params)
        if needs_base and base_value is None:
            raise CampaignError(f'{where}: needs the base scenario\'s value, and it has none')
        self.base = _numbers(f'{where} (the base value)', base_value) if needs_base else None
        if self.kind == 'normal' and isinstance(params, Mapping) and 'mean' not in params:
            # no mean: around the base value (a draw added to it, when relative, has mean 0)
            params = {'mean': 0.0 if self.relative else self.base.tolist(), **params}
        names = ('low', 'high') if self.kind == 'uniform' else ('mean', 'std')
        self.a, self.b = self._pair(f'{where}.{self.kind}', params, names)
        if self.kind == 'uniform' and np.any(self.b < self.a):
            raise CampaignError(f'{where}.uniform: high must be >= low, got {params!r}')
        if self.kind == 'normal' and np.any(self.b < 0):
            raise CampaignError(f'{where}.normal: std must be >= 0, got {params!r}')
        shapes = [self.a.shape, self.b.shape] + ([self.base.shape] if self.relative else [])
        try:
            self.shape = np.broadcast_shapes(*shapes)
        except ValueError:
            raise CampaignError(f'{where}: the shapes of the parameters (and the base value) do not match') from None

    @staticmethod
    def _pair(where: str, params: Any, names: Tuple[str, str]) -> Tuple[np.ndarray, np.ndarray]:
        if isinstance(params, Mapping):
            missing = [n for n in names if n not in params]
            extra = [k for k in params if k not in names]
            if missing or extra:
                raise CampaignError(f'{where}: expected keys {list(names)}, got {sorted(params)}')
            params = [params[names[0]], params[names[1]]]
        if not isinstance(params, (list, tuple)) or len(params) != 2:
            raise CampaignError(f'{where}: expected [{names[0]}, {names[1]}] or {{{names[0]}: .., {names[1]}: ..}}, '
                                f'got {params!r}')
        return _numbers(f'{where}.{names[0]}', params[0]), _numbers(f'{where}.{names[1]}', params[1])

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == 'choice':
            return copy.deepcopy(self.values[int(rng.integers(len(self.values)))])
        if self.kind == 'uniform':
            x = rng.uniform(np.broadcast_to(self.a, self.shape), np.broadcast_to(self.b, self.shape))
        else:
            x = rng.normal(np.broadcast_to(self.a, self.shape), np.broadcast_to(self.b, self.shape))
        if self.relative:
            x = self.base + x
        return _as_value(np.asarray(x, dtype=float))


#: The derive functions (each takes 3 arguments; the module docstring says what they give).
DERIVE_FUNCTIONS = ('polar_ned', 'vector', 'scale')


def _derive_function(where: str, spec: Any):
    """(function name, argument list) of a derive entry."""
    if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in DERIVE_FUNCTIONS:
        raise CampaignError(f'{where}: expected {{polar_ned: [speed, direction_deg, down]}}, '
                            f'{{vector: [x, y, z]}} or {{scale: [x, factor, offset]}}, got {spec!r}')
    name, args = next(iter(spec.items()))
    if not isinstance(args, list) or len(args) != 3:
        raise CampaignError(f'{where}.{name}: expected 3 arguments (variable names or numbers), got {args!r}')
    return name, args


def _derive(where: str, spec: Tuple[str, list], variables: Mapping[str, Any]):
    name, args = spec
    values = []
    for arg in args:
        value = variables[arg] if isinstance(arg, str) else arg
        values.append(float(_numbers(f'{where}: {arg}', value)))
    if name == 'polar_ned':
        speed, direction = values[0], math.radians(values[1])
        # rounded to 1e-12 so that 90 deg gives an exact 0 north (not 6e-17); + 0.0 makes -0.0 a 0.0
        return [round(speed * math.cos(direction), 12) + 0.0, round(speed * math.sin(direction), 12) + 0.0,
                values[2]]
    if name == 'scale':
        # rounded to 1e-12 so that 0.1 * 2 + 0.1 gives 0.3, not 0.30000000000000004
        return round(values[0] * values[1] + values[2], 12) + 0.0
    return values


# ------------------------------------------------------------------ the file's sections
def _mapping(where: str, value: Any, allow_none: bool = True) -> Dict[str, Any]:
    if value is None and allow_none:
        return {}
    if not isinstance(value, Mapping):
        raise CampaignError(f'{where}: expected a mapping, got {value!r}')
    return dict(value)


def _int(where: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise CampaignError(f'{where}: expected an integer in [{low}, {high}], got {value!r}')
    return value


def _resolve_file_fields(data: Dict[str, Any], folder: Path, fields: Sequence[str]) -> None:
    """Make the vehicle file paths among ``fields`` absolute, relative to ``folder``."""
    for dotted in fields:
        value = get_field(data, dotted)
        if isinstance(value, str) and not Path(value).is_absolute():
            set_field(data, dotted, str((folder / value).resolve()))


def _base(value: Any, source: Optional[Path]) -> Tuple[Dict[str, Any], Optional[Path]]:
    """The base scenario as a mapping (vehicle files absolute) and the file it came from."""
    folder = source.parent if source is not None else Path.cwd()
    if isinstance(value, str):
        path = (folder / value).resolve()
        try:
            data = yaml.safe_load(path.read_text())
        except OSError as err:
            raise CampaignError(f'base: cannot read {value!r} ({path}): {err.strerror}') from None
        except yaml.YAMLError as err:
            raise CampaignError(f'base: {path} is not valid YAML: {err}') from None
        data = _mapping(f'base ({path})', data, allow_none=False)
        _resolve_file_fields(data, path.parent, FILE_FIELDS)
        return data, path
    if isinstance(value, Mapping):
        data = copy.deepcopy(dict(value))
        _resolve_file_fields(data, folder, FILE_FIELDS)
        return data, source
    raise CampaignError(f'base: expected a scenario file path or an inline scenario mapping, got {value!r}')


def _apply(where: str, data: Dict[str, Any], dotted: str, value: Any, folder: Path) -> None:
    if dotted in FILE_FIELDS and isinstance(value, str) and not Path(value).is_absolute():
        value = str((folder / value).resolve())
    try:
        set_field(data, dotted, value)
    except CampaignError as err:
        raise CampaignError(f'{where}.{err}') from None


def _grid(value: Any) -> List[Tuple[str, list]]:
    axes = []
    for key, values in _mapping('grid', value).items():
        if not isinstance(values, list) or not values:
            raise CampaignError(f'grid.{key}: expected a non-empty list of values, got {values!r}')
        axes.append((str(key), values))
    return axes


def _thresholds(value: Any) -> List[Threshold]:
    out = []
    for metric, text in _mapping('success', value).items():
        match = _THRESHOLD_RE.match(str(text))
        if not match:
            raise CampaignError(f'success.{metric}: expected "OP NUMBER" with OP one of >=, <=, >, <, ==, '
                                f'got {text!r}')
        out.append(Threshold(str(metric), match.group(1), float(match.group(2))))
    return out


def _key_metrics(value: Any, thresholds: List[Threshold]) -> Dict[str, str]:
    if value is None:
        metrics = dict(DEFAULT_METRICS)
    elif isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        metrics = {v: DEFAULT_METRICS.get(v, 'high') for v in value}
    else:
        raise CampaignError(f'metrics: expected a non-empty list of metric names, got {value!r}')
    for t in thresholds:           # a threshold says which side is bad, and its metric is a key one
        metrics[t.metric] = t.bad_direction
    return metrics


@dataclasses.dataclass
class _Random:
    seed: int
    runs: int
    invalid: str
    fields: Dict[str, Distribution]


def _random(value: Any, base: scn.Scenario) -> Optional[_Random]:
    if value is None:
        return None
    spec = _mapping('random', value)
    unknown = [k for k in spec if k not in ('seed', 'runs', 'invalid', 'fields')]
    if unknown:
        raise CampaignError(f'random.{unknown[0]}: unknown key (allowed: seed, runs, invalid, fields)')
    seed = _int('random.seed', spec.get('seed', 0), 0, 2**32 - 1)
    runs = _int('random.runs', spec.get('runs'), 1, 1_000_000)
    invalid = spec.get('invalid', 'stop')
    if invalid not in ('stop', 'record'):
        raise CampaignError(f"random.invalid: expected 'stop' or 'record', got {invalid!r}")
    fields = {}
    for key, dist in _mapping('random.fields', spec.get('fields'), allow_none=False).items():
        base_value = get_field(base.data, key) if is_scenario_field(key) else None
        fields[str(key)] = Distribution(f'random.fields.{key}', dist, base_value)
    if not fields:
        raise CampaignError('random.fields: no field to draw')
    return _Random(seed, runs, invalid, fields)


def _repeat_seeds(value: Any) -> Optional[List[int]]:
    """The per-mission seeds of ``repeat`` (distinct draws), or None."""
    if value is None:
        return None
    if isinstance(value, int) and not isinstance(value, bool):
        value = {'runs': value}
    spec = _mapping('repeat', value)
    unknown = [k for k in spec if k not in ('runs', 'seed')]
    if unknown:
        raise CampaignError(f'repeat.{unknown[0]}: unknown key (allowed: runs, seed)')
    runs = _int('repeat.runs', spec.get('runs'), 1, 100_000)
    rng = np.random.default_rng(_int('repeat.seed', spec.get('seed', 0), 0, 2**32 - 1))
    seeds: List[int] = []
    while len(seeds) < runs:                   # distinct: two equal seeds would be the same run
        s = int(rng.integers(0, 2**31 - 1))
        if s not in seeds:
            seeds.append(s)
    return seeds


# ------------------------------------------------------------------ expansion, validation, keys
def _check_names(axes, rnd: Optional[_Random], derive: Dict[str, Tuple[str, list]], repeat: bool) -> None:
    """Fields must be scenario fields; variables must feed a derive; derive arguments must exist."""
    keys = [k for k, _ in axes] + (list(rnd.fields) if rnd else [])
    duplicated = sorted({k for k in keys if keys.count(k) > 1})
    if duplicated:
        raise CampaignError(f'{duplicated[0]}: varied both in grid and in random')
    variables = [k for k in keys if not is_scenario_field(k)]
    used = {a for _, args in derive.values() for a in args if isinstance(a, str)}
    for key in keys:
        section = 'grid' if key in dict(axes) else 'random.fields'
        if is_scenario_field(key):
            try:
                check_field_path(key)
            except CampaignError as err:
                raise CampaignError(f'{section}.{err}') from None
        elif key not in used:
            raise CampaignError(f'{section}.{key}: not a scenario field (sections: {", ".join(scn.SCHEMA)}) '
                                'and no derive entry uses it as a variable')
    for field, (_, args) in derive.items():
        try:
            check_field_path(field)
        except CampaignError as err:
            raise CampaignError(f'derive.{err}') from None
        if field in keys:
            raise CampaignError(f'derive.{field}: also varied directly')
        for arg in args:
            if isinstance(arg, str) and arg not in variables:
                raise CampaignError(f'derive.{field}: {arg!r} is not a variable of grid or random.fields')
            if not isinstance(arg, (str, int, float)) or isinstance(arg, bool):
                raise CampaignError(f'derive.{field}: argument {arg!r} is neither a variable name nor a number')
    if repeat and 'seed' in keys:
        raise CampaignError('repeat: the seed is also varied in grid or random')


def _file_digest(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return f'missing:{path}'


def run_key(data: Mapping[str, Any], engine: str, record: bool, code_version: str) -> str:
    """sha256 of what decides a run's result: the scenario (vehicle files by their content, not
    their path), the engine, whether the bag is kept, and the code version."""
    resolved = copy.deepcopy(dict(data))
    for dotted in FILE_FIELDS:
        value = get_field(resolved, dotted)
        if isinstance(value, str):
            set_field(resolved, dotted, {'sha256': _file_digest(value)})
    text = json.dumps({'scenario': resolved, 'engine': engine, 'record': record, 'code': code_version},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _points(axes, rnd: Optional[_Random], seeds: Optional[List[int]]):
    """Every run's varied values (before derive), in order: grid x draws x repeats."""
    draws: List[Dict[str, Any]] = [{}]
    if rnd is not None:
        rng = np.random.default_rng(rnd.seed)
        draws = [{key: dist.draw(rng) for key, dist in rnd.fields.items()} for _ in range(rnd.runs)]
    grid = itertools.product(*[values for _, values in axes]) if axes else [()]
    for point in grid:
        for draw in draws:
            for seed in (seeds if seeds is not None else [None]):
                varied = {key: copy.deepcopy(v) for (key, _), v in zip(axes, point)}
                varied.update(copy.deepcopy(draw))
                if seed is not None:
                    varied['seed'] = seed
                yield varied, draw


def _scenario_of(base: Dict[str, Any], varied: Dict[str, Any], derive, folder: Path) -> Dict[str, Any]:
    data = copy.deepcopy(base)
    for key, value in list(varied.items()):
        if is_scenario_field(key):
            _apply('run', data, key, value, folder)
    for field, spec in derive.items():
        value = _derive(f'derive.{field}', spec, varied)
        varied[field] = value
        _apply('derive', data, field, value, folder)
    return data


def _validate_run(data: Dict[str, Any], source: Optional[Path], engine: str) -> Optional[str]:
    """None if the run's scenario is valid, else 'field: problem' (the first one)."""
    try:
        scenario = scn.validate(data, source)
    except scn.ScenarioError as err:
        return err.errors[0]
    if engine == 'core' and scenario.data['simulation']['time_mode'] != 'lockstep':
        return 'simulation.time_mode: engine core runs lockstep missions only (the closed loop is the lockstep graph)'
    return None


def describe_varied(varied: Mapping[str, Any]) -> str:
    return ', '.join(f'{k}={json.dumps(v)}' for k, v in varied.items()) or 'the base scenario'


def _header(data: Dict[str, Any], engine: str) -> str:
    """The file's name, after checking its top-level keys and the engine."""
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise CampaignError(f'{unknown[0]}: unknown key (allowed: {", ".join(TOP_KEYS)})')
    if engine not in ENGINES:
        raise CampaignError(f'engine: {engine!r} is not one of {list(ENGINES)}')
    name = data.get('name')
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise CampaignError(f'name: expected a name of letters, digits and _ (starting with a letter), got {name!r}')
    for key in ('record', 'run_figures'):
        if not isinstance(data.get(key, False), bool):
            raise CampaignError(f'{key}: expected true or false, got {data[key]!r}')
    return name


def _base_with_set(data: Dict[str, Any], source: Optional[Path], folder: Path):
    """(base mapping with the file's ``set`` applied, the file it came from, the validated base)."""
    base, base_source = _base(data.get('base'), source)
    for key, value in _mapping('set', data.get('set')).items():
        try:
            check_field_path(key)
        except CampaignError as err:
            raise CampaignError(f'set.{err}') from None
        _apply('set', base, key, value, folder)
    try:
        return base, base_source, scn.validate(copy.deepcopy(base), base_source)
    except scn.ScenarioError as err:
        raise CampaignError([f'base: {e}' for e in err.errors]) from None


def _runs(base, base_source, base_scenario, axes, rnd, seeds, derive, folder, engine, record, code_version):
    """Every run, validated and keyed; CampaignError lists every invalid one."""
    runs, problems, seen = [], [], {}
    record_invalid = rnd is not None and rnd.invalid == 'record'
    for index, (varied, _) in enumerate(_points(axes, rnd, seeds)):
        try:
            scenario_data = _scenario_of(base, varied, derive, folder)
        except CampaignError as err:
            raise CampaignError(f'run {index} ({describe_varied(varied)}): {err}') from None
        problem = _validate_run(scenario_data, base_source, engine)
        if problem is not None and not record_invalid:
            problems.append(f'run {index} ({describe_varied(varied)}): {problem}')
            continue
        key = run_key(scenario_data, engine, record, code_version)
        seed = scenario_data.get('seed', base_scenario.data['seed'])
        runs.append(Run(index, key, varied, seed, scenario_data if problem is None else None, problem,
                        same_as=seen.get(key)))
        seen.setdefault(key, index)
    if problems:
        raise CampaignError(problems)
    return runs


def build(data: Any, source: Optional[Path], engine: str = 'graph', code_version: str = '') -> Campaign:
    """The campaign of a parsed file: every run expanded, validated and keyed. Raises CampaignError
    (every invalid run, each 'run N (its varied values): field: problem')."""
    data = _mapping('campaign', data, allow_none=False)
    name = _header(data, engine)
    folder = source.parent if source is not None else Path.cwd()
    base, base_source, base_scenario = _base_with_set(data, source, folder)
    axes = _grid(data.get('grid'))
    derive = {str(k): _derive_function(f'derive.{k}', v) for k, v in _mapping('derive', data.get('derive')).items()}
    rnd = _random(data.get('random'), base_scenario)
    seeds = _repeat_seeds(data.get('repeat'))
    _check_names(axes, rnd, derive, seeds is not None)
    thresholds = _thresholds(data.get('success'))
    record, run_figures = data.get('record', False), data.get('run_figures', True)
    runs = _runs(base, base_source, base_scenario, axes, rnd, seeds, derive, folder, engine, record, code_version)
    return Campaign(name, str(data.get('description', '')), source, engine, runs, [k for k, _ in axes],
                    list(rnd.fields) if rnd else [], thresholds, _key_metrics(data.get('metrics'), thresholds),
                    record, run_figures, code_version)


def load(path, engine: str = 'graph', code_version: str = '') -> Campaign:
    path = Path(path)
    return build(scn.read_yaml_file(path, 'campaign', CampaignError), path.resolve(), engine, code_version)
