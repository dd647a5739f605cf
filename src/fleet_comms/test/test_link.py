"""The fleet's link (fleet_comms.link.AcousticLink) stepped over a few TDMA cycles: when each report
arrives (sent at its slot's start, frame time + range / c later, popped at the first step after), when
the topside is asked for plans and from when they play, which plan each vehicle plays (the late one
joined where it stands) and says it plays; and that a seed repeats its losses."""
import math

import numpy as np
import pytest

from fleet_comms import frames
from fleet_comms.channel import ChannelConfig
from fleet_comms.link import AcousticLink, LinkConfig

S = 1_000_000_000
MS = 1_000_000
STEP = 100 * MS
NAMES = ['auv0', 'auv1', 'auv2']
POSITIONS_NED = np.array([[150.0, 0.0, 0.0], [0.0, -300.0, 0.0], [0.0, 0.0, 450.0]])   # ranges 150, 300, 450 m
BIT_RATE = 5000.0
PLAN_STEPS = 80                       # 8 s: two cycles of 4 s


def link(loss=0.0, seed=0):
    """3 vehicle slots of 0.5 s, then the topside's of 2.5 s: a 4 s cycle; the topside modem at the origin."""
    channel = ChannelConfig(bit_rate_bps=BIT_RATE, max_frame_bytes=512, loss_probability=loss, seed=seed)
    return AcousticLink(NAMES, LinkConfig(0.5, 2.5, channel, (0.0, 0.0, 0.0), STEP, fallback_after_s=10.0))


def ceil_step(t_ns):
    return -(-t_ns // STEP) * STEP


def frame_ns(nbytes):
    return math.ceil(8 * nbytes * S / BIT_RATE)


def travel_ns(i):
    return round(float(np.linalg.norm(POSITIONS_NED[i])) / 1500.0 * S)


def plan_mu(plan_id, i):
    """Every row of the plan tells its plan, vehicle and step (all multiples of the frame's 1e-4 LSB)."""
    k = np.arange(PLAN_STEPS, dtype=float)[:, None]
    return np.hstack([np.full_like(k, 0.1 * plan_id), np.full_like(k, 0.01 * i), 0.001 * k])


def fly(lnk, until_s=12.0):
    """Step the link every 100 ms; a new plan id per topside slot. What arrived, was asked and played."""
    eta = POSITIONS_NED.copy()
    q = np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    nu, omega = np.zeros((3, 3)), np.zeros((3, 3))
    arrived, requests, played = [], [], {}
    for t in range(0, int(until_s * S) + 1, STEP):
        reports, request = lnk.begin_step(t, POSITIONS_NED, eta, q, nu, omega)
        arrived += [(t, r) for r in reports]
        plans = None
        if request is not None:
            requests.append(request)
            plan_id = len(requests)
            plans = [frames.PlanFrame(i, plan_id, request.start_ns, STEP, plan_mu(plan_id, i)) for i in range(3)]
        mu, sends = lnk.finish_step(t, POSITIONS_NED, plans)
        played[t] = (mu, sends)
    return arrived, requests, played


def test_each_report_arrives_frame_time_plus_range_over_c_after_its_slot_start():
    arrived, _, _ = fly(link())
    sent = sorted((c * 4 * S + i * S // 2, i) for c in range(3) for i in range(3))   # slot starts up to 12 s
    assert [(r.report.t_ns, r.vehicle_index) for _, r in arrived] == sent
    for popped_at, r in arrived:
        i = r.vehicle_index
        expected = r.report.t_ns + frame_ns(frames.REPORT_BYTES) + travel_ns(i)
        assert r.t_delivered_ns == expected
        assert popped_at == ceil_step(expected)
        np.testing.assert_array_equal(r.report.position_ned, POSITIONS_NED[i])
    assert [popped_at for popped_at, _ in arrived[:3]] == [200 * MS, 800 * MS, 1400 * MS]


def test_the_topside_is_asked_at_its_slot_for_plans_that_start_when_it_ends():
    _, requests, _ = fly(link())
    assert [(r.t_ns, r.start_ns, r.next_start_ns) for r in requests] == \
        [(c * 4 * S + 1500 * MS, (c + 1) * 4 * S, (c + 2) * 4 * S) for c in range(3)]


def test_a_slot_that_ends_between_steps_starts_its_plans_on_the_next_step():
    channel = ChannelConfig(bit_rate_bps=BIT_RATE, max_frame_bytes=512, loss_probability=0.0)
    lnk = AcousticLink(NAMES, LinkConfig(0.45, 2.53, channel, (0.0, 0.0, 0.0), STEP, fallback_after_s=10.0))
    eta, q = POSITIONS_NED.copy(), np.tile([1.0, 0.0, 0.0, 0.0], (3, 1))
    requests = [lnk.begin_step(t, eta, eta, q, np.zeros((3, 3)), np.zeros((3, 3)))[1] for t in range(0, 5 * S, STEP)]
    got = [r for r in requests if r is not None]
    # the slot runs 1.35-3.88 s: asked at the step 1.4 s, plans from 3.9 s; the next slot ends at 7.76 s
    assert [(r.t_ns, r.start_ns, r.next_start_ns) for r in got] == [(1400 * MS, 3900 * MS, 7800 * MS)]


def expected_plan_arrivals(requests):
    """(plan_id, vehicle) -> arrival: the topside's frames back to back from its request, each range / c on."""
    duration = frame_ns(frames.plan_bytes(PLAN_STEPS))
    return {(k + 1, i): r.t_ns + (i + 1) * duration + travel_ns(i) for k, r in enumerate(requests) for i in range(3)}


def expected_mu(arrivals, requests, i, t):
    """The newest plan vehicle i has (popped by t) whose start has come, at the step t is in; else 0."""
    held = [(r.start_ns, k + 1) for k, r in enumerate(requests) if arrivals[(k + 1, i)] <= t and r.start_ns <= t]
    if not held:
        return np.zeros(3), 0
    start, plan_id = max(held)
    row = (t - start) // STEP
    return (plan_mu(plan_id, i)[row] if row < PLAN_STEPS else np.zeros(3)), plan_id


def test_plans_sent_back_to_back_are_played_from_their_start_and_a_late_one_mid_way():
    arrived, requests, played = fly(link())
    arrivals = expected_plan_arrivals(requests)
    # auv2's first plan (the third frame) arrives after its 4 s start: 0.2 s late, so it is joined at step 2
    assert 4 * S < arrivals[(1, 2)] <= 4200 * MS
    np.testing.assert_allclose(played[4200 * MS][0][2], plan_mu(1, 2)[2], atol=1e-12)
    np.testing.assert_array_equal(played[4100 * MS][0][2], np.zeros(3))
    for t, (mu, sends) in played.items():
        assert sends.all()                                     # a plan or its course held (fallback 10 s)
        for i in range(3):
            np.testing.assert_allclose(mu[i], expected_mu(arrivals, requests, i, t)[0], atol=1e-12,
                                       err_msg=f'{NAMES[i]} at t = {t / S} s')
    for _, r in arrived:                                       # each report says the plan playing when sent
        assert r.report.plan_id == expected_mu(arrivals, requests, r.vehicle_index, r.report.t_ns)[1]
    assert {r.report.plan_id for _, r in arrived} == {0, 1, 2}


def pattern(lnk):
    arrived, _, played = fly(lnk, until_s=40.0)
    reports = [(r.vehicle_index, r.report.t_ns, r.t_delivered_ns) for _, r in arrived]
    mu = np.array([played[t][0] for t in sorted(played)])
    return reports, mu, {k: (s.sent, s.delivered, s.lost) for k, s in lnk.channel.stats.items()}


def test_a_seed_repeats_the_losses_and_another_seed_changes_them():
    first, again, other = pattern(link(0.4, seed=3)), pattern(link(0.4, seed=3)), pattern(link(0.4, seed=4))
    assert first[0] == again[0] and first[2] == again[2]
    np.testing.assert_array_equal(first[1], again[1])
    assert 0 < len(first[0]) < 30                              # 30 reports sent in 40 s: some lost, some not
    for sent, delivered, lost in first[2].values():
        assert sent - delivered - lost in (0, 1)               # at most the last frame still travelling
    assert first[0] != other[0]


@pytest.mark.parametrize('loss', [0.0, 1.0])
def test_the_counters_of_reports(loss):
    lnk = link(loss)
    arrived, _, _ = fly(lnk, until_s=11.9)                    # 3 cycles: 3 slots of each vehicle
    stats = {name: lnk.channel.stats[(name, 'topside')] for name in NAMES}
    assert all(s.sent == 3 for s in stats.values())
    assert len(arrived) == (9 if loss == 0.0 else 0) == lnk.reports_delivered
