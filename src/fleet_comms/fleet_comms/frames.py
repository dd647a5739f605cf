"""Compact fixed-point frames for the acoustic link: state reports up, plans of mu down. ROS-free.

All fields little-endian, no padding, no per-element Python loop. Encoding is deterministic:
the same frame gives the same bytes.

StateReport (uplink, ``REPORT_BYTES`` = 37 bytes)::

    offset size type    field          unit / LSB
    0      1    uint8   vehicle_index
    1      4    uint32  t              1 ms (t_ns rounded to the nearest ms)
    5      12   3 int32 position_ned   1 mm
    17     6    3 int16 euler_rad      1e-4 rad (roll, pitch, yaw, each wrapped to [-pi, pi) first,
                                       so a decoded angle is within [-pi, pi] give or take LSB / 2)
    23     6    3 int16 nu_body        1 mm/s (ground-referenced body velocity u, v, w)
    29     6    3 int16 omega_body     1e-4 rad/s (p, q, r)
    35     2    uint16  plan_id        0 = no plan running

PlanFrame (downlink, ``plan_bytes(N)`` = ``PLAN_HEADER_BYTES`` + 6 N = 10 + 6 N bytes)::

    0      1    uint8   vehicle_index
    1      2    uint16  plan_id        1..65535
    3      4    uint32  start          1 ms (start_ns must be a whole number of ms)
    7      2    uint16  step           1 ms (step_ns a whole number of ms, 1..65535 ms)
    9      1    uint8   N              1..255 steps
    10     6 N  N x 3 int16 mu_ned     MU_LSB_MPS2 = 1e-4 m/s^2, row k = mu of step k (N, E, D)

mu is clipped to the int16 range (+-3.2767 m/s^2, far above what a LAUV's hand point can be
asked for); every other field out of its range is refused with a ValueError naming it. Plan
times are refused rather than rounded, because the vehicle plays the plan on its own clock and
the topside's prediction must use the very instants the vehicle will use.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np

_REPORT = struct.Struct('<BI3i3h3h3hH')
_PLAN_HEADER = struct.Struct('<BHIHB')
_MU_DTYPE = np.dtype('<i2')

REPORT_BYTES: int = _REPORT.size
PLAN_HEADER_BYTES: int = _PLAN_HEADER.size
MU_LSB_MPS2: float = 1e-4
MU_MAX_MPS2: float = np.iinfo(np.int16).max * MU_LSB_MPS2
MAX_PLAN_STEPS: int = 255

POSITION_LSB_M = 1e-3
ANGLE_LSB_RAD = 1e-4
VELOCITY_LSB_MPS = 1e-3
RATE_LSB_RADPS = 1e-4
NS_PER_MS = 1_000_000
#: |quantized angle| can reach round(pi / 1e-4) = 31416 after wrapping to [-pi, pi), not more.
_ANGLE_Q_MAX = int(round(math.pi / ANGLE_LSB_RAD))


def plan_bytes(steps: int) -> int:
    """Encoded length of a plan of ``steps`` steps."""
    return PLAN_HEADER_BYTES + steps * 3 * _MU_DTYPE.itemsize


def _vector(value, shape, name: str) -> np.ndarray:
    """A read-only float64 copy of ``value`` with the given shape (None in shape: any length)."""
    a = np.array(value, dtype=float)
    if a.ndim != len(shape) or any(want is not None and got != want for got, want in zip(a.shape, shape)):
        want = '(' + ', '.join('N' if s is None else str(s) for s in shape) + (',)' if len(shape) == 1 else ')')
        raise ValueError(f'{name} must have shape {want} (got {a.shape})')
    a.flags.writeable = False
    return a


def _integer(value, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f'{name} must be an integer in [{lo}, {hi}] (got {value!r})')
    return int(value)


def _fixed(values: np.ndarray, lsb: float, dtype, name: str) -> np.ndarray:
    """values / lsb rounded to the integer type, refused (not clipped) outside its range."""
    info = np.iinfo(dtype)
    if not np.all(np.isfinite(values)):
        raise ValueError(f'{name} must be finite (got {values.tolist()})')
    q = np.rint(values / lsb)
    if np.any(q < info.min) or np.any(q > info.max):
        raise ValueError(f'{name} = {values.tolist()} is outside what the frame carries: '
                         f'[{info.min * lsb:g}, {info.max * lsb:g}] at LSB {lsb:g}')
    return q.astype(dtype)


def wrap_angle(angle_rad):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle_rad, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, eq=False)
class StateReport:
    """Uplink: what a vehicle's own navigation knows, sent in its slot (layout in the module docstring)."""

    vehicle_index: int
    t_ns: int
    position_ned: np.ndarray
    euler_rad: np.ndarray
    nu_body: np.ndarray
    omega_body: np.ndarray
    plan_id: int

    def __post_init__(self):
        for name in ('position_ned', 'euler_rad', 'nu_body', 'omega_body'):
            object.__setattr__(self, name, _vector(getattr(self, name), (3,), f'StateReport.{name}'))

    def __eq__(self, other):
        if not isinstance(other, StateReport):
            return NotImplemented
        return (self.vehicle_index, self.t_ns, self.plan_id) == (other.vehicle_index, other.t_ns, other.plan_id) \
            and all(np.array_equal(getattr(self, n), getattr(other, n))
                    for n in ('position_ned', 'euler_rad', 'nu_body', 'omega_body'))


def encode_report(report: StateReport) -> bytes:
    """The 37 bytes of a report; ValueError naming the field that does not fit."""
    index = _integer(report.vehicle_index, 'vehicle_index', 0, 255)
    t_ns = _integer(report.t_ns, 't_ns', 0, (2 ** 32 - 1) * NS_PER_MS + NS_PER_MS // 2 - 1)
    t_ms = (t_ns + NS_PER_MS // 2) // NS_PER_MS
    plan_id = _integer(report.plan_id, 'plan_id', 0, 65535)
    position = _fixed(report.position_ned, POSITION_LSB_M, np.int32, 'position_ned')
    euler = _fixed(wrap_angle(report.euler_rad), ANGLE_LSB_RAD, np.int16, 'euler_rad')
    nu = _fixed(report.nu_body, VELOCITY_LSB_MPS, np.int16, 'nu_body')
    omega = _fixed(report.omega_body, RATE_LSB_RADPS, np.int16, 'omega_body')
    return _REPORT.pack(index, t_ms, *position.tolist(), *euler.tolist(), *nu.tolist(), *omega.tolist(), plan_id)


def decode_report(data: bytes) -> StateReport:
    """The report in ``data``; ValueError on a wrong length or an angle no encoder writes."""
    data = _bytes(data, 'report')
    if len(data) != REPORT_BYTES:
        raise ValueError(f'a state report is {REPORT_BYTES} bytes (got {len(data)})')
    fields = _REPORT.unpack(data)
    euler_q = np.array(fields[5:8])
    if np.any(np.abs(euler_q) > _ANGLE_Q_MAX):
        raise ValueError(f'report euler_rad {euler_q.tolist()} x 1e-4 rad is outside [-pi, pi]: not a report')
    return StateReport(
        vehicle_index=fields[0], t_ns=fields[1] * NS_PER_MS,
        position_ned=np.array(fields[2:5], dtype=float) * POSITION_LSB_M,
        euler_rad=euler_q.astype(float) * ANGLE_LSB_RAD,
        nu_body=np.array(fields[8:11], dtype=float) * VELOCITY_LSB_MPS,
        omega_body=np.array(fields[11:14], dtype=float) * RATE_LSB_RADPS,
        plan_id=fields[14])


def quantize_report(report: StateReport) -> StateReport:
    """Exactly what the receiver of ``report`` gets: decode_report(encode_report(report))."""
    return decode_report(encode_report(report))


@dataclass(frozen=True, eq=False)
class PlanFrame:
    """Downlink: one vehicle's plan of hand accelerations mu, row k applied over
    [start_ns + k step_ns, start_ns + (k + 1) step_ns) (layout in the module docstring)."""

    vehicle_index: int
    plan_id: int
    start_ns: int
    step_ns: int
    mu_ned: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, 'mu_ned', _vector(self.mu_ned, (None, 3), 'PlanFrame.mu_ned'))

    @property
    def steps(self) -> int:
        return self.mu_ned.shape[0]

    @property
    def end_ns(self) -> int:
        """When the last step ends."""
        return self.start_ns + self.steps * self.step_ns

    def __eq__(self, other):
        if not isinstance(other, PlanFrame):
            return NotImplemented
        return (self.vehicle_index, self.plan_id, self.start_ns, self.step_ns) == \
            (other.vehicle_index, other.plan_id, other.start_ns, other.step_ns) \
            and np.array_equal(self.mu_ned, other.mu_ned)


def _mu_ints(mu_ned) -> np.ndarray:
    mu = np.asarray(mu_ned, dtype=float)
    if not np.all(np.isfinite(mu)):
        raise ValueError('mu_ned must be finite (a NaN or inf mu is never sent)')
    info = np.iinfo(_MU_DTYPE)
    return np.clip(np.rint(mu / MU_LSB_MPS2), info.min, info.max).astype(_MU_DTYPE)


def _mu_from_ints(q: np.ndarray) -> np.ndarray:
    return q.astype(float) * MU_LSB_MPS2


def quantize_mu(mu_ned: np.ndarray) -> np.ndarray:
    """mu as the vehicle receives it (rounded to MU_LSB_MPS2, clipped to +-MU_MAX_MPS2), any shape;
    equal to decode_plan(encode_plan(...)).mu_ned, bit for bit."""
    return _mu_from_ints(_mu_ints(mu_ned))


def _ms(value, name: str, lo_ms: int, hi_ms: int) -> int:
    """A time in ns as whole ms in [lo_ms, hi_ms]; refused if it is not a whole number of ms."""
    ns = _integer(value, name, lo_ms * NS_PER_MS, hi_ms * NS_PER_MS)
    if ns % NS_PER_MS:
        raise ValueError(f'{name} must be a whole number of milliseconds, the frame carries ms (got {ns} ns)')
    return ns // NS_PER_MS


def encode_plan(plan: PlanFrame) -> bytes:
    """The ``plan_bytes(N)`` bytes of a plan; ValueError naming the field out of range."""
    index = _integer(plan.vehicle_index, 'vehicle_index', 0, 255)
    plan_id = _integer(plan.plan_id, 'plan_id', 1, 65535)
    start_ms = _ms(plan.start_ns, 'start_ns', 0, 2 ** 32 - 1)
    step_ms = _ms(plan.step_ns, 'step_ns', 1, 65535)
    steps = _integer(plan.steps, 'mu_ned steps N', 1, MAX_PLAN_STEPS)
    return _PLAN_HEADER.pack(index, plan_id, start_ms, step_ms, steps) + _mu_ints(plan.mu_ned).tobytes()


def decode_plan(data: bytes) -> PlanFrame:
    """The plan in ``data``; ValueError on a length that does not match N or a field no encoder writes."""
    data = _bytes(data, 'plan')
    if len(data) < plan_bytes(1):
        raise ValueError(f'a plan frame is at least {plan_bytes(1)} bytes (got {len(data)})')
    index, plan_id, start_ms, step_ms, steps = _PLAN_HEADER.unpack_from(data)
    if len(data) != plan_bytes(steps):
        raise ValueError(f'a plan of N = {steps} steps is {plan_bytes(steps)} bytes (got {len(data)})')
    if plan_id == 0 or step_ms == 0:
        raise ValueError(f'plan frame with plan_id {plan_id}, step {step_ms} ms: both must be >= 1')
    q = np.frombuffer(data, dtype=_MU_DTYPE, offset=PLAN_HEADER_BYTES).reshape(steps, 3)
    return PlanFrame(vehicle_index=index, plan_id=plan_id, start_ns=start_ms * NS_PER_MS,
                     step_ns=step_ms * NS_PER_MS, mu_ned=_mu_from_ints(q))


def _bytes(data, what: str) -> bytes:
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f'a {what} frame is bytes (got {type(data).__name__})')
    return bytes(data)
