"""The fixed-point frames (fleet_comms.frames): lengths, byte layout, round trips within the
quantization, mu clipping, and the refusal of fields and frames that do not fit."""
import math

import numpy as np
import pytest

from fleet_comms import frames as fr
from fleet_comms.frames import (MU_LSB_MPS2, PLAN_HEADER_BYTES, REPORT_BYTES, PlanFrame, StateReport,
                                decode_plan, decode_report, encode_plan, encode_report, plan_bytes,
                                quantize_mu, quantize_report)

MS = 1_000_000


def report(**kw):
    base = dict(vehicle_index=3, t_ns=123_456_789_012, position_ned=[120.2504, -3051.0011, 19.9996],
                euler_rad=[0.05, -0.12, 2.5], nu_body=[1.5004, -0.0126, 0.0404],
                omega_body=[0.0123, -0.00456, 0.1], plan_id=42)
    base.update(kw)
    return StateReport(**base)


def plan(steps=40, **kw):
    base = dict(vehicle_index=2, plan_id=7, start_ns=12_300 * MS, step_ns=100 * MS,
                mu_ned=np.random.default_rng(1).normal(scale=0.3, size=(steps, 3)))
    base.update(kw)
    return PlanFrame(**base)


def random_reports(n=300, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield StateReport(int(rng.integers(0, 256)), int(rng.integers(0, 4_000_000_000_000)),
                          rng.uniform(-1e5, 1e5, 3), rng.uniform(-10, 10, 3), rng.uniform(-3, 3, 3),
                          rng.uniform(-3, 3, 3), int(rng.integers(0, 65536)))


# --- sizes and layout ------------------------------------------------------------------------------

def test_sizes_are_the_documented_bytes():
    assert REPORT_BYTES == 1 + 4 + 3 * 4 + 3 * 2 + 3 * 2 + 3 * 2 + 2 == 37
    assert PLAN_HEADER_BYTES == 1 + 2 + 4 + 2 + 1 == 10
    assert [plan_bytes(n) for n in (1, 40, 255)] == [16, 250, 1540]
    assert len(encode_report(report())) == REPORT_BYTES


@pytest.mark.parametrize('steps', [1, 2, 40, 255])
def test_plan_bytes_is_the_encoded_length(steps):
    assert len(encode_plan(plan(steps))) == plan_bytes(steps)


def le(data, start, size, signed=False):
    return int.from_bytes(data[start:start + size], 'little', signed=signed)


def test_report_byte_layout_little_endian():
    data = encode_report(report())
    assert le(data, 0, 1) == 3
    assert le(data, 1, 4) == 123_457                                   # ms, rounded
    assert [le(data, 5 + 4 * i, 4, True) for i in range(3)] == [120_250, -3_051_001, 20_000]
    assert [le(data, 17 + 2 * i, 2, True) for i in range(3)] == [500, -1200, 25000]
    assert [le(data, 23 + 2 * i, 2, True) for i in range(3)] == [1500, -13, 40]
    assert [le(data, 29 + 2 * i, 2, True) for i in range(3)] == [123, -46, 1000]
    assert le(data, 35, 2) == 42


def test_plan_byte_layout_little_endian():
    mu = np.array([[0.1, -0.2, 0.0], [3.0, -1e-4, 2.5e-5]])
    data = encode_plan(plan(mu_ned=mu, plan_id=513, start_ns=70_000 * MS, step_ns=250 * MS))
    assert [le(data, 0, 1), le(data, 1, 2), le(data, 3, 4), le(data, 7, 2), le(data, 9, 1)] == [2, 513, 70_000, 250, 2]
    assert [le(data, 10 + 2 * i, 2, True) for i in range(6)] == [1000, -2000, 0, 30000, -1, 0]


def test_encoding_is_deterministic():
    assert encode_report(report()) == encode_report(report())
    assert encode_plan(plan()) == encode_plan(plan())


# --- round trips -----------------------------------------------------------------------------------

def angle_error(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + math.pi) % (2 * math.pi) - math.pi)


def test_report_round_trip_within_the_quantization():
    eps = 1e-9
    for r in random_reports():
        d = decode_report(encode_report(r))
        assert (d.vehicle_index, d.plan_id) == (r.vehicle_index, r.plan_id)
        assert abs(d.t_ns - r.t_ns) <= MS // 2 and d.t_ns % MS == 0
        assert np.max(np.abs(d.position_ned - r.position_ned)) <= 0.5e-3 + eps
        assert np.max(angle_error(d.euler_rad, r.euler_rad)) <= 0.5e-4 + eps
        assert np.all(np.abs(d.euler_rad) <= math.pi + 0.5e-4)
        assert np.max(np.abs(d.nu_body - r.nu_body)) <= 0.5e-3 + eps
        assert np.max(np.abs(d.omega_body - r.omega_body)) <= 0.5e-4 + eps
        assert quantize_report(r) == d
        assert decode_report(encode_report(d)) == d                     # quantized values are fixed points


@pytest.mark.parametrize('yaw,expected', [(1.5 * math.pi, -0.5 * math.pi), (-1.5 * math.pi, 0.5 * math.pi),
                                          (2 * math.pi + 0.1, 0.1), (-math.pi, -math.pi), (0.3, 0.3)])
def test_angles_wrapped_before_quantization(yaw, expected):
    d = decode_report(encode_report(report(euler_rad=[0.0, 0.0, yaw])))
    assert d.euler_rad[2] == pytest.approx(expected, abs=0.5e-4)


def test_plan_round_trip_and_quantize_mu_is_what_the_vehicle_gets():
    p = plan(60)
    d = decode_plan(encode_plan(p))
    assert (d.vehicle_index, d.plan_id, d.start_ns, d.step_ns, d.steps) == (2, 7, 12_300 * MS, 100 * MS, 60)
    assert d.end_ns == 12_300 * MS + 60 * 100 * MS
    assert np.max(np.abs(d.mu_ned - p.mu_ned)) <= MU_LSB_MPS2 / 2 + 1e-12
    assert np.array_equal(quantize_mu(p.mu_ned), d.mu_ned)              # bit for bit
    assert decode_plan(encode_plan(d)) == d


def test_mu_clipped_to_the_int16_range_and_quantize_mu_agrees():
    mu = np.array([[5.0, -5.0, 3.27675], [-3.2768, 3.2767, 1e9], [-1e9, 0.00005, -0.00015]])
    d = decode_plan(encode_plan(plan(mu_ned=mu)))
    assert d.mu_ned[0].tolist() == pytest.approx([3.2767, -3.2768, 3.2767], abs=1e-12)
    assert d.mu_ned[1].tolist() == pytest.approx([-3.2768, 3.2767, 3.2767], abs=1e-12)
    assert d.mu_ned[2, 0] == pytest.approx(-3.2768, abs=1e-12)
    assert np.array_equal(quantize_mu(mu), d.mu_ned)
    assert fr.MU_MAX_MPS2 == pytest.approx(3.2767)


def test_quantize_mu_any_shape_and_refuses_non_finite():
    mu = np.random.default_rng(4).normal(size=(5, 7, 3))
    q = quantize_mu(mu)
    assert q.shape == mu.shape and np.max(np.abs(q - mu)) <= MU_LSB_MPS2 / 2 + 1e-12
    assert np.array_equal(q, quantize_mu(q))
    with pytest.raises(ValueError, match='mu_ned must be finite'):
        quantize_mu(np.array([0.0, np.nan, 0.0]))


# --- refusals --------------------------------------------------------------------------------------

@pytest.mark.parametrize('kw,match', [
    (dict(vehicle_index=256), 'vehicle_index'), (dict(vehicle_index=-1), 'vehicle_index'),
    (dict(vehicle_index=1.0), 'vehicle_index'),
    (dict(t_ns=-1), 't_ns'), (dict(t_ns=2 ** 32 * MS), 't_ns'), (dict(t_ns=1.5e9), 't_ns'),
    (dict(plan_id=65536), 'plan_id'), (dict(plan_id=-1), 'plan_id'),
    (dict(position_ned=[0.0, 2.2e6, 0.0]), 'position_ned'),
    (dict(position_ned=[0.0, np.nan, 0.0]), 'position_ned must be finite'),
    (dict(nu_body=[33.0, 0.0, 0.0]), 'nu_body'), (dict(nu_body=[0.0, 0.0, np.inf]), 'nu_body'),
    (dict(omega_body=[0.0, -3.3, 0.0]), 'omega_body'), (dict(euler_rad=[np.nan, 0.0, 0.0]), 'euler_rad'),
])
def test_report_fields_out_of_range_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        encode_report(report(**kw))


def test_report_edges_accepted():
    d = quantize_report(report(vehicle_index=255, plan_id=65535, t_ns=(2 ** 32 - 1) * MS, nu_body=[32.767, -32.768, 0]))
    assert (d.vehicle_index, d.plan_id, d.t_ns) == (255, 65535, (2 ** 32 - 1) * MS)


@pytest.mark.parametrize('kw,match', [
    (dict(vehicle_index=256), 'vehicle_index'), (dict(plan_id=0), 'plan_id'), (dict(plan_id=65536), 'plan_id'),
    (dict(start_ns=-MS), 'start_ns'), (dict(start_ns=2 ** 32 * MS), 'start_ns'),
    (dict(start_ns=12_300 * MS + 1), 'start_ns must be a whole number of milliseconds'),
    (dict(step_ns=0), 'step_ns'), (dict(step_ns=65536 * MS), 'step_ns'),
    (dict(step_ns=100 * MS + 500), 'step_ns must be a whole number'),
    (dict(steps=0), 'steps N'), (dict(steps=256), 'steps N'),
])
def test_plan_fields_out_of_range_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        encode_plan(plan(**kw))


def test_plan_mu_nan_refused_and_shapes_checked_on_construction():
    with pytest.raises(ValueError, match='mu_ned must be finite'):
        encode_plan(plan(mu_ned=np.array([[0.0, np.nan, 0.0]])))
    with pytest.raises(ValueError, match=r'PlanFrame.mu_ned must have shape \(N, 3\)'):
        plan(mu_ned=np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r'StateReport.nu_body must have shape \(3,\)'):
        report(nu_body=[1.0, 2.0])


def test_frames_are_read_only():
    r = report()
    with pytest.raises(ValueError):
        r.position_ned[0] = 1.0
    with pytest.raises(AttributeError):
        r.plan_id = 3


@pytest.mark.parametrize('n', [0, 1, REPORT_BYTES - 1, REPORT_BYTES + 1, 64])
def test_decode_report_wrong_length_refused(n):
    with pytest.raises(ValueError, match=f'a state report is 37 bytes \\(got {n}\\)'):
        decode_report(bytes(n))


def test_decode_report_refuses_an_angle_no_encoder_writes_and_non_bytes():
    data = bytearray(encode_report(report()))
    data[21:23] = (32000).to_bytes(2, 'little', signed=True)           # yaw 3.2 rad > pi
    with pytest.raises(ValueError, match='outside'):
        decode_report(bytes(data))
    with pytest.raises(ValueError, match='bytes'):
        decode_report([0] * REPORT_BYTES)


def test_decode_plan_wrong_lengths_and_content_refused():
    good = encode_plan(plan(4))
    assert decode_plan(bytearray(good)) == decode_plan(good)
    for bad in (good[:-1], good + b'\0', good[:PLAN_HEADER_BYTES], b''):
        with pytest.raises(ValueError, match='plan'):
            decode_plan(bad)
    wrong_n = bytearray(good)
    wrong_n[9] = 5
    with pytest.raises(ValueError, match=r'N = 5 steps is 40 bytes \(got 34\)'):
        decode_plan(bytes(wrong_n))
    for offset in (1, 7):                                               # plan_id 0, step 0
        zero = bytearray(good)
        zero[offset:offset + 2] = b'\0\0'
        with pytest.raises(ValueError, match='must be >= 1'):
            decode_plan(bytes(zero))
