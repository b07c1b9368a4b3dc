"""The decentralised trial: with a perfect channel it is the shared loop, bit for bit; late,
lost and absent messages give the beliefs their looks say."""

from __future__ import annotations

import math

import numpy as np
import pytest
from comms_helpers import rebuilt, setup_of

from hmapsearch.comms.engine import CommsTrial
from hmapsearch.errors import HmapsearchError
from hmapsearch.sim import Trial, run_trial, trial_seed

PERFECT = {"range": math.inf}


@pytest.mark.parametrize("planner", [{"name": "ppp"}, {"name": "ppp", "time_indexed": True},
                                     {"name": "greedy", "lookahead": None}])
def test_a_perfect_channel_is_the_shared_loop_bit_for_bit(planner):
    shared = setup_of(planner=planner)
    comms = setup_of(PERFECT, planner=planner)
    for i in range(3):
        seed = trial_seed(7, i)
        a, b = Trial(shared, seed, engine="python"), CommsTrial(comms, seed)
        while not a.done:
            a.run_until(a.k + 1)
            b.run_until(b.k + 1)
            assert b.k == a.k and b.done == a.done
            assert np.array_equal(a.positions, b.positions)
            for v in np.flatnonzero(comms.converging):
                assert np.array_equal(b.beliefs[v].p, a.density)
                assert np.array_equal(b.beliefs[v].msm, a.search_map)
        ra, rb = run_trial(shared, seed, record=True), run_trial(comms, seed, record=True)
        assert (ra.found, ra.T, ra.steps) == (rb.found, rb.T, rb.steps)
        assert np.array_equal(ra.paths, rb.paths)


def _arrival(j: int, period: int, latency: int) -> int:
    """The step at which a look of step ``j`` is heard (the next broadcast, plus latency)."""
    return -(-j // period) * period + latency


@pytest.mark.parametrize("latency,period", [(3, 1), (2, 3)])
def test_with_latency_and_no_loss_every_belief_is_the_shared_one_of_the_looks_arrived(
        latency, period):
    setup = setup_of({"latency": latency, "period": period})
    t = CommsTrial(setup, trial_seed(7, 0))
    t.run_until(30)
    k = t.k
    for v in np.flatnonzero(setup.converging):
        p, msm = rebuilt(setup, t.looks_log, k, lambda j, s, v=v: s == v or _arrival(
            j, period, latency) <= k - 1)
        assert np.array_equal(t.beliefs[v].p, p)
        assert np.array_equal(t.beliefs[v].msm, msm)
        assert t.beliefs[v].late == 0
    # and once the last look has arrived, every belief is the shared one of all the looks
    full, _ = rebuilt(setup, t.looks_log, k - latency - period, lambda j, s: True)
    for v in np.flatnonzero(setup.converging):
        mine, _ = rebuilt(setup, t.looks_log, k - latency - period,
                          lambda j, s, v=v: s == v or _arrival(j, period, latency) <= k - 1)
        assert np.array_equal(mine, full)


def test_without_communication_each_belief_is_its_own_looks_only():
    setup = setup_of({"loss": 1.0})
    t = CommsTrial(setup, trial_seed(7, 1))
    t.run_until(30)
    assert all(not who for _, _, who in t.channel.log)
    conv = np.flatnonzero(setup.converging)
    for v in conv:
        p, _ = rebuilt(setup, t.looks_log, t.k, lambda j, s, v=v: s == v)
        assert np.array_equal(t.beliefs[v].p, p)
    assert not np.array_equal(t.beliefs[conv[0]].p, t.beliefs[conv[1]].p)


def test_a_lost_message_is_never_applied():
    latency = 2
    setup = setup_of({"loss": 0.5, "latency": latency})
    t = CommsTrial(setup, trial_seed(7, 2))
    t.run_until(30)
    k = t.k
    heard = {(j, s, r) for j, s, who in t.channel.log for r in who}
    lost = {(j, s, r) for j, s, who in t.channel.log for r in range(3) if r != s and r not in who}
    assert lost and heard  # both happen in this trial
    for v in np.flatnonzero(setup.converging):
        keep = lambda j, s, v=v: s == v or ((j, s, v) in heard and j + latency <= k - 1)  # noqa
        p, _ = rebuilt(setup, t.looks_log, k, keep)
        assert np.array_equal(t.beliefs[v].p, p)
        for (s, j) in (key for known in t.beliefs[v].looks.values() for key in known):
            assert s == v or (j, s, v) in heard


def test_the_channel_draws_shift_no_other_draw():
    perfect = run_trial(setup_of(PERFECT), trial_seed(7, 3), record=True)
    lossy = run_trial(setup_of({"loss": 0.7, "range": 4.0}), trial_seed(7, 3), record=True)
    assert np.array_equal(perfect.target_path, lossy.target_path)
    again = run_trial(setup_of({"loss": 0.7, "range": 4.0}), trial_seed(7, 3), record=True)
    assert np.array_equal(lossy.paths, again.paths)


def test_the_compiled_engine_is_refused_and_a_driver_steps_the_decentralised_trial():
    setup = setup_of(PERFECT)
    with pytest.raises(HmapsearchError, match="engine 'compiled' with \\[comms\\]"):
        run_trial(setup, 0, engine="compiled")
    with pytest.raises(HmapsearchError, match="steps the decentralised trial"):
        Trial(setup, 0, engine="manual")  # the shared trial would ignore the channel
    t = CommsTrial(setup, 0, engine="manual")  # the environment's (hmapsearch.env.beliefs)
    with pytest.raises(HmapsearchError, match="stepped by its driver"):
        t.run_until(3)


def test_planners_without_a_decentralised_form_are_refused():
    with pytest.raises(HmapsearchError, match="planner 'lawnmower' has no decentralised form"):
        setup_of(PERFECT, planner={"name": "lawnmower", "lookahead": None})


def test_a_trial_is_the_same_whatever_batch_or_order_it_runs_in():
    """What one worker or many do: trial ``i`` depends on its seed alone."""
    from hmapsearch.sim import run_trials

    setup = setup_of({"loss": 0.3, "range": 8.0, "latency": 2})
    seeds = [trial_seed(7, i) for i in (4, 5)]
    alone = [run_trial(setup, s) for s in seeds]
    batch = run_trials(setup, seeds[::-1])[::-1]
    assert [(r.found, r.T, r.steps) for r in alone] == [(r.found, r.T, r.steps) for r in batch]
