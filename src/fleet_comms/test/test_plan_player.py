"""The vehicle side of the link (fleet_comms.plan_player): which step of which plan a vehicle plays at t,
a pending plan waits for its start, a late one is joined where it stands, a repeated id is ignored,
and without a plan the vehicle holds its course (mu = 0) for fallback_after, then sends nothing."""
import numpy as np
import pytest

from fleet_comms.plan_player import PlanPlayer, played_mu

MS = 1_000_000
STEP = 100 * MS


def ramp(steps, scale=1.0):
    """A plan whose row k is (k, -k, 2k) * scale: every row tells its index."""
    k = np.arange(steps, dtype=float)[:, None]
    return np.hstack([k, -k, 2 * k]) * scale


@pytest.mark.parametrize('t_ns, row', [
    (1000 * MS, 0), (1000 * MS + 1, 0), (1099 * MS, 0),      # zero-order hold over the whole step
    (1100 * MS, 1), (1350 * MS, 3), (1499 * MS + 999_999, 4),
])
def test_played_mu_is_the_step_t_is_in(t_ns, row):
    np.testing.assert_array_equal(played_mu(ramp(5), 1000 * MS, STEP, t_ns), ramp(5)[row])


@pytest.mark.parametrize('t_ns', [999 * MS, 1000 * MS - 1, 1500 * MS, 2000 * MS, 0])
def test_played_mu_is_none_outside_the_plan(t_ns):
    assert played_mu(ramp(5), 1000 * MS, STEP, t_ns) is None


def test_the_newest_plan_whose_start_has_come_plays_and_a_pending_one_waits():
    player = PlanPlayer(fallback_after_ns=10_000 * MS)
    player.receive(1, 0, STEP, ramp(30, 1.0))
    player.receive(2, 1000 * MS, STEP, ramp(30, 10.0))       # received early: waits for its start
    mu, plan_id = player.play(900 * MS)
    assert plan_id == 1
    np.testing.assert_array_equal(mu, ramp(30)[9])
    mu, plan_id = player.play(1000 * MS)
    assert plan_id == 2
    np.testing.assert_array_equal(mu, ramp(30, 10.0)[0])
    mu, plan_id = player.play(1200 * MS)
    assert plan_id == 2
    np.testing.assert_array_equal(mu, ramp(30, 10.0)[2])


def test_an_older_plan_received_later_does_not_take_over():
    player = PlanPlayer(fallback_after_ns=10_000 * MS)
    player.receive(7, 1000 * MS, STEP, ramp(30, 10.0))
    player.receive(6, 0, STEP, ramp(30, 1.0))                # out of order: sorted by start
    assert player.play(1100 * MS)[1] == 7
    assert player.play(500 * MS)[1] == 6


def test_a_late_plan_is_joined_where_it_stands():
    player = PlanPlayer(fallback_after_ns=10_000 * MS)
    player.receive(3, 2000 * MS, STEP, ramp(40, 1.0))        # arrives at 2.7 s, 7 steps after its start
    mu, plan_id = player.play(2700 * MS)
    assert plan_id == 3
    np.testing.assert_array_equal(mu, ramp(40)[7])


def test_a_repeated_plan_id_is_ignored():
    player = PlanPlayer(fallback_after_ns=10_000 * MS)
    player.receive(4, 0, STEP, ramp(30, 1.0))
    player.receive(4, 500 * MS, STEP, ramp(30, 99.0))        # the same id again: not a new plan
    assert len(player.plans) == 1
    mu, plan_id = player.play(600 * MS)
    assert plan_id == 4
    np.testing.assert_array_equal(mu, ramp(30)[6])


def test_only_the_newest_plans_are_kept():
    player = PlanPlayer(fallback_after_ns=0, kept=2)
    for plan_id in (1, 2, 3):
        player.receive(plan_id, plan_id * 1000 * MS, STEP, ramp(30))
    assert [plan[1] for plan in player.plans] == [2, 3]
    assert player.current(1500 * MS) is None                  # plan 1 is gone


def test_without_a_plan_it_holds_course_for_fallback_after_then_sends_nothing():
    player = PlanPlayer(fallback_after_ns=1000 * MS)
    for t in range(0, 1001 * MS, STEP):                       # nothing ever received: since the first step
        mu, plan_id = player.play(t)
        np.testing.assert_array_equal(mu, np.zeros(3))
        assert plan_id == 0
    assert player.play(1100 * MS) == (None, 0)


def test_after_a_plan_runs_out_the_fallback_counts_from_its_last_step():
    player = PlanPlayer(fallback_after_ns=1000 * MS)
    player.receive(5, 0, STEP, ramp(5, 1.0) + 1.0)            # steps at 0..400 ms, no row is zero
    assert player.play(400 * MS)[0] is not None and player.play(400 * MS)[0][0] == 5.0
    for t in (500 * MS, 900 * MS, 1400 * MS):                 # ran out: mu = 0, still plan 5's id
        mu, plan_id = player.play(t)
        np.testing.assert_array_equal(mu, np.zeros(3))
        assert plan_id == 5
    mu, plan_id = player.play(1500 * MS)                      # 1.1 s after the last played step
    assert mu is None and plan_id == 5
    player.receive(6, 1500 * MS, STEP, ramp(5, 1.0) + 2.0)    # a new plan ends the fallback
    mu, plan_id = player.play(1600 * MS)
    assert plan_id == 6
    np.testing.assert_array_equal(mu, ramp(5)[1] + 2.0)
