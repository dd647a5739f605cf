"""The scenario schema, field by field: every field of fleet_scenario.scenario.SCHEMA (walked
programmatically, plus OBSTACLE_FIELDS and the spiral path's parameters) given a wrong type,
a value below / above its range, null, left out when required, and an unknown extra key in
every section; each must raise ScenarioError naming the field. Cross-field rules (offsets
summing to zero, duplicate names, an obstacle over the start) likewise; one CLI-level check
that an invalid scenario exits 2 and starts nothing (the CLI table is in test_mission.py)."""
import copy
import dataclasses
import math
import subprocess

import numpy as np
import pytest
import yaml

from harness import REPO

from fleet_scenario import scenario as scn

PAPER = REPO / 'config' / 'scenarios' / 'paper_spiral.yaml'
MODEL = REPO / 'config' / 'vehicles' / 'lauv_nominal.yaml'


def base_data():
    data = yaml.safe_load(PAPER.read_text())
    data['vehicles']['model'] = str(MODEL)
    return data


def walk(schema, prefix=()):
    """(dotted path tuple, Field) for every leaf of a schema mapping."""
    for key, spec in schema.items():
        if isinstance(spec, dict):
            yield from walk(spec, prefix + (key,))
        else:
            yield prefix + (key,), spec


def sections(schema, prefix=()):
    """Dotted path tuples of every section (mapping) of a schema, the root included."""
    yield prefix
    for key, spec in schema.items():
        if isinstance(spec, dict):
            yield from sections(spec, prefix + (key,))


LEAVES = list(walk(scn.SCHEMA))
OBSTACLE = ('environment', 'obstacles', 0)
OBSTACLE_LEAVES = [(OBSTACLE + (key,), spec) for key, spec in scn.OBSTACLE_FIELDS.items()]
ALL_LEAVES = LEAVES + OBSTACLE_LEAVES


def dotted(path):
    text = ''
    for part in path:
        text += f'[{part}]' if isinstance(part, int) else (f'.{part}' if text else part)
    return text


def with_value(data, path, value):
    node = data
    for part in path[:-1]:
        if isinstance(part, int):
            node = node[part]
        else:
            if node.get(part) is None:
                node[part] = {}
            node = node[part]
    if value is DELETE:
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    return data


DELETE = object()


def expect_error(data, field):
    with pytest.raises(scn.ScenarioError) as err:
        scn.validate(data, PAPER)
    message = str(err.value)
    assert message.startswith(field) and message[len(field):len(field) + 1] in (':', '['), \
        f'{message!r} does not name {field!r}'
    return message


# One wrong-typed value per kind (each of them wrong for that kind and only that kind).
WRONG_TYPES = {
    'float': ['fast', True, [1.0], {'value': 1.0}],
    'int': ['three', 2.5, True, [1]],
    'bool': ['yes', 1, 0.0],
    'str': [42, ['a'], True],
    'choice': ['no-such-choice', 3, ['moments']],
    'vec3': ['north', [1.0, 2.0], [1.0, 2.0, 3.0, 4.0], [1.0, 'x', 3.0], [1.0, math.nan, 0.0], [True, 0, 0]],
    'vec3_list': ['x', [], [[1.0, 2.0]], [[1.0, 2.0, 'z']] * 3],
    'str_list': ['auv0', [1, 2, 3], [['auv0']]],
    'obstacles': ['cylinder', {'id': 'x'}, 5],
    'path': ['spiral', [1, 2], 5.0],
    'pattern': ['grid', [1, 2], 5.0, True],
}


def test_the_walk_covers_every_field_and_kind():
    kinds = {spec.kind for _, spec in ALL_LEAVES}
    assert kinds <= set(WRONG_TYPES), kinds - set(WRONG_TYPES)
    names = {dotted(path) for path, _ in LEAVES}
    # a few fields named in the docs, to be sure the walk reaches nested sections
    assert {'vehicles.count', 'supervisor.gains.lambda_p1', 'supervisor.obstacle_avoidance.cone_profile',
            'controller.observer.max_accel_mps2', 'mission.duration_s', 'path'} <= names
    assert len(ALL_LEAVES) == sum(1 for _ in walk(scn.SCHEMA)) + len(scn.OBSTACLE_FIELDS)


def test_the_base_scenario_is_valid():
    sc = scn.validate(base_data(), PAPER)
    assert sc.vehicle_names == ['auv0', 'auv1', 'auv2']


@pytest.mark.parametrize('path,spec', ALL_LEAVES, ids=[dotted(p) for p, _ in ALL_LEAVES])
def test_wrong_type_is_refused_naming_the_field(path, spec):
    field = dotted(path)
    for value in WRONG_TYPES[spec.kind]:
        message = expect_error(with_value(base_data(), path, copy.deepcopy(value)), field)
        assert message


def _numeric_out_of_range(spec):
    """Values just outside [low, high] (and far outside), in the field's own type."""
    if spec.kind == 'int':
        return [spec.low - 1, spec.high + 1, spec.low - 10**9, spec.high + 10**9]
    span = max(abs(spec.high - spec.low), 1.0)
    return [spec.low - 1e-6 * span, spec.high + 1e-6 * span, spec.low - 1e6 * span, spec.high + 1e6 * span,
            math.inf, -math.inf, math.nan]


RANGED = [(p, s) for p, s in ALL_LEAVES if s.low is not None]


@pytest.mark.parametrize('path,spec', RANGED, ids=[dotted(p) for p, _ in RANGED])
def test_out_of_range_is_refused_and_the_bounds_accepted(path, spec):
    field = dotted(path)
    if spec.kind == 'vec3':      # a magnitude limit: above it is out of range, any direction
        for value in ([spec.high * 1.001, 0.0, 0.0], [0.0, 0.0, -spec.high * 10], [spec.high] * 3):
            assert 'exceeds' in expect_error(with_value(base_data(), path, value), field)
        return
    for value in _numeric_out_of_range(spec):
        expect_error(with_value(base_data(), path, value), field)
    # The bounds themselves are inside the range: they never fail on this field.
    for value in (spec.low, spec.high):
        value = int(value) if spec.kind == 'int' else float(value)
        try:
            scn.validate(with_value(base_data(), path, value), PAPER)
        except scn.ScenarioError as err:
            assert not str(err).startswith(field + ':') or 'outside' not in str(err), err


REQUIRED = [(p, s) for p, s in ALL_LEAVES if s.default is scn.REQUIRED]
OPTIONAL = [(p, s) for p, s in ALL_LEAVES if s.default not in (scn.REQUIRED, scn.COMPUTED)]
COMPUTED = [dotted(p) for p, s in ALL_LEAVES if s.default is scn.COMPUTED]


@pytest.mark.parametrize('path,spec', REQUIRED, ids=[dotted(p) for p, _ in REQUIRED])
def test_missing_required_field_is_refused_naming_it(path, spec):
    message = expect_error(with_value(base_data(), path, DELETE), dotted(path))
    assert 'required' in message


@pytest.mark.parametrize('path,spec', OPTIONAL, ids=[dotted(p) for p, _ in OPTIONAL])
def test_missing_optional_field_takes_its_default(path, spec):
    data = with_value(base_data(), path, DELETE)
    sc = scn.validate(data, PAPER)
    node = sc.data
    for part in path:
        node = node[part]
    assert node == spec.default


@pytest.mark.parametrize('path,spec', ALL_LEAVES, ids=[dotted(p) for p, _ in ALL_LEAVES])
def test_null_is_refused_unless_nullable(path, spec):
    data = with_value(base_data(), path, None)
    if spec.nullable:
        sc = scn.validate(data, PAPER)
        node = sc.data
        for part in path:
            node = node[part]
        assert node is None
    else:
        expect_error(data, dotted(path))


SECTIONS = list(sections(scn.SCHEMA)) + [OBSTACLE]


@pytest.mark.parametrize('section', SECTIONS, ids=[dotted(s) or '<root>' for s in SECTIONS])
def test_unknown_key_in_every_section_is_refused_naming_it(section):
    path = section + ('no_such_field',)
    message = expect_error(with_value(base_data(), path, 1.0), dotted(path))
    assert 'unknown field' in message


@pytest.mark.parametrize('section', [s for s in SECTIONS if s], ids=[dotted(s) for s in SECTIONS if s])
def test_a_section_that_is_not_a_mapping_is_refused_naming_it(section):
    expect_error(with_value(base_data(), section, [1, 2, 3]), dotted(section))


def test_spiral_path_parameters_are_checked_naming_them():
    from nsb_controller.paths import path_from_config
    spiral = type(path_from_config(base_data()['path']))
    names = [f.name for f in dataclasses.fields(spiral)]
    assert set(base_data()['path']) - {'type'} <= set(names)
    for name in names:
        expect_error(with_value(base_data(), ('path', name), 'not-a-number'), f'path.{name}')
    expect_error(with_value(base_data(), ('path', 'no_such_parameter'), 1.0), 'path.no_such_parameter')
    expect_error(with_value(base_data(), ('path', 'type'), 'spline'), 'path.type')
    expect_error(with_value(base_data(), ('path', 'length'), 0.0), 'path.length')


# ---------------------------------------------------------------------------------------------- cross-field rules
@pytest.mark.parametrize('offsets', [
    [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, 0.0]],
    [[1e-3, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]],
    [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, 10.0]],
])
def test_offsets_not_summing_to_zero_are_refused(offsets):
    assert 'sum to zero' in expect_error(with_value(base_data(), ('formation', 'offsets_path'), offsets),
                                         'formation.offsets_path')


def test_duplicate_slots_and_count_mismatches_are_refused():
    expect_error(with_value(base_data(), ('formation', 'offsets_path'),
                            [[0.0, 5.0, 0.0], [0.0, 5.0, 0.0], [0.0, -10.0, 0.0]]), 'formation.offsets_path')
    expect_error(with_value(base_data(), ('formation', 'offsets_path'), [[0.0, 5.0, 0.0], [0.0, -5.0, 0.0]]),
                 'formation.offsets_path')
    expect_error(with_value(base_data(), ('initial', 'hand_offsets_ned'), [[0.0, 5.0, 0.0]]),
                 'initial.hand_offsets_ned')


@pytest.mark.parametrize('names,field', [
    (['auv0', 'auv0', 'auv2'], 'vehicles.names'),
    (['a', 'b', 'a'], 'vehicles.names'),
    (['auv0', 'auv1'], 'vehicles.names'),
    (['auv0', 'auv1', '2fast'], 'vehicles.names[2]'),
    (['auv0', 'auv 1', 'auv2'], 'vehicles.names[1]'),
    (['auv0', '', 'auv2'], 'vehicles.names[1]'),
])
def test_bad_vehicle_names_are_refused(names, field):
    message = expect_error(with_value(base_data(), ('vehicles', 'names'), names), field)
    if 'auv0' in names and names.count('auv0') > 1:
        assert 'duplicate' in message


def test_distinct_valid_names_are_used():
    sc = scn.validate(with_value(base_data(), ('vehicles', 'names'), ['boat0', 'boat1', 'boat2']), PAPER)
    assert sc.vehicle_names == ['boat0', 'boat1', 'boat2']
    assert scn.simulator_parameters(sc)['vehicles'] == ['boat0', 'boat1', 'boat2']
    assert scn.supervisor_parameters(sc)['vehicles'] == ['boat0', 'boat1', 'boat2']


@pytest.mark.parametrize('position,radius', [
    ([-5.0, -115.0, 0.0], 5.0),     # over auv0's hand point
    ([-6.0, -85.0, 0.0], 0.5),      # over auv1's body origin only (1 m behind the hand)
    ([-5.0, -100.0, 0.0], 30.0),    # a big one covering the whole fleet
])
def test_obstacle_overlapping_the_start_is_refused(position, radius):
    obstacle = {'id': 'rock', 'position_ned': position, 'radius_m': radius, 'avoidance_radius_m': radius + 5}
    message = expect_error(with_value(base_data(), ('environment', 'obstacles'), [obstacle]),
                           'environment.obstacles[0]')
    assert 'overlaps the start' in message


def test_other_obstacle_rules():
    good = {'id': 'rock', 'position_ned': [200.0, 0.0, 0.0], 'radius_m': 5.0, 'avoidance_radius_m': 10.0}
    assert len(scn.validate(with_value(base_data(), ('environment', 'obstacles'), [good]), PAPER)
               .data['environment']['obstacles']) == 1
    expect_error(with_value(base_data(), ('environment', 'obstacles'), [good, dict(good)]),
                 'environment.obstacles[0].id')   # the first of the duplicates
    expect_error(with_value(base_data(), ('environment', 'obstacles'), [dict(good, id='')]),
                 'environment.obstacles[0].id')
    expect_error(with_value(base_data(), ('environment', 'obstacles'), [dict(good, avoidance_radius_m=4.0)]),
                 'environment.obstacles[0].avoidance_radius_m')


def test_rate_rules():
    expect_error(with_value(base_data(), ('simulation', 'state_rate_hz'), 30.0), 'simulation.state_rate_hz')
    expect_error(with_value(base_data(), ('supervisor', 'rate_hz'), 20.0), 'supervisor.rate_hz')


def test_controllers_per_process_needs_the_grouped_layout():
    data = with_value(base_data(), ('vehicles', 'controllers_per_process'), 3)
    expect_error(data, 'vehicles.controllers_per_process')
    for layout in ('per_node', 'single'):
        expect_error(with_value(copy.deepcopy(data), ('mission', 'process_layout'), layout),
                     'vehicles.controllers_per_process')
    grouped = scn.validate(with_value(data, ('mission', 'process_layout'), 'grouped'), PAPER)
    assert grouped.data['vehicles']['controllers_per_process'] == 3


def test_turning_in_process_delivery_off_needs_the_single_layout():
    data = with_value(base_data(), ('mission', 'in_process_delivery'), False)
    for layout in ('per_node', 'grouped'):
        expect_error(with_value(copy.deepcopy(data), ('mission', 'process_layout'), layout),
                     'mission.in_process_delivery')
    single = scn.validate(with_value(data, ('mission', 'process_layout'), 'single'), PAPER)
    assert single.data['mission']['in_process_delivery'] is False
    assert scn.validate(base_data(), PAPER).data['mission']['in_process_delivery'] is True


WAITS = (('supervisor', 'lockstep_wait_s'), ('controller', 'mu_wait_s'), ('simulation', 'lockstep_timeout_s'))


@pytest.mark.parametrize('waits, comms, time_mode, refused', [
    ((2.0, 3.0, 5.0), 'ideal', 'lockstep', None),                  # the defaults
    ((0.2, 0.35, 0.5), 'ideal', 'lockstep', None),
    ((3.0, 3.0, 5.0), 'ideal', 'lockstep', 'controller.mu_wait_s'),      # equal is not longer
    ((2.0, 3.0, 2.5), 'ideal', 'lockstep', 'simulation.lockstep_timeout_s'),
    ((6.0, 3.0, 5.0), 'ideal', 'lockstep', 'controller.mu_wait_s'),
    ((6.0, 3.0, 5.0), 'acoustic', 'lockstep', None),               # the link sends mu, not the supervisor
    ((2.0, 3.0, 2.5), 'acoustic', 'lockstep', 'simulation.lockstep_timeout_s'),
    ((6.0, 3.0, 1.0), 'ideal', 'realtime', None),                  # nothing waits in real time
])
def test_each_lockstep_wait_is_longer_than_the_one_it_waits_on(waits, comms, time_mode, refused):
    data = with_value(base_data(), ('simulation', 'time_mode'), time_mode)
    if comms == 'acoustic':
        data = yaml.safe_load((PAPER.parent / 'paper_spiral_acoustic.yaml').read_text())
        data['vehicles']['model'] = base_data()['vehicles']['model']
    for path, value in zip(WAITS, waits):
        data = with_value(data, path, value)
    if refused is None:
        scn.validate(data, PAPER)
    else:
        assert 'must be longer than' in expect_error(data, refused)


@pytest.mark.parametrize('overrides, field, value', [
    ({'mission.process_layout': 'single'}, ('mission', 'process_layout'), 'single'),
    ({'mission.record_profile': 'states'}, ('mission', 'record_profile'), 'states'),
    ({'supervisor.gains.lambda_p1': 0.25}, ('supervisor', 'gains', 'lambda_p1'), 0.25),
])
def test_load_sets_overrides_before_it_validates(tmp_path, overrides, field, value):
    path = tmp_path / 'paper.yaml'
    path.write_text(yaml.safe_dump(base_data()))
    data = scn.load(path, overrides).data
    for key in field:
        data = data[key]
    assert data == value


@pytest.mark.parametrize('overrides, field', [
    ({'mission.process_layout': 'threads'}, 'mission.process_layout'),
    ({'mission.record_profile': 'everything'}, 'mission.record_profile'),
])
def test_an_override_is_checked_as_the_field_is(tmp_path, overrides, field):
    path = tmp_path / 'paper.yaml'
    path.write_text(yaml.safe_dump(base_data()))
    with pytest.raises(scn.ScenarioError, match=field.replace('.', r'\.')):
        scn.load(path, overrides)


def test_missing_model_file_is_refused():
    expect_error(with_value(base_data(), ('vehicles', 'model'), str(REPO / 'no' / 'such.yaml')), 'vehicles.model')
    expect_error(with_value(base_data(), ('vehicles', 'controller_model'), 'nowhere.yaml'),
                 'vehicles.controller_model')


def test_a_scenario_that_is_not_a_mapping_is_refused():
    for data in (None, [], 'paper_spiral', 3):
        with pytest.raises(scn.ScenarioError):
            scn.validate(data, PAPER)


# ---------------------------------------------------------------------------------------------- generated slots
PATTERN = ('formation', 'pattern')
PATTERN_LEAVES = [(PATTERN + (key,), spec) for key, spec in scn.PATTERN_FIELDS.items()]


def pattern_data(**pattern):
    """The paper scenario with its slots and start generated: formation.pattern, no offsets lists."""
    data = base_data()
    del data['formation']['offsets_path'], data['initial']['hand_offsets_ned']
    data['formation']['pattern'] = {'type': 'grid', 'spacing_m': 12.0, **pattern}
    return data


def test_computed_fields_are_the_slot_and_start_lists():
    assert sorted(COMPUTED) == ['formation.offsets_path', 'initial.hand_offsets_ned']
    assert {spec.kind for _, spec in PATTERN_LEAVES} <= set(WRONG_TYPES)


@pytest.mark.parametrize('path,spec', PATTERN_LEAVES, ids=[dotted(p) for p, _ in PATTERN_LEAVES])
def test_a_pattern_field_of_the_wrong_type_or_range_is_refused_naming_it(path, spec):
    for value in WRONG_TYPES[spec.kind]:
        expect_error(with_value(pattern_data(), path, copy.deepcopy(value)), dotted(path))
    if spec.low is not None:
        for value in _numeric_out_of_range(spec):
            expect_error(with_value(pattern_data(), path, value), dotted(path))
    if spec.default is scn.REQUIRED:
        assert 'required' in expect_error(with_value(pattern_data(), path, DELETE), dotted(path))
    else:
        assert scn.validate(with_value(pattern_data(), path, DELETE), PAPER).data['formation']['pattern'][path[-1]] \
            == spec.default


def test_an_unknown_pattern_field_is_refused_naming_it():
    assert 'unknown field' in expect_error(pattern_data(rows=3), 'formation.pattern.rows')


@pytest.mark.parametrize('kind,columns,count', [('grid', None, 3), ('grid', 2, 3), ('grid', 4, 17),
                                                ('line_abreast', None, 7)])
def test_a_pattern_gives_the_slots_and_the_start(kind, columns, count):
    from fleet_scenario import formation
    data = pattern_data(type=kind, **({'columns': columns} if columns else {}))
    data['vehicles']['count'] = count
    data['environment']['obstacles'] = []
    data['initial']['heading_deg'] = 90.0
    sc = scn.validate(data, PAPER)
    slots = formation.pattern_slots(kind, count, 12.0, columns)
    assert sc.data['formation']['offsets_path'] == slots.tolist() and sc.n == count
    # the hand points start in their slots, the formation frame turned to the heading (east)
    start = np.asarray(sc.data['initial']['hand_offsets_ned'])
    np.testing.assert_allclose(start, np.column_stack((-slots[:, 1], slots[:, 0], slots[:, 2])), atol=1e-12)
    assert scn.supervisor_parameters(sc)['formation.offsets_path'] == slots.ravel().tolist()


def test_left_out_start_follows_explicit_slots_too():
    data = base_data()
    del data['initial']['hand_offsets_ned']
    sc = scn.validate(data, PAPER)
    assert sc.data['initial']['hand_offsets_ned'] == data['formation']['offsets_path']      # heading 0


def test_slot_rules_with_a_pattern():
    assert 'not both' in expect_error(with_value(pattern_data(), ('formation', 'offsets_path'),
                                                 [[0.0, 10.0, 5.0], [0.0, -10.0, 5.0], [0.0, 0.0, -10.0]]),
                                      'formation.pattern')
    neither = pattern_data()
    del neither['formation']['pattern']
    assert 'formation.pattern' in expect_error(neither, 'formation.offsets_path')
    assert 'd_colav_m' in expect_error(pattern_data(spacing_m=10.0), 'formation.pattern.spacing_m')
    assert 'only a grid' in expect_error(pattern_data(type='line_abreast', columns=3),
                                         'formation.pattern.columns')
    # an explicit start must still have one entry per vehicle
    expect_error(with_value(pattern_data(), ('initial', 'hand_offsets_ned'), [[0.0, 0.0, 0.0]]),
                 'initial.hand_offsets_ned')


def test_a_fleet_of_the_largest_count_is_valid():
    data = pattern_data(columns=25)
    data['vehicles']['count'] = scn.MAX_VEHICLES
    data['environment']['obstacles'] = []
    assert scn.validate(data, PAPER).n == scn.MAX_VEHICLES == scn.SCHEMA['vehicles']['count'].high


# ---------------------------------------------------------------------------------------------- CLI
@pytest.mark.ros
def test_cli_invalid_scenario_exits_2_and_starts_nothing(tmp_path):
    from fleet_mission.processes import find_executable
    data = with_value(base_data(), ('supervisor', 'gains', 'lambda_x'), 1.0)   # unknown key, deep
    scenario = tmp_path / 'bad.yaml'
    scenario.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / 'run'
    before = {p.name for p in tmp_path.iterdir()}
    result = subprocess.run([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario),
                             '--out', str(out)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'invalid scenario: supervisor.gains.lambda_x' in result.stderr, result.stderr
    assert not out.exists(), 'an invalid scenario must not start anything'
    assert {p.name for p in tmp_path.iterdir()} == before


# ---------------------------------------------------------------------------------------------- every error
def several_errors():
    """Four independent problems (two field errors, one in an obstacle, one cross-field rule)
    and one rule that cannot be checked because its field is already wrong."""
    data = base_data()
    data['vehicles']['count'] = 'three'                              # wrong type
    data['supervisor']['gains']['lambda_p2'] = -1.0                   # out of range
    data['environment']['obstacles'][0]['radius_m'] = 'big'           # wrong type, in a list item
    data['simulation']['state_rate_hz'] = 30.0                        # 100 / 30 is not whole
    data['formation']['offsets_path'] = [[0.0, 1.0, 0.0]]             # cannot be counted: count is wrong
    return data


# the fields in schema order, then the cross-field rules in the order they are checked
EXPECTED_FIELDS = ['vehicles.count', 'environment.obstacles[0].radius_m', 'supervisor.gains.lambda_p2',
                   'formation.offsets_path', 'simulation.state_rate_hz']


def test_every_problem_is_listed_the_first_one_is_the_message():
    with pytest.raises(scn.ScenarioError) as err:
        scn.validate(several_errors(), PAPER)
    fields = [e.partition(': ')[0] for e in err.value.errors]
    assert fields == EXPECTED_FIELDS, err.value.errors
    assert 'sum to zero' in err.value.errors[3]           # checked without the count, which is unknown
    assert str(err.value) == err.value.errors[0]


def test_a_rule_whose_field_is_wrong_is_not_reported_twice():
    data = base_data()
    data['simulation']['physics_rate_hz'] = 'fast'
    with pytest.raises(scn.ScenarioError) as err:
        scn.validate(data, PAPER)
    assert err.value.errors == [e for e in err.value.errors if e.startswith('simulation.physics_rate_hz:')]
    assert len(err.value.errors) == 1


def test_validate_command_prints_every_problem(tmp_path, capsys):
    from fleet_mission import cli
    scenario = tmp_path / 'bad.yaml'
    scenario.write_text(yaml.safe_dump(several_errors(), sort_keys=False))
    assert cli.main(['validate', str(scenario)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 6, lines
    for line, field in zip(lines, EXPECTED_FIELDS):
        assert line.startswith(f'fleet_mission: invalid scenario: {field}: '), line
    assert lines[-1] == f'fleet_mission: {scenario}: 5 problems'


def test_schema_lists_every_path_type_with_its_own_fields():
    from nsb_controller.paths import PATH_TYPES
    text = scn.describe_schema()
    for kind, cls in PATH_TYPES.items():
        assert kind in text
        block = text[text.index(f'path with type: {type_name(cls)}'):]
        fields = [f.name for f in dataclasses.fields(cls)]
        for line, name in zip(block.splitlines()[1:], fields):   # each field, in order, with a meaning
            assert line.split()[0] == f'path.{name}', (kind, line)
            meaning = line.split('. ', 1)[1]
            assert len(meaning) > len(name) + 5, line          # more than the name itself


def type_name(cls):
    from nsb_controller.paths import PATH_TYPES
    return next(k for k, c in PATH_TYPES.items() if c is cls)
