"""What each vehicle's own navigation believes of its state: ground truth in, estimate out (ROS-free).

Two modes (``NavigationConfig.mode``):

* ``ideal``: the vehicle knows its state exactly; ``DeadReckoning.step`` returns its inputs, the same
  arrays, and draws nothing (a mission is bit for bit the one without a navigation model).
* ``dead_reckoning``: a DVL-aided inertial navigation reduced to its error terms, per state sample k
  (period T) and vehicle:

      attitude     phi_k = phi + n_phi,  theta_k = theta + n_theta,  psi_k = psi + b_psi + n_psi
                   (ZYX Euler angles of the true attitude; n ~ N(0, attitude_noise_rad^2) for roll and
                   pitch, N(0, heading_noise_rad^2) for heading; b_psi = heading_bias_rad)
      velocity     nu_k = (1 + s) nu + n_nu     (DVL bottom track, body frame; s = velocity_scale_error,
                   n_nu ~ N(0, velocity_noise_mps^2) on each axis, white from sample to sample)
      rates        omega_k = omega + n_omega    (n_omega ~ N(0, rate_noise_radps^2))
      horizontal   p_k = p_{k-1} + T/2 (v_{k-1} + v_k),  v_k = [R(q_k) nu_k]_{north, east}
                   (trapezoidal dead reckoning of the measured velocity rotated by the estimated attitude;
                   p_0 = the true position: each vehicle starts from a known fix, e.g. at the surface)
      depth        d_k = d + n_d                (pressure sensor, n_d ~ N(0, depth_noise_m^2), no drift)

  So white velocity noise makes the horizontal error a random walk (std sigma T sqrt(k - 1/2) per axis
  after k steps on a level course), a scale error an along-track drift s * distance, a heading bias a
  cross-track drift distance * sin(b_psi).

  Absolute fixes (``fix_period_s`` > 0; e.g. USBL, LBL, or GPS at the surface) are measured at
  t_f = j fix_period_s (j = 1, 2, ...: the first state step at or after it) as the true horizontal
  position plus N(0, fix_accuracy_m^2) per axis, and applied fix_delay_s later (the first step at or
  after t_f + delay) by removing the estimate's error at t_f: p += z_f - p(t_f). The estimate between
  t_f and the application only adds dead-reckoned increments, so storing the innovation z_f - p(t_f)
  at t_f is the same as looking p(t_f) up in a history of estimates when the fix arrives. No filter
  weighs the fix against the estimate (a fix replaces the error), and the fix has no vertical part.
  With ``fix_blend_s`` = tau > 0 the correction is not applied at once but blended in, a first-order
  lag as a navigation filter's smoothing gives it: each state step moves the estimate by the fraction
  1 - exp(-T / tau) of the correction still outstanding (c), and a new fix's innovation is taken
  against the estimate as it will be once c is in: z_f - (p(t_f) + c). So the estimate never jumps,
  and what the vehicle's own controllers see of a fix is a drift of about |z_f - p(t_f)| / tau.

Assumptions: the errors of a vehicle are independent of the other vehicles'; attitude, rate and depth
errors are white (no gyro drift: the heading error is the constant bias plus white noise); the
estimate uses only the state samples (T), not a faster IMU. Random draws come in a fixed order, all
from the one generator the caller gives (navigation_rng: seeded from the mission seed): each step
draws a standard normal (n, 10) block (velocity 3, heading 1, roll and pitch 2, depth 1, rates 3),
then (n, 2) when a fix is measured; every term is drawn even when its sigma is 0, so a seed gives one
mission whatever the figures.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from typing import Deque, Dict, Optional, Tuple

import numpy as np

from auv_model.lauv import euler_from_quat, quat_from_euler, rotation_matrices

NAVIGATION_MODES = ('ideal', 'dead_reckoning')
NS_PER_S = 1_000_000_000
#: Spawn key of the navigation's stream of the mission seed (ASCII 'nav'): a stream of its own, so the
#: simulator's other draws (default_rng(seed)) are the ones they were without a navigation model.
NAVIGATION_STREAM = 0x6E6176

#: field -> (default, low, high, unit, meaning): the one place of the navigation parameters' figures
#: (the simulator's navigation.* parameter specs are built from it).
NAVIGATION_FIELDS: Dict[str, Tuple[float, float, float, str, str]] = {
    'velocity_noise_mps': (0.0, 0.0, 1.0, 'm/s', 'std of the white noise on each axis of the DVL body velocity, '
                           'per state sample'),
    'velocity_scale_error': (0.0, -0.1, 0.1, '', 'fractional scale error of the DVL velocity (0.002 = 0.2 %)'),
    'heading_bias_rad': (0.0, -math.pi, math.pi, 'rad', 'constant heading error'),
    'heading_noise_rad': (0.0, 0.0, 1.0, 'rad', 'std of the white heading noise per state sample'),
    'depth_noise_m': (0.0, 0.0, 10.0, 'm', 'std of the white depth sensor noise'),
    'attitude_noise_rad': (0.0, 0.0, 0.5, 'rad', 'std of the white roll and pitch noise'),
    'rate_noise_radps': (0.0, 0.0, 1.0, 'rad/s', 'std of the white angular rate noise'),
    'fix_period_s': (0.0, 0.0, 1e6, 's', 'period of the absolute horizontal position fixes; 0 = no fixes'),
    'fix_accuracy_m': (0.0, 0.0, 1e3, 'm', 'std of a fix on each horizontal axis'),
    'fix_delay_s': (0.0, 0.0, 1e6, 's', 'time from the measurement of a fix to its use'),
    'fix_blend_s': (0.0, 0.0, 1e4, 's', 'time constant over which a fix is blended into the estimate '
                    '(as a navigation filter does); 0 = the fix replaces the error at once'),
}


def navigation_rng(seed: int) -> np.random.Generator:
    """The navigation's generator for a mission seed: the NAVIGATION_STREAM child of SeedSequence(seed)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(NAVIGATION_STREAM,)))


@dataclasses.dataclass(frozen=True)
class NavigationConfig:
    """The navigation model of every vehicle (module docstring); SI units, checked on creation."""
    mode: str = 'ideal'
    velocity_noise_mps: float = 0.0
    velocity_scale_error: float = 0.0
    heading_bias_rad: float = 0.0
    heading_noise_rad: float = 0.0
    depth_noise_m: float = 0.0
    attitude_noise_rad: float = 0.0
    rate_noise_radps: float = 0.0
    fix_period_s: float = 0.0
    fix_accuracy_m: float = 0.0
    fix_delay_s: float = 0.0
    fix_blend_s: float = 0.0

    def __post_init__(self):
        if self.mode not in NAVIGATION_MODES:
            raise ValueError(f'mode: must be one of {", ".join(NAVIGATION_MODES)} (got {self.mode!r})')
        for name, (_, low, high, unit, _) in NAVIGATION_FIELDS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not low <= value <= high:
                raise ValueError(f'{name}: must be a number in [{low:g}, {high:g}]{" " + unit if unit else ""} '
                                 f'(got {value!r})')

    @classmethod
    def from_parameters(cls, values: Dict[str, object], prefix: str = 'navigation.') -> 'NavigationConfig':
        """From the simulator's parameters ``navigation.<field>`` (errors name the parameter)."""
        fields = {name: values[prefix + name] for name in ('mode', *NAVIGATION_FIELDS)}
        try:
            return cls(**fields)
        except ValueError as err:
            raise ValueError(f'parameter {prefix}{err}') from None


class DeadReckoning:
    """The navigation estimate of n vehicles, one ``step`` per state sample (vectorized over the fleet).

    ``rng``: the caller's generator (navigation_rng(seed) in the simulator and the closed loop);
    ``period_s``: the state period; each step must come a whole number of periods after the last (a
    real-time simulator that skips publishing a sample integrates over the longer interval).
    """

    def __init__(self, config: NavigationConfig, n: int, rng: np.random.Generator, period_s: float):
        self.config = config
        self.n = int(n)
        self.rng = rng
        self.period_ns = int(round(period_s * NS_PER_S))
        if self.period_ns <= 0:
            raise ValueError(f'period_s: must be positive (got {period_s!r})')
        self.fix_period_ns = int(round(config.fix_period_s * NS_PER_S))
        self.fix_delay_ns = int(round(config.fix_delay_s * NS_PER_S))
        self.last_t_ns: Optional[int] = None
        self.position_ne = np.zeros((self.n, 2))      # estimated north, east [m]
        self.velocity_ne = np.zeros((self.n, 2))      # the last sample's measured velocity, north, east [m/s]
        self.next_fix_ns = self.fix_period_ns
        self.pending_fixes: Deque[Tuple[int, np.ndarray]] = collections.deque()  # (apply at, innovation)
        self.fixes_applied = 0
        self.outstanding_ne = np.zeros((self.n, 2))    # fix_blend_s: the correction not yet blended in
        self.blend_fraction = 1.0 - math.exp(-period_s / config.fix_blend_s) if config.fix_blend_s > 0 else 1.0

    @property
    def ideal(self) -> bool:
        return self.config.mode == 'ideal'

    def step(self, t_ns: int, eta_ned, q_ned_body, nu_body, omega_body):
        """The TRUE odometry of the state stamped t_ns ((n,3), (n,4) w x y z, (n,3), (n,3)) -> what each
        vehicle's navigation believes: (eta_est, q_est, nu_est, omega_est), the same shapes."""
        if self.ideal:
            return eta_ned, q_ned_body, nu_body, omega_body
        # Fresh C-ordered copies: the rounding of the matrix products may depend on the memory layout, and
        # the simulator (views of its state) and the closed loop (copies) must get the same bits.
        eta_ned, q_ned_body, nu_body, omega_body = (np.array(a, dtype=float, order='C')
                                                    for a in (eta_ned, q_ned_body, nu_body, omega_body))
        dt_s = self._interval_s(t_ns)
        c = self.config
        z = self.rng.standard_normal((self.n, 10))
        roll, pitch, yaw = euler_from_quat(q_ned_body)
        q_est = quat_from_euler(roll + c.attitude_noise_rad * z[:, 4], pitch + c.attitude_noise_rad * z[:, 5],
                                yaw + c.heading_bias_rad + c.heading_noise_rad * z[:, 3])
        nu_est = (1.0 + c.velocity_scale_error) * nu_body + c.velocity_noise_mps * z[:, 0:3]
        omega_est = omega_body + c.rate_noise_radps * z[:, 7:10]
        velocity_ne = np.einsum('nij,nj->ni', rotation_matrices(q_est), nu_est)[:, :2]
        if dt_s is None:
            self.position_ne = eta_ned[:, :2].copy()          # the start: a known position
        else:
            self.position_ne = self.position_ne + 0.5 * dt_s * (self.velocity_ne + velocity_ne)
        self.velocity_ne = velocity_ne
        self.last_t_ns = t_ns
        self._fixes(t_ns, eta_ned)
        eta_est = np.column_stack((self.position_ne, eta_ned[:, 2] + c.depth_noise_m * z[:, 6]))
        return eta_est, q_est, nu_est, omega_est

    def _interval_s(self, t_ns: int) -> Optional[float]:
        """Seconds since the last step (None at the first); a whole positive number of periods."""
        if self.last_t_ns is None:
            return None
        dt_ns = t_ns - self.last_t_ns
        if dt_ns <= 0 or dt_ns % self.period_ns:
            raise ValueError(f'navigation step at {t_ns} ns: {dt_ns} ns after the last one, not a whole '
                             f'number of state periods ({self.period_ns} ns)')
        return dt_ns / NS_PER_S

    def _fixes(self, t_ns: int, eta_ned: np.ndarray) -> None:
        """Measure a fix when one is due (its innovation waits fix_delay_s), apply those whose time came."""
        if self.config.fix_blend_s > 0:
            moved_ne = self.blend_fraction * self.outstanding_ne
            self.position_ne = self.position_ne + moved_ne
            self.outstanding_ne = self.outstanding_ne - moved_ne
        if self.fix_period_ns and t_ns >= self.next_fix_ns:
            measured_ne = eta_ned[:, :2] + self.config.fix_accuracy_m * self.rng.standard_normal((self.n, 2))
            self.pending_fixes.append((t_ns + self.fix_delay_ns, measured_ne - self.position_ne - self.outstanding_ne))
            while self.next_fix_ns <= t_ns:
                self.next_fix_ns += self.fix_period_ns
        while self.pending_fixes and self.pending_fixes[0][0] <= t_ns:
            _, innovation_ne = self.pending_fixes.popleft()
            if self.config.fix_blend_s > 0:
                self.outstanding_ne = self.outstanding_ne + innovation_ne
            else:
                self.position_ne = self.position_ne + innovation_ne
            self.fixes_applied += 1
