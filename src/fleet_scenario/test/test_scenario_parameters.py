"""The scenario -> node parameter mapping, checked against values written here.

Every scenario field gets a distinctive value, and the test says where it must land: which
node, which ROS parameter name, which value and type (a double parameter given an int would
make the node refuse its parameter file). Swapping two gains, renaming a parameter or
forgetting a field fails; so does a new scenario field that maps nowhere without saying so."""
import math
from pathlib import Path

import pytest
import yaml

from fleet_scenario import scenario as scn

REPO = Path(__file__).resolve().parents[3]
VEHICLES = REPO / 'config' / 'vehicles'
SUP, CTRL, SIM = 'supervisor', 'controller', 'simulator'

# A scenario in which every value is distinctive (no two fields share one).
SCENARIO = {
    'name': 'mapping', 'seed': 4242,
    'vehicles': {'count': 3, 'names': ['a0', 'b1', 'c2'], 'model': str(VEHICLES / 'lauv_vsim.yaml'),
                 'controller_model': str(VEHICLES / 'lauv_nominal.yaml'), 'actuation': 'fins',
                 'hand_length_m': 1.3, 'controllers_per_process': 2},
    'initial': {'barycenter_ned': [-5.0, -100.0, 18.0],
                'hand_offsets_ned': [[0.0, -15.0, -7.0], [0.0, 15.0, -7.0], [0.0, 0.0, 14.0]],
                'heading_deg': 90.0, 'surge_mps': 0.85},
    'environment': {'current_ned': [0.11, 0.22, 0.03], 'obstacles': [
        {'id': 'rock', 'position_ned': [300.0, 40.0, 0.0], 'velocity_ned': [0.0, -0.4, 0.0],
         'radius_m': 6.0, 'avoidance_radius_m': 16.0},
        {'id': 'buoy', 'position_ned': [-250.0, 10.0, 2.0], 'radius_m': 2.5, 'avoidance_radius_m': 9.5}]},
    'path': {'type': 'spiral', 'p0': [1.0, -41.0, 36.0], 'a': 42, 'b': 21.5, 'length': 110.0},
    'formation': {'offsets_path': [[0.0, 11.0, 4.0], [0.0, -11.0, 4.0], [0.0, 0.0, -8.0]]},
    'supervisor': {'rate_hz': 7.0, 'd_colav_m': 11.5, 'u_los_mps': 1.15, 'lookahead_m': 17.5, 'k_xi': 0.65,
                   'max_vertical_speed_mps': 0.21, 'state_timeout_s': 0.85, 'path_velocity': 'relative',
                   'lockstep_wait_s': 0.41, 'realtime_update_delay_s': 0.017, 'markers_rate_hz': 3.5,
                   'gains': {'lambda_p1': 0.51, 'lambda_d1': 1.42, 'lambda_p2': 0.26, 'lambda_d2': 0.52,
                             'v2_max': 0.27, 'lambda_p3': 0.53, 'lambda_i3': 0.0626},
                   'obstacle_avoidance': {'alpha_min_deg': 21.0, 'cone_profile': 'paper', 'blend_m': 2.5,
                                          'exit_margin_deg': 6.0, 'recovery_slope_rad_per_m': 0.13,
                                          'alpha_margin_deg': 2.7}},
    'controller': {'mu_timeout_s': 0.77, 'mu_wait_s': 0.44, 'state_timeout_s': 0.93, 'failsafe_thrust_n': 2.5,
                   'strict_sources': True,
                   'observer': {'enabled': True, 'time_constant_s': 1.7, 'max_accel_mps2': 0.23}},
    'simulation': {'time_mode': 'realtime', 'physics_rate_hz': 120.0, 'state_rate_hz': 8.0,
                   'lockstep_timeout_s': 1.7, 'obstacle_period_s': 0.7, 'startup_timeout_s': 45.0,
                   'recorder_max_lag_steps': 7},
    'navigation': {'mode': 'dead_reckoning', 'velocity_noise_mps': 0.011, 'velocity_scale_error': 0.0021,
                   'heading_bias_rad': -0.0031, 'heading_noise_rad': 0.0041, 'depth_noise_m': 0.051,
                   'attitude_noise_rad': 0.0061, 'rate_noise_radps': 0.0071, 'fix_period_s': 61.0,
                   'fix_accuracy_m': 2.1, 'fix_delay_s': 1.1, 'fix_blend_s': 3.1},
    'mission': {'duration_s': 123.05, 'end_xi': 250.0, 'record': False, 'wall_timeout_s': 900.0,
                'process_layout': 'grouped', 'record_profile': 'states'},
}

# Body origins: hand points minus h (1.3 m) along the heading (90 deg: east, +y).
BODY_NED = [-5.0, -116.3, 11.0, -5.0, -86.3, 11.0, -5.0, -101.3, 32.0]

# scenario field -> [(node, ROS parameter, expected value)]
MAPPING = {
    'vehicles.names': [(SUP, 'vehicles', ['a0', 'b1', 'c2']), (SIM, 'vehicles', ['a0', 'b1', 'c2'])],
    'vehicles.model': [(SIM, 'vehicle_model_file', str(VEHICLES / 'lauv_vsim.yaml'))],
    'vehicles.controller_model': [(CTRL, 'vehicle_model_file', str(VEHICLES / 'lauv_nominal.yaml'))],
    'vehicles.actuation': [(CTRL, 'actuation', 'fins'), (SIM, 'actuation', 'fins')],
    'vehicles.hand_length_m': [(SUP, 'hand_length_m', 1.3), (CTRL, 'hand_length_m', 1.3)],
    'initial.barycenter_ned': [(SIM, 'initial.position_ned', BODY_NED)],
    'initial.hand_offsets_ned': [(SIM, 'initial.position_ned', BODY_NED)],
    'initial.heading_deg': [(SIM, 'initial.euler_rad', [0.0, 0.0, math.pi / 2] * 3),
                            (SIM, 'initial.position_ned', BODY_NED)],
    'initial.surge_mps': [(SIM, 'initial.surge_mps', [0.85, 0.85, 0.85])],
    'environment.current_ned': [(SIM, 'current_ned', [0.11, 0.22, 0.03])],
    'environment.obstacles': [(SIM, 'obstacles.ids', ['rock', 'buoy']),
                              (SIM, 'obstacles.position_ned', [300.0, 40.0, 0.0, -250.0, 10.0, 2.0]),
                              (SIM, 'obstacles.velocity_ned', [0.0, -0.4, 0.0, 0.0, 0.0, 0.0]),
                              (SIM, 'obstacles.radius_m', [6.0, 2.5]),
                              (SIM, 'obstacles.avoidance_radius_m', [16.0, 9.5])],
    'path': [(SUP, 'path.type', 'spiral'), (SUP, 'path.p0', [1.0, -41.0, 36.0]), (SUP, 'path.a', 42.0),
             (SUP, 'path.b', 21.5), (SUP, 'path.length', 110.0)],
    'formation.offsets_path': [(SUP, 'formation.offsets_path', [0.0, 11.0, 4.0, 0.0, -11.0, 4.0, 0.0, 0.0, -8.0])],
    'supervisor.rate_hz': [(SUP, 'rate_hz', 7.0)],
    'supervisor.d_colav_m': [(SUP, 'd_colav_m', 11.5)],
    'supervisor.u_los_mps': [(SUP, 'u_los_mps', 1.15)],
    'supervisor.lookahead_m': [(SUP, 'lookahead_m', 17.5)],
    'supervisor.k_xi': [(SUP, 'k_xi', 0.65)],
    'supervisor.max_vertical_speed_mps': [(SUP, 'max_vertical_speed_mps', 0.21)],
    'supervisor.path_velocity': [(SUP, 'path_velocity', 'relative')],
    'supervisor.lockstep_wait_s': [(SUP, 'lockstep_wait_s', 0.41)],
    'supervisor.realtime_update_delay_s': [(SUP, 'realtime_update_delay_s', 0.017)],
    'supervisor.markers_rate_hz': [(SUP, 'markers_rate_hz', 3.5)],
    'supervisor.state_timeout_s': [(SUP, 'state_timeout_s', 0.85)],
    'supervisor.gains.lambda_p1': [(SUP, 'gains.lambda_p1', 0.51)],
    'supervisor.gains.lambda_d1': [(SUP, 'gains.lambda_d1', 1.42)],
    'supervisor.gains.lambda_p2': [(SUP, 'gains.lambda_p2', 0.26)],
    'supervisor.gains.lambda_d2': [(SUP, 'gains.lambda_d2', 0.52)],
    'supervisor.gains.v2_max': [(SUP, 'gains.v2_max', 0.27)],
    'supervisor.gains.lambda_p3': [(SUP, 'gains.lambda_p3', 0.53)],
    'supervisor.gains.lambda_i3': [(SUP, 'gains.lambda_i3', 0.0626)],
    'supervisor.obstacle_avoidance.alpha_min_deg': [(SUP, 'obstacle_avoidance.alpha_min_deg', 21.0)],
    'supervisor.obstacle_avoidance.cone_profile': [(SUP, 'obstacle_avoidance.cone_profile', 'paper')],
    'supervisor.obstacle_avoidance.blend_m': [(SUP, 'obstacle_avoidance.blend_m', 2.5)],
    'supervisor.obstacle_avoidance.exit_margin_deg': [(SUP, 'obstacle_avoidance.exit_margin_deg', 6.0)],
    'supervisor.obstacle_avoidance.recovery_slope_rad_per_m': [
        (SUP, 'obstacle_avoidance.recovery_slope_rad_per_m', 0.13)],
    'supervisor.obstacle_avoidance.alpha_margin_deg': [(SUP, 'obstacle_avoidance.alpha_margin_deg', 2.7)],
    'controller.mu_timeout_s': [(CTRL, 'mu_timeout_s', 0.77)],
    'controller.mu_wait_s': [(CTRL, 'mu_wait_s', 0.44)],
    'controller.state_timeout_s': [(CTRL, 'state_timeout_s', 0.93)],
    'controller.failsafe_thrust_n': [(CTRL, 'failsafe_thrust_n', 2.5)],
    'controller.strict_sources': [(CTRL, 'strict_sources', True)],
    'controller.observer.enabled': [(CTRL, 'observer.enabled', True)],
    'controller.observer.time_constant_s': [(CTRL, 'observer.time_constant_s', 1.7)],
    'controller.observer.max_accel_mps2': [(CTRL, 'observer.max_accel_mps2', 0.23)],
    'simulation.time_mode': [(CTRL, 'time_mode', 'realtime'), (SIM, 'time_mode', 'realtime'),
                             (SUP, 'time_mode', 'realtime')],
    'simulation.physics_rate_hz': [(SIM, 'physics_rate_hz', 120.0)],
    'simulation.state_rate_hz': [(SIM, 'state_rate_hz', 8.0)],
    'simulation.lockstep_timeout_s': [(SIM, 'lockstep_timeout_s', 1.7)],
    'simulation.obstacle_period_s': [(SIM, 'obstacle_period_s', 0.7)],
    'simulation.startup_timeout_s': [(SIM, 'startup_timeout_s', 45.0)],
    'simulation.recorder_max_lag_steps': [(SIM, 'recorder_max_lag_steps', 7)],
    # The last step: the duration rounded up to a whole state period (8 Hz: 0.125 s).
    'mission.duration_s': [(SIM, 'end_time_s', 123.125), (SUP, 'end_time_s', 123.125), (CTRL, 'end_time_s', 123.125)],
    'seed': [(SIM, 'seed', 4242)],
    **{f'navigation.{name}': [(SIM, f'navigation.{name}', value)] for name, value in SCENARIO['navigation'].items()},
}
# Fields no node parameter carries, and who uses them instead.
NOT_NODE_PARAMETERS = {
    'name': 'output folder and report', 'description': 'free text',
    'vehicles.count': 'via vehicles.names', 'vehicles.controllers_per_process': 'fleet_mission run',
    'formation.pattern': 'expanded into formation.offsets_path (test_scenario_schema.py)',
    'mission.end_xi': 'fleet_mission run', 'mission.record': 'fleet_mission run',
    'mission.wall_timeout_s': 'fleet_mission run', 'mission.process_layout': 'fleet_mission run',
    'mission.record_profile': 'fleet_mission run', 'mission.in_process_delivery': 'the fleet_container manifest',
}
# Parameters set by the mapping itself rather than by one scenario field (the expected publishers:
# the suite's node names, as fleet_mission starts the nodes).
FIXED = {SUP: {'xi0': math.nan, 'expected_publishers.state': ['/fleet_sim']},
         CTRL: {'expected_publishers.state': ['/fleet_sim'], 'expected_publishers.hand_accel_cmd': ['/nsb_supervisor']},
         SIM: {'startup_state_readers': 2, 'startup_truth_readers': 0,
               'expected_publishers.wrench_cmd': ['/{vehicle}/hand_position_controller']}}


@pytest.fixture(scope='module')
def parameters():
    sc = scn.validate(SCENARIO)
    return {SUP: scn.supervisor_parameters(sc), CTRL: scn.controller_parameters(sc),
            SIM: scn.simulator_parameters(sc)}


def schema_fields(schema=scn.SCHEMA, prefix=''):
    for key, spec in schema.items():
        if isinstance(spec, dict):
            yield from schema_fields(spec, f'{prefix}{key}.')
        else:
            yield f'{prefix}{key}'


def same(value, expected) -> bool:
    """Equal, and of the same type (ROS parameters are typed); lists element by element."""
    if isinstance(expected, list):
        return isinstance(value, list) and len(value) == len(expected) and all(map(same, value, expected))
    if isinstance(expected, float) and math.isnan(expected):
        return isinstance(value, float) and math.isnan(value)
    if isinstance(expected, float):
        return type(value) is float and value == pytest.approx(expected, rel=1e-12, abs=1e-12)
    return type(value) is type(expected) and value == expected


def test_the_table_covers_every_scenario_field():
    fields = set(schema_fields())
    fields = {f for f in fields if not f.startswith('comms.')}        # test_every_comms_field_lands_...
    assert set(MAPPING) | set(NOT_NODE_PARAMETERS) == fields, sorted(fields ^ (set(MAPPING) | set(NOT_NODE_PARAMETERS)))
    assert not set(MAPPING) & set(NOT_NODE_PARAMETERS)


@pytest.mark.parametrize('field', sorted(MAPPING))
def test_each_field_lands_on_its_parameter(parameters, field):
    for node, name, expected in MAPPING[field]:
        assert name in parameters[node], f'{field}: no parameter {name} for the {node}'
        assert same(parameters[node][name], expected), (field, node, name, parameters[node][name], expected)


@pytest.mark.parametrize('node', [SUP, CTRL, SIM])
def test_no_parameter_without_its_field(parameters, node):
    """Each node gets exactly the mapped parameters (a misspelt name would be ignored by the node)."""
    mapped = {name for targets in MAPPING.values() for n, name, _ in targets if n == node}
    assert set(parameters[node]) == mapped | set(FIXED[node])
    for name, expected in FIXED[node].items():
        assert same(parameters[node][name], expected), name


def test_supervisor_parameters_are_ones_the_node_declares(parameters):
    from nsb_controller.parameters import SUPERVISOR_PARAMETERS, path_parameter_specs
    declared = {s.name for s in SUPERVISOR_PARAMETERS} | {s.name for s in path_parameter_specs('spiral')}
    assert set(parameters[SUP]) <= declared, set(parameters[SUP]) - declared


def node_specs(node):
    from auv_fleet_sim.parameters import SIMULATOR_PARAMETERS
    from hand_position_ctrl.parameters import CONTROLLER_PARAMETERS
    from nsb_controller.parameters import SUPERVISOR_PARAMETERS, path_parameter_specs
    return {SUP: SUPERVISOR_PARAMETERS + path_parameter_specs('spiral'), CTRL: CONTROLLER_PARAMETERS,
            SIM: SIMULATOR_PARAMETERS}[node]


@pytest.mark.parametrize('node', [SUP, CTRL, SIM])
def test_every_parameter_written_is_declared_and_passes_its_spec(parameters, node):
    """The node would refuse (or ignore) anything else: a name it does not declare, a value outside the spec."""
    from fleet_common.parameter_spec import check
    specs = {spec.name: spec for spec in node_specs(node)}
    assert set(parameters[node]) <= set(specs), set(parameters[node]) - set(specs)
    for name, value in parameters[node].items():
        check(specs[name], value)


def test_a_field_changed_alone_changes_only_its_own_parameters(parameters):
    """Changing one gain moves exactly its parameter: no field feeds another's parameter."""
    data = yaml.safe_load(yaml.safe_dump(SCENARIO))
    data['supervisor']['gains']['lambda_d2'] = 0.61
    changed = scn.supervisor_parameters(scn.validate(data))
    diff = {k for k in changed if not same(changed[k], parameters[SUP][k])}
    assert diff == {'gains.lambda_d2'} and changed['gains.lambda_d2'] == 0.61


def test_integer_path_values_become_doubles_but_an_ellipse_direction_stays_an_integer():
    data = yaml.safe_load(yaml.safe_dump(SCENARIO))
    data['path'] = {'type': 'ellipse', 'center': [0, 0, 20], 'semi_axes': [80, 50], 'yaw': 0, 'direction': -1,
                    'depth': 25}
    params = scn.supervisor_parameters(scn.validate(data))
    assert same(params['path.center'], [0.0, 0.0, 20.0]) and same(params['path.semi_axes'], [80.0, 50.0])
    assert same(params['path.yaw'], 0.0) and same(params['path.depth'], 25.0)
    assert same(params['path.direction'], -1)


def test_no_obstacles_leave_the_obstacle_parameters_out():
    """A parameter file cannot type an empty list: no obstacles, no obstacles.* entries."""
    data = yaml.safe_load(yaml.safe_dump(SCENARIO))
    data['environment']['obstacles'] = []
    params = scn.simulator_parameters(scn.validate(data))
    assert not [k for k in params if k.startswith('obstacles.')]


SCALAR_KINDS = ('float', 'int', 'bool', 'choice')   # strings are file paths, resolved on the way


def one_to_one_fields():
    """(scenario field, node, parameter) where the field's scalar value is the parameter's, unchanged
    (vectors are reshaped on the way: a scenario's vec3 checks its magnitude, a parameter its elements)."""
    for field, targets in MAPPING.items():
        for node, name, expected in targets:
            if schema_field(field).kind in SCALAR_KINDS and same(expected, scenario_value(field)):
                yield field, node, name


def scenario_value(dotted):
    node = SCENARIO
    for key in dotted.split('.'):
        node = node[key]
    return node


def schema_field(dotted):
    node = scn.SCHEMA
    for key in dotted.split('.'):
        node = node[key]
    return node


@pytest.mark.parametrize('field,node,name', sorted(one_to_one_fields()))
def test_the_schema_of_a_parameter_field_is_the_node_s_spec(field, node, name):
    """The node's spec is the only place a parameter's default, range and choices are written."""
    spec = {s.name: s for s in node_specs(node)}[name]
    got = schema_field(field)
    assert (got.default, got.low, got.high, tuple(got.choices)) == \
        (spec.default, spec.low, spec.high, tuple(spec.choices)), field


# Node parameters no scenario field sets, and why: fleet_mission owns them (it starts and stops
# the nodes and the recorder), or they are for a node started by hand or a fault drill.
NOT_FROM_SCENARIO = {
    SUP: {'exit_at_end': 'fleet_mission stops the nodes', 'source_check_period_s': 'the default suits every mission'},
    CTRL: {'exit_at_end': 'fleet_mission stops the nodes', 'source_check_period_s': 'the default suits every mission'},
    SIM: {'exit_at_end': 'fleet_mission stops the nodes', 'source_check_period_s': 'the default suits every mission',
          'wait_for_recorder': 'fleet_mission sets it when it records',
          'recorder_records_tf': "fleet_mission sets it from the record profile", 'startup_delay_s': 'start-up polling',
          'startup_water_readers': 'the controller is the one reader', 'faults.mute_odometry': 'fault drills'},
}


@pytest.mark.parametrize('node', [SUP, CTRL, SIM])
def test_a_scenario_sets_every_node_parameter_but_those_fleet_mission_owns(parameters, node):
    names = {spec.name for spec in node_specs(node)}
    if node == SUP:
        names = {n for n in names if not n.startswith('path.') or n == 'path.type'}
        written = {n for n in parameters[node] if not n.startswith('path.') or n == 'path.type'}
    else:
        written = set(parameters[node]) - ({'obstacles.velocity_ned'} if node == SIM else set())
    unset = names - written - ({'obstacles.ids', 'obstacles.position_ned', 'obstacles.velocity_ned',
                                'obstacles.radius_m', 'obstacles.avoidance_radius_m'} if node == SIM else set())
    assert unset == set(NOT_FROM_SCENARIO[node]), unset ^ set(NOT_FROM_SCENARIO[node])


# comms.*: the acoustic link's and the topside supervisor's parameters (comms.mode acoustic needs a
# ground path velocity and the supervisor at the state rate, so they get their own scenario).
ACOUSTIC = {'mode': 'acoustic', 'planner': 'naive', 'plan_horizon_s': 9.5, 'stale_after_s': 21.0,
            'tdma': {'vehicle_slot_s': 0.55, 'topside_slot_s': 3.1}, 'bit_rate_bps': 5100.0,
            'max_frame_bytes': 600, 'sound_speed_mps': 1490.0,
            'loss': {'probability': 0.12, 'near_range_m': 900.0, 'max_range_m': 2900.0},
            'topside_position_ned': [1.0, 2.0, 0.5], 'fallback_after_s': 11.0}
LINK, TOP = 'link', 'topside'
COMMS_MAPPING = {
    'comms.mode': [(CTRL, 'expected_publishers.hand_accel_cmd', ['acoustic_link']), (SIM, 'startup_truth_readers', 1)],
    'comms.planner': [(TOP, 'planner', 'naive')], 'comms.plan_horizon_s': [(TOP, 'plan_horizon_s', 9.5)],
    'comms.stale_after_s': [(TOP, 'stale_after_s', 21.0)],
    'comms.tdma.vehicle_slot_s': [(LINK, 'tdma.vehicle_slot_s', 0.55)],
    'comms.tdma.topside_slot_s': [(LINK, 'tdma.topside_slot_s', 3.1)],
    'comms.bit_rate_bps': [(LINK, 'bit_rate_bps', 5100.0)], 'comms.max_frame_bytes': [(LINK, 'max_frame_bytes', 600)],
    'comms.sound_speed_mps': [(LINK, 'sound_speed_mps', 1490.0)],
    'comms.loss.probability': [(LINK, 'loss.probability', 0.12)],
    'comms.loss.near_range_m': [(LINK, 'loss.near_range_m', 900.0)],
    'comms.loss.max_range_m': [(LINK, 'loss.max_range_m', 2900.0)],
    'comms.topside_position_ned': [(LINK, 'topside_position_ned', [1.0, 2.0, 0.5])],
    'comms.fallback_after_s': [(LINK, 'fallback_after_s', 11.0)],
}


def test_every_comms_field_lands_on_the_link_or_the_topside():
    assert set(COMMS_MAPPING) == {f for f in schema_fields() if f.startswith('comms.')}
    data = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_spiral.yaml').read_text())
    data['vehicles']['model'] = str(VEHICLES / 'lauv_nominal.yaml')
    data['comms'] = ACOUSTIC
    scenario = scn.validate(data)
    parameters = {LINK: scn.link_parameters(scenario), TOP: scn.topside_parameters(scenario),
                  CTRL: scn.controller_parameters(scenario), SIM: scn.simulator_parameters(scenario)}
    for field, targets in COMMS_MAPPING.items():
        for node, name, expected in targets:
            assert same(parameters[node][name], expected), (field, node, name, parameters[node][name])


def test_the_topside_and_link_get_only_parameters_they_declare_and_within_their_specs():
    """The topside supervisor plans on the link's requests: none of nsb_supervisor's loop parameters
    (rates, waits, time mode) is written for it, nor declared by it, where they would be ignored."""
    from fleet_comms.parameters import LINK_PARAMETERS
    from fleet_common.parameter_spec import check
    from nsb_controller.parameters import SUPERVISOR_LOOP_PARAMETERS, TOPSIDE_PARAMETERS, path_parameter_specs
    data = yaml.safe_load((REPO / 'config' / 'scenarios' / 'paper_spiral.yaml').read_text())
    data['vehicles']['model'] = str(VEHICLES / 'lauv_nominal.yaml')
    data['comms'] = ACOUSTIC
    scenario = scn.validate(data)
    for parameters, specs in ((scn.topside_parameters(scenario), TOPSIDE_PARAMETERS + path_parameter_specs('spiral')),
                              (scn.link_parameters(scenario), LINK_PARAMETERS)):
        by_name = {spec.name: spec for spec in specs}
        assert set(parameters) <= set(by_name), set(parameters) - set(by_name)
        for name, value in parameters.items():
            check(by_name[name], value)
    assert not set(SUPERVISOR_LOOP_PARAMETERS) & {spec.name for spec in TOPSIDE_PARAMETERS}
    assert not set(SUPERVISOR_LOOP_PARAMETERS) & set(scn.topside_parameters(scenario))
