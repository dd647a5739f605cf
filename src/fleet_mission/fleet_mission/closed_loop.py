"""The mission's closed loop in ONE process, with the nodes' own core code and no ROS.

``ClosedLoop.step()`` does, for one state period, exactly what the graph does in lockstep,
through the same functions the nodes call:

1. the simulator's state at t (``FleetWorld``), each vehicle's navigation estimate of it
   (``DeadReckoning``, the simulator's generator and order: what ``/<v>/odom`` carries), and its
   obstacle tracks when they are due;
2. the supervisor: hand points from odometry (``hand_points_from_odometry``, eq. (16)), an
   NSB update when one is due at its rate (``supervisor_update_due``, ``NsbSupervisor.step``
   with the tracks of ``TrackHistory.at``), zero-order hold in between;
3. each controller: ``prepare_from_odometry`` and ``command_prepared`` with the mu of t;
4. the simulator: each command held and clipped (``FleetWorld.hold_command``), then RK4 to t + T.

Everything comes from the scenario through the same parameter translation the nodes get
(``fleet_scenario.scenario``). In lockstep the graph carries float64 values unchanged (CDR), so
a lockstep mission through the graph has the same states as this loop, bit for bit
(test/test_determinism.py checks it). Used by the tests (the paper mission without ROS), the
benchmark (``core_rtf``) and anything that wants the mission without processes.
"""
from __future__ import annotations

import dataclasses
import time
from typing import List, NamedTuple, Optional

import numpy as np

from auv_fleet_sim.navigation import DeadReckoning, NavigationConfig, navigation_rng
from auv_fleet_sim.world import FleetWorld, Obstacles, initial_fleet_state
from auv_model.kinematics import hand_points_from_odometry
from auv_model.lauv import LauvModel
from auv_model.params import load_params
from fleet_common.units import NS_PER_S
from hand_position_ctrl.core import HandPositionController, prepare_from_odometry
from hand_position_ctrl.observer import HandAccelerationObserver
from nsb_controller.nsb import NsbOutput, NsbSupervisor, supervisor_update_due, supervisor_update_intervals
from nsb_controller.parameters import mission_config_from_parameters
from nsb_controller.tracks import TrackHistory

from fleet_scenario import scenario as scn


class Odometry(NamedTuple):
    """The fleet's odometry of one step, as ``/<v>/odom`` or ``/<v>/ground_truth/odom`` carry it."""
    eta_ned: np.ndarray          # (n,3)
    q_ned_body: np.ndarray       # (n,4) w, x, y, z
    nu_body: np.ndarray          # (n,3) ground-referenced
    omega_body: np.ndarray       # (n,3)


@dataclasses.dataclass
class StepRecord:
    """What one step of the loop produced, as the graph's topics carry it (stamp t_ns): the odometry
    fields are the vehicles' navigation estimates (/<v>/odom), ``truth`` the simulator's state."""
    t_ns: int
    eta_ned: np.ndarray          # (n,3) body origins (odometry)
    q_ned_body: np.ndarray       # (n,4) w, x, y, z
    nu_body: np.ndarray          # (n,3) ground-referenced body velocity
    omega_body: np.ndarray       # (n,3)
    mu_ned: np.ndarray           # (n,3) hand acceleration commands
    tau: np.ndarray              # (n,3) thrust, pitch and yaw moment commanded (before the plant clips)
    status: Optional[NsbOutput]  # the supervisor's output if it updated at t, else None
    # What each controller's hand_state carries, and the simulator's /obstacles if sent at t.
    hand_position_ned: Optional[np.ndarray] = None  # (n,3) x1 (16) as the controller computes it
    saturated: Optional[np.ndarray] = None          # (n,3) bool: thrust, pitch, yaw clipped
    failsafe: Optional[np.ndarray] = None           # (n,) bool: the failsafe output was commanded
    obstacle_rows: Optional[np.ndarray] = None      # (m,8) tracks published at t, else None
    truth: Optional[Odometry] = None                # /<v>/ground_truth/odom (ideal navigation: the same arrays)


def scenario_obstacles(data) -> Obstacles:
    obstacles = data['environment']['obstacles']
    if not obstacles:
        return Obstacles()
    return Obstacles(tuple(o['id'] for o in obstacles),
                     np.array([o['position_ned'] for o in obstacles], float),
                     np.array([o['velocity_ned'] for o in obstacles], float),
                     np.array([o['radius_m'] for o in obstacles], float),
                     np.array([o['avoidance_radius_m'] for o in obstacles], float))


def _controller(model: LauvModel, params: dict) -> HandPositionController:
    observer = None
    if params['observer.enabled']:
        observer = HandAccelerationObserver(time_constant_s=params['observer.time_constant_s'],
                                            max_norm_mps2=params['observer.max_accel_mps2'])
    return HandPositionController(model, h=params['hand_length_m'], actuation=params['actuation'],
                                  observer=observer)


class ClosedLoop:
    """The scenario's fleet, supervisor and controllers; ``step()`` advances one state period."""

    def __init__(self, scenario: scn.Scenario):
        sim, ctrl, sup = (scn.simulator_parameters(scenario), scn.controller_parameters(scenario),
                          scn.supervisor_parameters(scenario))
        self.names, config = mission_config_from_parameters(sup)
        self.n = len(self.names)
        self.h = sup['hand_length_m']
        self.supervisor = NsbSupervisor(config)
        plant = LauvModel(load_params(sim['vehicle_model_file']))
        ctrl_model = plant if ctrl['vehicle_model_file'] == sim['vehicle_model_file'] else \
            LauvModel(load_params(ctrl['vehicle_model_file']))
        self.controllers = [_controller(ctrl_model, ctrl) for _ in self.names]   # one node per vehicle
        self.failsafe_thrust_n, self.thrust_max_n = ctrl['failsafe_thrust_n'], ctrl_model.params.thrust_max_n
        n = self.n
        state = initial_fleet_state(np.reshape(sim['initial.position_ned'], (n, 3)),
                                    np.reshape(sim['initial.euler_rad'], (n, 3)), sim['initial.surge_mps'])
        self.world = FleetWorld(plant, self.names, state, np.array(sim['current_ned'], float),
                                scenario_obstacles(scenario.data), 1.0 / sim['physics_rate_hz'], sim['actuation'])
        self.period_ns = int(round(NS_PER_S / sim['state_rate_hz']))
        self.navigation = DeadReckoning(NavigationConfig.from_parameters(sim), n, navigation_rng(sim['seed']),
                                        self.period_ns / NS_PER_S)
        self.supervisor_period_ns = int(round(NS_PER_S / sup['rate_hz']))
        self.obstacle_period_ns = int(round(sim['obstacle_period_s'] * NS_PER_S))
        self.tracks = TrackHistory()
        self.last_track_ns: Optional[int] = None
        self.last_update_ns: Optional[int] = None
        self.mu_ned = np.zeros((n, 3))
        self.cpu_s = {'nsb': 0.0, 'hand_controller': 0.0, 'physics': 0.0}

    def step(self) -> StepRecord:
        """One lockstep step: state at t -> supervisor -> controllers -> plant to t + T."""
        clock = time.perf_counter
        t_ns = self.world.t_ns
        truth = Odometry(*(a.copy() for a in self.world.odometry_arrays()))
        eta, q, nu, omega = self.navigation.step(t_ns, *truth)    # what the vehicles know: odom
        nu_r, omega_r = (a.copy() for a in self.world.water_velocity_arrays())   # C order, as a message gives
        a = clock()
        status = self._supervise(t_ns, eta, q, nu, omega, nu_r, omega_r)
        tracks = self._publish_tracks(t_ns)
        b = clock()
        tau, x1, saturated, failsafe = self._control(t_ns, eta, q, nu, omega, nu_r)
        c = clock()
        for i in range(self.n):
            self.world.hold_command(i, tau[i])
        self.world.advance(self.period_ns)
        e = clock()
        self.cpu_s['nsb'] += b - a
        self.cpu_s['hand_controller'] += c - b
        self.cpu_s['physics'] += e - c
        return StepRecord(t_ns, eta, q, nu, omega, self.mu_ned.copy(), tau, status, x1, saturated, failsafe, tracks,
                          truth)

    def _supervise(self, t_ns, eta, q, nu, omega, nu_r, omega_r) -> Optional[NsbOutput]:
        if not supervisor_update_due(t_ns, self.last_update_ns, self.supervisor_period_ns):
            return None
        p, v = hand_points_from_odometry(eta, q, nu, omega, self.h)
        x2 = None          # through the water: only the 'relative' path task (31) reads it
        if self.supervisor.config.path_velocity == 'relative':
            _, x2 = hand_points_from_odometry(eta, q, nu_r, omega_r, self.h)
        dt, elapsed = supervisor_update_intervals(t_ns, self.last_update_ns, self.supervisor_period_ns)
        _, obstacles = self.tracks.at(t_ns)
        out = self.supervisor.step(p, v, obstacles, dt=dt, active_mask=np.ones(self.n, bool), elapsed_s=elapsed,
                                   v_water_ned=x2)
        if not np.all(np.isfinite(out.mu_ned)):
            return None                                   # the node holds the last command too
        self.mu_ned = out.mu_ned.copy()
        self.last_update_ns = t_ns
        return out

    def _publish_tracks(self, t_ns: int) -> Optional[np.ndarray]:
        """The simulator's /obstacles, after the step's odometry (used from the next update on);
        the rows sent, or None when none are due at t."""
        if self.last_track_ns is None or t_ns - self.last_track_ns >= self.obstacle_period_ns:
            self.last_track_ns = t_ns
            rows = self.world.obstacle_rows()
            self.tracks.add(t_ns, list(self.world.obstacles.ids), rows)
            return np.array(rows, dtype=float)
        return None

    def _control(self, t_ns, eta, q, nu, omega, nu_r, only: Optional[np.ndarray] = None):
        """Each controller's answer: tau (n,3), and what its hand_state reports: x1 (n,3),
        saturated (n,3), failsafe (n,). ``only``: (n,) bool, the controllers that solve (the others
        only report their hand point: the caller commands their failsafe output)."""
        n = self.n
        tau, x1 = np.zeros((n, 3)), np.zeros((n, 3))
        saturated, failsafe = np.zeros((n, 3), bool), np.zeros(n, bool)
        for i, controller in enumerate(self.controllers):
            solve, x1_i, _ = prepare_from_odometry(controller, eta[i:i + 1], q[i:i + 1], nu[i:i + 1],
                                                   omega[i:i + 1], nu_r[i:i + 1])
            x1[i] = x1_i[0]
            if only is not None and not only[i]:
                continue
            tau_i, sat_i = controller.command_prepared(solve, self.mu_ned[i][None, :], t_s=t_ns / NS_PER_S)
            if np.all(np.isfinite(tau_i[0])):
                tau[i], saturated[i] = tau_i[0], sat_i[0]
            else:  # the node never sends a non-finite command: failsafe (zero moments, failsafe thrust)
                tau[i], failsafe[i] = (min(self.failsafe_thrust_n, self.thrust_max_n), 0, 0), True
        return tau, x1, saturated, failsafe

    def run(self, duration_s: float, keep: bool = False) -> List[StepRecord]:
        """Steps until the state stamped duration_s (rounded up to a whole period) is computed, as
        the graph's last step; the records of every step if ``keep``, else only the last."""
        steps = -(-int(round(duration_s * NS_PER_S)) // self.period_ns) + 1
        records: List[StepRecord] = []
        for _ in range(steps):
            record = self.step()
            if keep or not records:
                records.append(record)
            else:
                records[0] = record
        return records
