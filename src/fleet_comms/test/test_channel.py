"""The acoustic channel (fleet_comms.channel): TDMA slots, delay = frame time + range / c, seeded
range-dependent loss, the frame-size limit, the delivery queue and the link counters."""
import math

import numpy as np
import pytest

from fleet_comms.channel import (TOPSIDE, AcousticChannel, ChannelConfig, Delivery, FrameTooLargeError,
                                 Slot, TdmaSchedule)

S = 1_000_000_000    # ns per s


def schedule():
    """topside 2 s, auv0 1 s, auv1 0.5 s: a 3.5 s cycle."""
    return TdmaSchedule([TOPSIDE, 'auv0', 'auv1'], [2.0, 1.0, 0.5])


def channel(**kw):
    kw.setdefault('bit_rate_bps', 80.0)
    kw.setdefault('max_frame_bytes', 64)
    return AcousticChannel(ChannelConfig(**kw))


# --- TDMA schedule ---------------------------------------------------------------------------------

def test_schedule_slots_in_the_order_given():
    s = schedule()
    assert s.cycle_ns == 3_500_000_000
    assert s.slots == (Slot(TOPSIDE, 0, 2 * S), Slot('auv0', 2 * S, S), Slot('auv1', 3 * S, S // 2))
    assert s.slot_of('auv1') == Slot('auv1', 3 * S, S // 2)
    assert s.owners == (TOPSIDE, 'auv0', 'auv1')


@pytest.mark.parametrize('t0,t1,expected', [
    (None, 0, [(0, TOPSIDE)]),                                   # None: t = 0 included
    (0, 2 * S, [(2 * S, 'auv0')]),                               # t0 exclusive, t1 inclusive
    (0, 2 * S - 1, []),
    (2 * S - 1, 2 * S, [(2 * S, 'auv0')]),
    (2 * S, 3 * S - 1, []),
    (None, 7 * S, [(0, TOPSIDE), (2 * S, 'auv0'), (3 * S, 'auv1'), (3_500_000_000, TOPSIDE),
                   (5_500_000_000, 'auv0'), (6_500_000_000, 'auv1'), (7 * S, TOPSIDE)]),
    (10_500_000_000, 14 * S, [(12_500_000_000, 'auv0'), (13_500_000_000, 'auv1'), (14 * S, TOPSIDE)]),
    (-5 * S, S, [(0, TOPSIDE)]),                                 # nothing before t = 0
    (5 * S, 5 * S, []),
    (5 * S, 4 * S, []),
])
def test_starts_in(t0, t1, expected):
    assert [(t, slot.owner) for t, slot in schedule().starts_in(t0, t1)] == expected


def test_stepping_through_time_sees_every_start_exactly_once():
    s = schedule()
    steps = range(0, 30 * S, 70_000_000)              # 70 ms steps, not a divisor of any slot
    seen = s.starts_in(None, 0)
    for t0, t1 in zip(steps, steps[1:]):
        seen += s.starts_in(t0, t1)
    last = steps[-1]
    cycles = last // s.cycle_ns
    expected = sorted(c * s.cycle_ns + slot.offset_ns for c in range(cycles + 1) for slot in s.slots
                      if c * s.cycle_ns + slot.offset_ns <= last)
    assert [t for t, _ in seen] == expected
    assert all(t == (t // s.cycle_ns) * s.cycle_ns + slot.offset_ns for t, slot in seen)


@pytest.mark.parametrize('t,start,owner', [(0, 0, TOPSIDE), (2 * S - 1, 0, TOPSIDE), (2 * S, 2 * S, 'auv0'),
                                           (3_499_999_999, 3 * S, 'auv1'), (3_500_000_000, 3_500_000_000, TOPSIDE),
                                           (9 * S, 9 * S, 'auv0')])
def test_active_at(t, start, owner):
    got_start, slot = schedule().active_at(t)
    assert (got_start, slot.owner) == (start, owner)


@pytest.mark.parametrize('owners,lengths,match', [
    ([], [], 'empty'),
    (['a', 'b'], [1.0], 'one slot length per owner'),
    (['a', 'b'], [1.0, 0.0], "slot length of 'b'.*> 0"),
    (['a', 'b'], [1.0, -2.0], "slot length of 'b'"),
    (['a'], [float('nan')], "slot length of 'a'"),
    (['a'], [1e-12], "slot length of 'a'"),                   # rounds to 0 ns
    (['a'], ['x'], "slot length of 'a'"),
    (['a', 'b', 'a'], [1.0, 1.0, 1.0], r"duplicate owners: \['a'\]"),
    (['a', ''], [1.0, 1.0], 'non-empty string'),
])
def test_schedule_refuses_bad_definitions(owners, lengths, match):
    with pytest.raises(ValueError, match=match):
        TdmaSchedule(owners, lengths)


def test_schedule_refuses_unknown_owner_and_float_times():
    with pytest.raises(ValueError, match="'auv9' has no slot.*auv0"):
        schedule().slot_of('auv9')
    with pytest.raises(ValueError, match='t1_ns must be an integer'):
        schedule().starts_in(None, 1.5)


# --- delay -----------------------------------------------------------------------------------------

@pytest.mark.parametrize('bit_rate,nbytes,range_m,c,frame_ns,travel_ns', [
    (80.0, 32, 1500.0, 1500.0, 3_200_000_000, 1_000_000_000),     # 256 bit / 80 bit/s; 1 s of travel
    (5000.0, 37, 750.0, 1500.0, 59_200_000, 500_000_000),
    (3.0, 1, 1.0, 1500.0, 2_666_666_667, 666_667),                 # 8/3 s rounded up; 1/1500 s rounded
    (3.0, 2, 0.0, 1500.0, 5_333_333_334, 0),                       # 16/3 s: up, not to the nearest
    (80, 0, 0.0, 1500.0, 0, 0),
    (256.0, 10, 4000.0, 1480.0, 312_500_000, 2_702_702_703),       # 4000 / 1480 s = 2.7027027027 s
])
def test_delay_is_frame_time_plus_range_over_c(bit_rate, nbytes, range_m, c, frame_ns, travel_ns):
    ch = channel(bit_rate_bps=bit_rate, sound_speed_mps=c, near_range_m=1e4, max_range_m=2e4)
    assert ch.frame_duration_ns(nbytes) == frame_ns
    assert ch.propagation_ns(range_m) == travel_ns
    d = ch.send(7 * S, 'auv0', TOPSIDE, bytes(nbytes), range_m)
    assert d == Delivery(7 * S + frame_ns + travel_ns, 7 * S, 'auv0', TOPSIDE, bytes(nbytes), 0)


# --- loss ------------------------------------------------------------------------------------------

def binomial_bound(n, p, sigmas=5.0):
    return sigmas * math.sqrt(n * p * (1.0 - p)) / n


@pytest.mark.parametrize('p,range_m,expected', [
    (0.1, 0.0, 0.1), (0.1, 1000.0, 0.1), (0.1, 3000.0, 0.55), (0.1, 4000.0, 0.775), (0.1, 5000.0, 1.0),
    (0.1, 9000.0, 1.0), (0.0, 500.0, 0.0), (0.0, 2000.0, 0.25), (1.0, 10.0, 1.0),
])
def test_loss_probability_flat_then_linear_then_one(p, range_m, expected):
    ch = channel(loss_probability=p, near_range_m=1000.0, max_range_m=5000.0)
    assert ch.loss_probability(range_m) == pytest.approx(expected, abs=1e-12)
    assert isinstance(ch.loss_probability(range_m), float)


def test_loss_probability_vectorized():
    ch = channel(loss_probability=0.2, near_range_m=100.0, max_range_m=300.0)
    got = ch.loss_probability(np.array([0.0, 100.0, 200.0, 300.0, 1e6]))
    np.testing.assert_allclose(got, [0.2, 0.2, 0.6, 1.0, 1.0], atol=1e-12)
    with pytest.raises(ValueError, match='range_m'):
        ch.loss_probability(np.array([1.0, -1.0]))


def lost_fraction(ch, n, range_m):
    return sum(ch.send(i, 'auv0', TOPSIDE, b'12345', range_m) is None for i in range(n)) / n


@pytest.mark.parametrize('p,range_m', [(0.1, 500.0), (0.1, 1000.0), (0.1, 3000.0), (0.3, 2000.0), (0.0, 4500.0)])
def test_lost_fraction_matches_the_probability_within_a_binomial_bound(p, range_m):
    ch = channel(loss_probability=p, near_range_m=1000.0, max_range_m=5000.0, seed=11)
    n = 20000
    expected = ch.loss_probability(range_m)
    assert abs(lost_fraction(ch, n, range_m) - expected) <= binomial_bound(n, expected)


def test_nothing_lost_at_p0_near_and_everything_beyond_max_range():
    assert lost_fraction(channel(loss_probability=0.0), 2000, 1000.0) == 0.0
    assert lost_fraction(channel(loss_probability=0.0), 2000, 5000.0) == 1.0
    assert lost_fraction(channel(loss_probability=0.0), 2000, 7000.0) == 1.0


def loss_pattern(ch, n=500, range_m=2500.0):
    return [ch.send(i, 'auv0', TOPSIDE, b'x', range_m) is None for i in range(n)]


def test_one_uniform_draw_per_send_in_call_order():
    """Frame k is lost exactly when the k-th draw of default_rng(seed) is below its loss probability."""
    ch = channel(loss_probability=0.1, seed=5)
    ranges = np.linspace(0.0, 6000.0, 400)
    lost = [ch.send(i, 'auv0', TOPSIDE, b'x', float(r)) is None for i, r in enumerate(ranges)]
    draws = np.random.default_rng(5).random(len(ranges))
    assert lost == list(draws < ch.loss_probability(ranges))


def test_same_seed_same_losses_other_seed_other_losses_generator_injectable():
    first = loss_pattern(channel(loss_probability=0.2, seed=3))
    assert first == loss_pattern(channel(loss_probability=0.2, seed=3))
    assert first != loss_pattern(channel(loss_probability=0.2, seed=4))
    injected = AcousticChannel(ChannelConfig(80.0, 64, loss_probability=0.2, seed=99), np.random.default_rng(3))
    assert loss_pattern(injected) == first


# --- frame size ------------------------------------------------------------------------------------

def test_frame_larger_than_the_limit_is_refused_with_a_clear_error_and_draws_nothing():
    ch = channel(max_frame_bytes=32, loss_probability=0.5, seed=2)
    reference = channel(max_frame_bytes=32, loss_probability=0.5, seed=2)
    assert ch.send(0, TOPSIDE, 'auv1', bytes(32), 10.0) == reference.send(0, TOPSIDE, 'auv1', bytes(32), 10.0)
    with pytest.raises(FrameTooLargeError, match=r'topside->auv1: frame of 33 bytes .*max_frame_bytes = 32') as e:
        ch.send(1, TOPSIDE, 'auv1', bytes(33), 10.0)
    assert isinstance(e.value, ValueError)
    assert (e.value.nbytes, e.value.limit, e.value.sender, e.value.receiver) == (33, 32, TOPSIDE, 'auv1')
    assert ch.stats[(TOPSIDE, 'auv1')].sent == 1                 # the refused frame was not sent
    # no draw was spent on the refused frame: the loss pattern goes on as the reference's
    assert loss_pattern(ch, 200, 10.0) == loss_pattern(reference, 200, 10.0)


@pytest.mark.parametrize('args,match', [
    ((1.5, 'auv0', TOPSIDE, b'x', 10.0), 't_ns must be an integer'),
    ((0, 'auv0', TOPSIDE, 'text', 10.0), 'payload must be bytes'),
    ((0, 'auv0', 'auv0', b'x', 10.0), 'receiver other than its sender'),
    ((0, 'auv0', TOPSIDE, b'x', -1.0), 'range_m'),
    ((0, 'auv0', TOPSIDE, b'x', float('nan')), 'range_m'),
])
def test_send_refuses_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        channel().send(*args)


# --- queue and counters ----------------------------------------------------------------------------

def test_pop_due_returns_arrivals_by_time_then_send_order_and_removes_them():
    ch = channel(bit_rate_bps=8000.0, near_range_m=1e4, max_range_m=2e4)     # 1 ms per byte, no loss
    far = ch.send(0, 'auv0', TOPSIDE, bytes(10), 3000.0)        # arrives 2.010 s
    near = ch.send(0, 'auv1', TOPSIDE, bytes(10), 1500.0)       # 1.010 s
    tie_a = ch.send(5_000_000, 'auv2', TOPSIDE, bytes(5), 1500.0)   # 1.010 s too, sent later
    tie_b = ch.send(0, TOPSIDE, 'auv2', bytes(10), 1500.0)      # 1.010 s, sent after tie_a
    assert [d.seq for d in (far, near, tie_a, tie_b)] == [0, 1, 2, 3]
    assert ch.pending == 4 and ch.next_arrival_ns() == 1_010_000_000
    assert ch.pop_due(1_009_999_999) == []
    assert ch.pop_due(1_010_000_000) == [near, tie_a, tie_b]
    assert ch.pop_due(2_009_999_999) == []
    assert ch.pop_due(10 * S) == [far]
    assert ch.pop_due(20 * S) == [] and ch.pending == 0 and ch.next_arrival_ns() is None


def test_link_stats_count_sent_lost_delivered_and_latency():
    ch = channel(bit_rate_bps=8000.0, loss_probability=0.0, near_range_m=1000.0, max_range_m=2000.0)
    ch.send(0, 'auv0', TOPSIDE, bytes(10), 1500.0)              # 10 ms + 1 s
    ch.send(S, 'auv0', TOPSIDE, bytes(20), 0.0)                 # 20 ms
    ch.send(S, 'auv0', TOPSIDE, bytes(20), 2500.0)              # beyond max range: lost
    ch.send(S, TOPSIDE, 'auv0', bytes(1), 750.0)                # 1 ms + 0.5 s
    up, down = ch.stats[('auv0', TOPSIDE)], ch.stats[(TOPSIDE, 'auv0')]
    assert (up.sent, up.delivered, up.lost, up.in_flight) == (3, 0, 1, 2)      # delivered when popped
    assert up.mean_latency_ns is None
    ch.pop_due(S + 20_000_000)
    assert (up.sent, up.delivered, up.lost, up.in_flight) == (3, 2, 1, 0)
    assert (up.latency_sum_ns, up.latency_max_ns) == (1_010_000_000 + 20_000_000, 1_010_000_000)
    assert up.mean_latency_ns == 515_000_000
    assert (down.sent, down.delivered, down.lost) == (1, 0, 0)
    ch.pop_due(2 * S)
    assert (down.delivered, down.latency_sum_ns, down.latency_max_ns) == (1, 501_000_000, 501_000_000)


@pytest.mark.parametrize('field,value', [
    ('bit_rate_bps', 0.0), ('bit_rate_bps', float('inf')), ('max_frame_bytes', 0), ('max_frame_bytes', 32.0),
    ('sound_speed_mps', -1500.0), ('loss_probability', 1.5), ('loss_probability', -0.1),
    ('near_range_m', -1.0), ('near_range_m', 5000.0), ('max_range_m', 0.0), ('seed', -1), ('seed', 1.5),
])
def test_config_refuses_bad_fields_naming_them(field, value):
    kw = dict(bit_rate_bps=80.0, max_frame_bytes=64)
    kw[field] = value
    with pytest.raises(ValueError, match=f'ChannelConfig.{field}'):
        ChannelConfig(**kw)
