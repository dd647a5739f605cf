"""The simulated world, ROS-free: a fleet of LAUVs, a constant current, moving cylinders.

``FleetWorld`` owns the fleet state and integrates every vehicle together (the model
is vectorized over the fleet). Time is kept as integer nanoseconds so that lockstep
runs are bit-identical and stamps match exactly between processes.

Commands are per vehicle ``tau = [thrust_n, pitch_moment_nm, yaw_moment_nm]``; they are
clipped to what the actuators can give at the vehicle's current speed when they are set
(thrust to [0, T_max], moments to what the fins make at the current u_r) and held
(zero-order hold) until the next command.
"""
from __future__ import annotations

import dataclasses
from typing import List, Optional, Sequence, Tuple

import numpy as np

from auv_model.lauv import FleetState, LauvModel, quat_from_euler, rotation_matrices
from fleet_common.units import NS_PER_S


@dataclasses.dataclass(frozen=True)
class Obstacles:
    """Vertical cylinders with a constant-velocity model: position(t) = p0 + v (t - t0)."""
    ids: Tuple[str, ...] = ()
    position0_ned: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    velocity_ned: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    radius_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    avoidance_radius_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.ids)

    def rows_at(self, t_s: float) -> np.ndarray:
        """(m, 8) rows [x, y, z, vx, vy, vz, radius, avoidance radius] at time t_s."""
        position = self.position0_ned + self.velocity_ned * t_s
        return np.column_stack((position, self.velocity_ned, self.radius_m, self.avoidance_radius_m))


@dataclasses.dataclass
class ActuatorStats:
    """How often and how much commands were clipped, per vehicle and channel."""
    updates: np.ndarray          # (n,) commands received
    saturated: np.ndarray        # (n, 3) commands clipped, per channel
    max_excess: np.ndarray       # (n, 3) largest |raw - clipped|
    saturated_time_s: np.ndarray  # (n,) sim time with any channel clipped

    @classmethod
    def zeros(cls, n: int) -> 'ActuatorStats':
        return cls(np.zeros(n, int), np.zeros((n, 3), int), np.zeros((n, 3)), np.zeros(n))


def initial_fleet_state(position_ned, euler_rad, surge_mps) -> FleetState:
    """Body origins at position_ned (n,3), attitude from ZYX Euler angles (n,3), surge speed (n,)
    relative to the water, other velocities zero."""
    position_ned = np.asarray(position_ned, dtype=float).reshape(-1, 3)
    n = len(position_ned)
    euler_rad = np.asarray(euler_rad, dtype=float).reshape(n, 3)
    q = quat_from_euler(euler_rad[:, 0], euler_rad[:, 1], euler_rad[:, 2])
    nu_r = np.zeros((n, 3))
    nu_r[:, 0] = np.broadcast_to(np.asarray(surge_mps, dtype=float), (n,))
    return FleetState(eta_ned=position_ned.copy(), q_ned_body=np.asarray(q).reshape(n, 4),
                      nu_r_body=nu_r, omega_body=np.zeros((n, 3)))


class FleetWorld:
    """N vehicles integrated together with fixed-step RK4 at ``physics_dt_s``."""

    def __init__(self, model: LauvModel, names: Sequence[str], state: FleetState,
                 current_ned=(0.0, 0.0, 0.0), obstacles: Obstacles = Obstacles(),
                 physics_dt_s: float = 0.01, actuation: str = 'moments'):
        if len(names) != state.n:
            raise ValueError(f'{len(names)} vehicle names for {state.n} vehicle states')
        if not physics_dt_s > 0:
            raise ValueError(f'physics_dt_s must be > 0 (got {physics_dt_s})')
        self.model = model
        self.names = list(names)
        self.state = state.copy()
        self.current_ned = np.asarray(current_ned, dtype=float).reshape(3)
        self.obstacles = obstacles
        self.physics_dt_ns = int(round(physics_dt_s * NS_PER_S))
        self.actuation = actuation
        self.t_ns = 0
        n = state.n
        self._tau = np.zeros((n, 3))         # held command, clipped (read it as .tau)
        self._saturated = np.zeros((n, 3), bool)
        self._stats = ActuatorStats.zeros(n)
        self._raw = np.zeros((n, 3))         # commands held but not clipped yet (hold_command)
        self._unclipped = np.zeros(n, bool)
        self._ahead = None                   # (from state, inputs key, state): see precompute()

    # What is read of the commands: each clips the commands held since the last read first.
    @property
    def tau(self) -> np.ndarray:
        self._clip_held()
        return self._tau

    @property
    def saturated(self) -> np.ndarray:
        self._clip_held()
        return self._saturated

    @property
    def stats(self) -> ActuatorStats:
        self._clip_held()
        return self._stats

    @property
    def n(self) -> int:
        return self.state.n

    @property
    def t_s(self) -> float:
        return self.t_ns / NS_PER_S

    def set_command(self, index: int, tau_raw) -> np.ndarray:
        """Clip one vehicle's command to its actuator limits now and hold it. Returns the flags."""
        self.hold_command(index, tau_raw)
        return self.saturated[index].copy()

    def hold_command(self, index: int, tau_raw) -> None:
        """Hold one vehicle's command; it is clipped (at the state it arrived in) together with the
        others held since, when tau, saturated or stats is next read: one clip for the fleet's
        commands of a step instead of one per vehicle, with the same result."""
        if self._unclipped[index]:
            self._clip_held()           # its second command before a read: the first one counts too
        self._raw[index] = np.asarray(tau_raw, dtype=float).reshape(3)
        self._unclipped[index] = True

    def _clip_held(self) -> None:
        if not self._unclipped.any():
            return
        rows = np.flatnonzero(self._unclipped)
        self._unclipped[rows] = False
        raw = self._raw[rows]
        clipped, saturated = self.model.clip_inputs(raw, self.state.nu_r_body[rows, 0])
        self._tau[rows], self._saturated[rows] = clipped, saturated
        stats = self._stats
        stats.updates[rows] += 1
        stats.saturated[rows] += saturated
        stats.max_excess[rows] = np.maximum(stats.max_excess[rows], np.abs(raw - clipped))

    def _physics_steps(self, duration_ns: int) -> int:
        steps, remainder = divmod(int(duration_ns), self.physics_dt_ns)
        if remainder:
            raise ValueError(f'advance of {duration_ns} ns is not a multiple of the physics step '
                             f'{self.physics_dt_ns} ns')
        return steps

    def _integrated(self, steps: int) -> FleetState:
        return self.model.rk4_substeps(self.state, self.tau, self.physics_dt_ns / NS_PER_S,
                                       steps, self.current_ned, self.actuation)

    def _inputs_key(self, steps: int):
        """What an integration of ``steps`` from now depends on, besides the state object itself."""
        return (self.t_ns, steps, self.tau.tobytes(), self.current_ned.tobytes(), self.actuation)

    def precompute(self, duration_ns: int) -> None:
        """Integrate the next ``duration_ns`` now, with the inputs held now: the next :meth:`advance`
        over that interval takes the result if no input changed meanwhile, else integrates anew. The
        real-time simulator does this once a step's commands are in, so that its next tick only publishes."""
        steps = self._physics_steps(duration_ns)
        self._ahead = (self.state, self._inputs_key(steps), self._integrated(steps)) if steps else None

    def advance(self, duration_ns: int) -> None:
        """Integrate the fleet by ``duration_ns`` (a whole number of physics steps) with held inputs."""
        steps = self._physics_steps(duration_ns)
        if steps == 0:
            return
        ahead, self._ahead = self._ahead, None
        if ahead is not None and ahead[0] is self.state and ahead[1] == self._inputs_key(steps):
            self.state = ahead[2]
        else:
            self.state = self._integrated(steps)
        self.stats.saturated_time_s += np.any(self.saturated, axis=1) * (steps * self.physics_dt_ns / NS_PER_S)
        self.t_ns += steps * self.physics_dt_ns

    # ---------------------------------------------------------- what sensors report
    def ground_velocity_body(self) -> np.ndarray:
        """nu = nu_r + R^T V_c (n,3): what odometry (DVL bottom track + INS) reports."""
        R = rotation_matrices(self.state.q_ned_body)
        return self.state.nu_r_body + np.einsum('nji,j->ni', R, self.current_ned)

    def odometry_arrays(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = self.state
        return s.eta_ned, s.q_ned_body, self.ground_velocity_body(), s.omega_body

    def water_velocity_arrays(self) -> Tuple[np.ndarray, np.ndarray]:
        return self.state.nu_r_body, self.state.omega_body

    def obstacle_rows(self) -> np.ndarray:
        return self.obstacles.rows_at(self.t_s)


class LockstepBarrier:
    """Which vehicles still owe a command for the open step (ROS-free, clock-free).

    The simulator opens a step when it publishes state stamped ``step_ns``; every
    vehicle's command stamped ``step_ns`` closes its slot. Commands with other stamps
    are stale (older step) or early and do not count.
    """

    def __init__(self, names: Sequence[str]):
        self.names: List[str] = list(names)
        self.step_ns = None
        self._pending = set()
        self.awaited = 0

    def open(self, step_ns: int, skip=()) -> None:
        """Await every vehicle's command for ``step_ns`` except those in ``skip``."""
        self.step_ns = int(step_ns)
        self._pending = set(self.names) - set(skip)
        self.awaited = len(self._pending)

    def arrive(self, name: str, stamp_ns: int) -> bool:
        """Record a command; True when it was the one awaited for the open step."""
        if self.step_ns is None or stamp_ns != self.step_ns or name not in self._pending:
            return False
        self._pending.discard(name)
        return True

    @property
    def complete(self) -> bool:
        return self.step_ns is not None and not self._pending

    def missing(self) -> List[str]:
        return [name for name in self.names if name in self._pending]


class RecorderGate:
    """Holds the next lockstep step while the recorder is too far behind (ROS-free, clock-free).

    The recorder reports ``progress_ns``: every stream it follows is recorded up to that stamp.
    Step ``next_ns`` may go out once ``next_ns - progress_ns <= max_lag_steps`` state periods, so
    no publisher ever holds more than ``max_lag_steps`` samples the recorder has not received:
    less than the publishers' history, which a reliable writer overwrites once full (a recorder
    starved of CPU for a moment then lost runs of states). ``max_lag_steps = 0``: no gate.
    After a wait that expired (``give_up``) the gate stays open until the recorder moves again.
    """

    def __init__(self, max_lag_steps: int, state_period_ns: int):
        self.max_lag_ns = int(max_lag_steps) * int(state_period_ns)
        self.enabled = max_lag_steps > 0
        self.progress_ns: Optional[int] = None
        self.given_up = False
        self.expired = 0

    def on_progress(self, progress_ns: int) -> None:
        if self.progress_ns is None or progress_ns > self.progress_ns:
            self.progress_ns = int(progress_ns)
            self.given_up = False

    def allows(self, next_ns: int) -> bool:
        """Whether the step stamped ``next_ns`` may be published now."""
        if not self.enabled or self.given_up or next_ns <= self.max_lag_ns:
            return True
        return self.progress_ns is not None and next_ns - self.progress_ns <= self.max_lag_ns

    def give_up(self) -> None:
        """The recorder did not catch up in time: count it and stop waiting until it moves."""
        self.expired += 1
        self.given_up = True
