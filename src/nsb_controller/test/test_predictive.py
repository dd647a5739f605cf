"""The topside planner over the acoustic link (nsb_controller.predictive): the double-integrator step is
exact, delayed reports rolled forward give the true states of a double-integrator fleet playing the
plans (a lost plan too, once a report says which plan played), the plans are what the centralized
supervisor commands on the same fleet (within the frame's mu LSB), the naive baseline holds one mu,
and the supervisor's save/restore round trip."""
import numpy as np
import pytest

from fleet_comms.frames import MU_LSB_MPS2, quantize_mu
from fleet_comms.plan_player import PlanPlayer
from nsb_controller.nsb import NsbSupervisor
from nsb_controller.predictive import HandPlanner, HandReport, double_integrator_step
from nsb_controller.tracks import TrackHistory
from sim_ideal import paper_scenario_config, paper_scenario_initial_state

S = 1_000_000_000
MS = 1_000_000
STEP = 100 * MS
DT = 0.1
CYCLE = 4 * S
HORIZON = 80                                   # 8 s plans: two cycles
REPORT_AT = (0, 500 * MS, 1000 * MS)           # each vehicle's slot in the cycle
TOPSIDE_AT = 1500 * MS                         # the topside's; its plans start at the cycle's end
REPORT_DELAY = (300 * MS, 400 * MS, 300 * MS)  # age of each report when the topside gets it
PLAN_DELAY = (800 * MS, 1600 * MS, 2400 * MS)  # plans in flight (all before their start, 2.5 s on)


def test_double_integrator_step_is_exact_for_piecewise_constant_mu():
    rng = np.random.default_rng(1)
    p0, v0 = rng.normal(size=3) * 10, rng.normal(size=3)
    dts = rng.uniform(0.05, 2.0, size=7)
    mus = rng.normal(size=(7, 3))
    p, v = p0, v0
    for dt, mu in zip(dts, mus):
        p, v = double_integrator_step(p, v, mu, dt)
    # closed form: each mu_k acts over [t_k, t_k + dt_k) and then its velocity carries on to T
    ends = np.cumsum(dts)
    T = ends[-1]
    p_closed = p0 + v0 * T + sum(mu * (0.5 * dt * dt + dt * (T - end)) for mu, dt, end in zip(mus, dts, ends))
    v_closed = v0 + (mus * dts[:, None]).sum(axis=0)
    np.testing.assert_allclose(p, p_closed, rtol=0, atol=1e-12 * max(1.0, np.abs(p_closed).max()))
    np.testing.assert_allclose(v, v_closed, rtol=0, atol=1e-12)


class Fleet:
    """Three exact double integrators (hand points over ground, the current in their velocity) that play
    the topside's plans with the vehicle's own rule (PlanPlayer); reports and plans delayed by fixed
    times, some plans lost; ``push``: (vehicle, from_ns, to_ns, accel) an acceleration the topside does not
    know of (without one the plans agree, so a lost plan would change nothing). ``shadow``: a centralized
    supervisor stepped on the same states every step from the first plan's start, the mu it would command
    quantized as a frame carries it."""

    def __init__(self, lost=(), push=None, naive=False, shadow=False):
        p0, v_rel0, current, self.obstacles = paper_scenario_initial_state()
        self.p, self.v = p0.copy(), v_rel0 + current
        self.tracks = TrackHistory()
        self.tracks.add(0, ['cylinder'], self.obstacles)
        self.planner = HandPlanner(NsbSupervisor(paper_scenario_config()), STEP, HORIZON, quantize_mu,
                                   stale_after_ns=20 * S, naive=naive)
        self.players = [PlanPlayer(fallback_after_ns=100 * S) for _ in range(3)]
        self.lost, self.push = set(lost), push
        self.central = NsbSupervisor(paper_scenario_config()) if shadow else None
        self.inbox = []                                # (due_ns, what, i, payload)
        self.truth, self.plan_sets, self.played, self.central_mu = {}, [], {}, {}

    def run(self, until_ns):
        t = 0
        while t < until_ns:
            self.step(t)
            t += STEP

    def step(self, t):
        self.truth[t] = (self.p.copy(), self.v.copy())
        for item in [item for item in self.inbox if item[0] <= t]:
            self.inbox.remove(item)
            _, what, i, payload = item
            if what == 'report':
                self.planner.report(i, payload)
            else:
                self.players[i].receive(payload.plan_id, payload.start_ns, payload.step_ns, payload.mu_ned[i])
        phase = t % CYCLE
        if phase in REPORT_AT:
            i = REPORT_AT.index(phase)
            playing = self.players[i].current(t)
            report = HandReport(t, self.p[i].copy(), self.v[i].copy(), playing[1] if playing else 0)
            self.inbox.append((t + REPORT_DELAY[i], 'report', i, report))
        if phase == TOPSIDE_AT and self.planner.ready():
            start = t - phase + CYCLE
            plans = self.planner.make_plans(start, start + CYCLE, self.tracks)
            self.plan_sets.append(plans)
            for i in range(3):
                if (plans.plan.plan_id, i) not in self.lost:
                    self.inbox.append((t + PLAN_DELAY[i], 'plan', i, plans.plan))
        mu = np.array([self.players[i].play(t)[0] for i in range(3)])
        self.played[t] = mu
        if self.central is not None and self.plan_sets and t >= self.plan_sets[0].plan.start_ns:
            out = self.central.step(self.p, self.v, self.tracks.at(t)[1], dt=DT)
            self.central_mu[t] = quantize_mu(out.mu_ned)
        pushed = mu.copy()
        if self.push is not None and self.push[1] <= t < self.push[2]:
            pushed[self.push[0]] += self.push[3]
        self.p, self.v = double_integrator_step(self.p, self.v, pushed, DT)


def prediction_errors(fleet):
    """(start, max |predicted - true| of p and v at the plan's start) of every plan made."""
    errors = []
    for plans in fleet.plan_sets:
        start = plans.plan.start_ns
        if start in fleet.truth:
            p, v = fleet.truth[start]
            errors.append((start, max(np.abs(plans.p_ned - p).max(), np.abs(plans.v_ned - v).max())))
    return errors


def test_reports_rolled_forward_through_the_plans_give_the_true_states():
    fleet = Fleet()
    fleet.run(40 * S)
    errors = prediction_errors(fleet)
    assert len(errors) == 9 and errors[0][0] == 4 * S
    assert max(e for _, e in errors) < 1e-9, errors
    # the fleet did move under the plans: a prediction that ignored them would be metres off
    p_start, v_start = fleet.truth[4 * S]
    assert np.abs(fleet.truth[36 * S][0] - (p_start + v_start * 32.0)).max() > 1.0


#: auv0 pushed over 2-3 s, after its report of 0 s: plan 1 (made at 1.5 s) mispredicts it, plan 2 (from
#: its report of 4 s) differs from plan 1's tail; auv1 never gets plan 2 (it starts at 8 s).
PUSH = (0, 2 * S, 3 * S, np.array([0.05, -0.03, 0.02]))
LOST = {(2, 1)}


def test_a_lost_plan_is_predicted_again_from_the_report_that_says_which_plan_played():
    fleet = Fleet(lost=LOST, push=PUSH)
    fleet.run(40 * S)
    errors = dict(prediction_errors(fleet))
    assert errors[4 * S] > 1e-3                       # the push was unknown when plan 1 was made
    # plan 3 is made at 9.5 s from auv1's report of 8.5 s, which says it still played plan 1
    assert errors[8 * S] < 1e-9 and errors[12 * S] < 1e-9
    assert max(e for start, e in errors.items() if start > 4 * S) < 1e-9, errors
    # the loss mattered: auv1 played plan 1's tail, not plan 2, from 8 s
    lossless = Fleet(push=PUSH)
    lossless.run(12 * S)
    assert np.abs(lossless.played[10 * S][1] - fleet.played[10 * S][1]).max() > 1e-3


def test_without_the_plan_id_in_the_report_a_lost_plan_would_be_mispredicted():
    """The converse (so the test above can fail): a planner told auv1 played the plan it lost is off."""
    fleet = Fleet(lost=LOST, push=PUSH)
    fleet.run(9500 * MS)                              # up to (not including) plan 3's slot
    report = fleet.planner.reports[1]
    assert report.plan_id == 1 and report.t_ns == 8500 * MS
    fleet.planner.reports[1] = HandReport(report.t_ns, report.p_ned, report.v_ned, 2)
    p, _ = fleet.planner.predict(12 * S)
    fleet.planner.reports[1] = report
    p_right, _ = fleet.planner.predict(12 * S)
    assert np.abs(p[1] - p_right[1]).max() > 1e-3


def test_the_plans_are_what_the_centralized_supervisor_commands_on_the_same_fleet():
    fleet = Fleet(shadow=True)
    fleet.run(60 * S)
    compared = sorted(fleet.central_mu)
    assert len(compared) == 560 and compared[0] == 4 * S
    diff = np.array([np.abs(fleet.played[t] - fleet.central_mu[t]).max() for t in compared])
    assert diff.max() <= MU_LSB_MPS2 * (1 + 1e-9), (diff.max(), compared[int(diff.argmax())])
    assert np.abs(np.array([fleet.played[t] for t in compared])).max() > 100 * MU_LSB_MPS2   # mu is not ~0


def test_the_naive_baseline_holds_one_update_on_the_stale_reports():
    fleet = Fleet(naive=True)
    fleet.run(12 * S)
    plans = fleet.plan_sets[-1]
    assert plans.plan.start_ns == 12 * S
    mu = plans.plan.mu_ned
    assert mu.shape == (3, HORIZON, 3)
    np.testing.assert_array_equal(mu, np.repeat(mu[:, :1], HORIZON, axis=1))
    np.testing.assert_array_equal(plans.p_ned, [r.p_ned for r in fleet.planner.reports])    # not rolled forward
    assert np.abs(mu).max() > 100 * MU_LSB_MPS2
    # and it is one NSB update over the whole cycle on the reports as they are
    nsb = NsbSupervisor(paper_scenario_config())
    for earlier in fleet.plan_sets[:-1]:
        nsb.step(earlier.p_ned, earlier.v_ned, fleet.tracks.at(earlier.plan.start_ns)[1], dt=4.0)
    out = nsb.step(plans.p_ned, plans.v_ned, fleet.tracks.at(12 * S)[1], dt=4.0)
    np.testing.assert_array_equal(mu[:, 0], quantize_mu(out.mu_ned))


def central_run(supervisor, steps, p, v, obstacles):
    outs = []
    for _ in range(steps):
        out = supervisor.step(p, v, obstacles, dt=DT)
        outs.append(out)
        p, v = double_integrator_step(p, v, out.mu_ned, DT)
    return outs, p, v


@pytest.mark.parametrize('until_s', [20.0, 120.0])      # before and while the obstacle is avoided
def test_save_and_restore_give_identical_subsequent_steps(until_s):
    p0, v_rel0, current, obstacles = paper_scenario_initial_state()
    nsb = NsbSupervisor(paper_scenario_config())
    outs, p, v = central_run(nsb, int(until_s / DT), p0, v_rel0 + current, obstacles)
    state = nsb.save_state()
    first, _, _ = central_run(nsb, 100, p, v, obstacles)
    nsb.restore_state(state)
    again, _, _ = central_run(nsb, 100, p, v, obstacles)
    for a, b in zip(first, again):
        assert (a.xi, a.oa_side, a.obstacle_avoidance_active) == (b.xi, b.oa_side, b.obstacle_avoidance_active)
        np.testing.assert_array_equal(a.mu_ned, b.mu_ned)
        np.testing.assert_array_equal(a.p_v_ned, b.p_v_ned)
    # without the restore the supervisor is 10 s further along: the round trip is what makes them equal
    later, _, _ = central_run(nsb, 1, p, v, obstacles)
    assert later[0].xi != first[0].xi
    if until_s > 100:
        assert any(o.obstacle_avoidance_active for o in first), 'the obstacle is not avoided in this window'
