"""The mission closed in ONE process with the suite's core code and no ROS, and micro benchmarks.

``core_mission`` runs exactly what the three node types compute, in the order lockstep runs them:
for each state period, hand points from the simulator's state (x1 = eta + R L, dx1/dt = R nu +
R (omega x L) with the ground velocity nu = nu_r + R^T V_c, as the supervisor does from odometry),
the NSB supervisor (``NsbSupervisor.step``, at ``supervisor.rate_hz``, zero-order hold between),
the hand-position solve (``HandPositionController.command``) and the simulator's world
(``auv_fleet_sim.world.FleetWorld``: clipping + ``LauvModel.rk4_substeps`` at the physics rate).
Everything comes from the same scenario file through the same parameter translation the nodes
get (``fleet_mission.scenario``), so it is the graph's mission minus messages and processes.
"""
from __future__ import annotations

import math
import time
from typing import Dict, Sequence

import numpy as np

from auv_fleet_sim.world import FleetWorld, Obstacles, initial_fleet_state
from auv_model.kinematics import hand_point_and_velocity
from auv_model.lauv import FleetState, LauvModel, rotation_matrices
from auv_model.params import load_params
from hand_position_ctrl.core import HandPositionController
from nsb_controller.nsb import MissionConfig, NsbSupervisor
from nsb_controller.parameters import mission_config_from_parameters

from .. import scenario as scn
from .scenarios import grid_offsets

NS_PER_S = 1_000_000_000


def _obstacles(data) -> Obstacles:
    obs = data['environment']['obstacles']
    if not obs:
        return Obstacles()
    return Obstacles(tuple(o['id'] for o in obs), np.array([o['position_ned'] for o in obs], float),
                     np.array([o['velocity_ned'] for o in obs], float), np.array([o['radius_m'] for o in obs]),
                     np.array([o['avoidance_radius_m'] for o in obs]))


def core_mission(scenario: scn.Scenario, duration_s: float) -> Dict[str, object]:
    """Run the scenario for duration_s of sim time in this process; timing and final errors."""
    d = scenario.data
    n = scenario.n
    _, config = mission_config_from_parameters(scn.supervisor_parameters(scenario))
    h = d['vehicles']['hand_length_m']
    actuation = d['vehicles']['actuation']
    sim = d['simulation']
    plant = LauvModel(load_params(scenario.model_file))
    ctrl_model = plant if scenario.controller_model_file == scenario.model_file else \
        LauvModel(load_params(scenario.controller_model_file))
    controller = HandPositionController(ctrl_model, h=h, actuation=actuation)
    supervisor = NsbSupervisor(config)
    yaw = math.radians(d['initial']['heading_deg'])
    state = initial_fleet_state(scenario.initial_body_positions(), np.tile([0.0, 0.0, yaw], (n, 1)),
                                np.full(n, d['initial']['surge_mps']))
    world = FleetWorld(plant, scenario.vehicle_names, state, d['environment']['current_ned'], _obstacles(d),
                       1.0 / sim['physics_rate_hz'], actuation)
    period_ns = int(round(NS_PER_S / sim['state_rate_hz']))
    sup_period_ns = int(round(NS_PER_S / d['supervisor']['rate_hz']))
    steps = int(round(duration_s * NS_PER_S / period_ns))
    t_nsb = t_ctrl = t_phys = 0.0
    last_update_ns = None
    out = None
    mu = np.zeros((n, 3))
    max_rate = 0.0
    clock = time.perf_counter
    wall0 = clock()
    for _ in range(steps):
        t_ns = world.t_ns
        eta, q, nu, omega = world.odometry_arrays()
        nu_r, omega_r = world.water_velocity_arrays()
        R = rotation_matrices(q)
        a = clock()
        if last_update_ns is None or t_ns - last_update_ns >= sup_period_ns - sup_period_ns // 100:
            dt = (t_ns - last_update_ns) / NS_PER_S if last_update_ns is not None else sup_period_ns / NS_PER_S
            p, v = hand_point_and_velocity(R, eta, nu, omega, h)
            out = supervisor.step(p, v, world.obstacle_rows(), dt=dt)
            mu = out.mu_ned
            last_update_ns = t_ns
        b = clock()
        tau, _sat = controller.command(R, nu_r, omega_r, mu, t_s=t_ns / NS_PER_S)
        c = clock()
        for i in range(n):
            world.set_command(i, tau[i])
        world.advance(period_ns)
        e = clock()
        t_nsb += b - a
        t_ctrl += c - b
        t_phys += e - c
        max_rate = max(max_rate, float(np.max(np.abs(world.state.omega_body))))
    wall = clock() - wall0
    sim_s = steps * period_ns / NS_PER_S
    return {
        'sim_time_s': sim_s, 'wall_time_s': wall, 'rtf': sim_s / wall, 'steps': steps,
        'per_step_us': {'nsb': 1e6 * t_nsb / steps, 'hand_controller': 1e6 * t_ctrl / steps,
                        'physics': 1e6 * t_phys / steps,
                        'glue': 1e6 * (wall - t_nsb - t_ctrl - t_phys) / steps},
        'formation_error_final_m': float(out.formation_error) if out is not None else None,
        'path_error_final_m': float(out.path_error) if out is not None else None,
        'max_angular_rate_rad_s': max_rate,
        'final_xi': float(out.xi) if out is not None else None,
    }


def _median_us(samples: Sequence[float]) -> float:
    return float(np.median(samples)) * 1e6


def nsb_step_us(n: int, steps: int = 200, warmup: int = 20, spacing_m: float = 15.0) -> Dict[str, object]:
    """Median wall time of one NsbSupervisor.step for n vehicles in a grid formation on a straight path,
    no obstacles, no COLAV (spacing > d_COLAV); the fleet moves as the ideal double integrators."""
    offsets = grid_offsets(n, spacing_m)
    config = MissionConfig(formation_offsets_path=offsets,
                           path={'type': 'straight', 'start': [0.0, 0.0, 20.0], 'direction': [1.0, 0.0, 0.0]},
                           d_colav=10.0, u_los=1.0, delta_0=15.0, k_xi=0.5)
    sup = NsbSupervisor(config)
    p = offsets + np.array([0.0, 0.0, 20.0])
    v = np.tile([1.0, 0.0, 0.0], (n, 1))
    dt = 0.1
    sup.initialize(p)
    samples, colav = [], False
    clock = time.perf_counter
    for k in range(warmup + steps):
        t0 = clock()
        out = sup.step(p, v, None, dt)
        t1 = clock()
        if k >= warmup:
            samples.append(t1 - t0)
        colav = colav or out.colav_active
        p = p + v * dt + 0.5 * out.mu_ned * dt * dt
        v = v + out.mu_ned * dt
    return {'median_us': _median_us(samples), 'min_us': float(np.min(samples)) * 1e6,
            'p90_us': float(np.percentile(samples, 90)) * 1e6, 'colav_active': bool(colav), 'steps': steps}


def sim_step_us(n: int, model: LauvModel, repeats: int = 100, warmup: int = 10,
                substeps: int = 10, physics_dt_s: float = 0.01) -> Dict[str, object]:
    """Median wall time of one state period of physics (``substeps`` RK4 steps) for the whole fleet."""
    offsets = grid_offsets(n, 15.0)
    state = FleetState.from_euler(offsets + np.array([0.0, 0.0, 20.0]), 0.0, 0.0, 0.0,
                                  nu_r_body=(1.0, 0.0, 0.0))
    tau = np.tile([4.8, 0.0, 0.0], (n, 1))       # cruise thrust at 1 m/s: 2.4 U + 2.4 U^2
    current = np.array([0.0, 0.25, 0.05])
    samples = []
    clock = time.perf_counter
    for k in range(warmup + repeats):
        t0 = clock()
        state = model.rk4_substeps(state, tau, physics_dt_s, substeps, current, 'moments')
        t1 = clock()
        if k >= warmup:
            samples.append(t1 - t0)
    med = _median_us(samples)
    return {'median_us': med, 'per_vehicle_us': med / n, 'min_us': float(np.min(samples)) * 1e6,
            'repeats': repeats}


def hand_command_us(model: LauvModel, n: int = 1, repeats: int = 500) -> float:
    """Median wall time of HandPositionController.command for n vehicles (a node calls it with n = 1)."""
    ctrl = HandPositionController(model, h=1.0)
    R = np.tile(np.eye(3), (n, 1, 1))
    nu = np.tile([1.0, 0.0, 0.0], (n, 1))
    om = np.zeros((n, 3))
    mu = np.tile([0.01, 0.02, -0.01], (n, 1))
    samples = []
    clock = time.perf_counter
    for _ in range(repeats):
        t0 = clock()
        ctrl.command(R, nu, om, mu)
        samples.append(clock() - t0)
    return _median_us(samples)


def fit_exponent(ns: Sequence[int], values: Sequence[float]) -> float:
    """Least-squares slope of log(value) against log(n)."""
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(values, float))
    return float(np.polyfit(x, y, 1)[0])
