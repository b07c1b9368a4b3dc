"""Beliefs shared while they agree: copy on write when a vehicle first hears what the others of
its group do not, and the same trial, bit for bit, as a belief per vehicle from the start."""

from __future__ import annotations

import math

import numpy as np
import pytest
from comms_helpers import setup_of

from hmapsearch.comms.belief import apply_looks, distinct
from hmapsearch.comms.engine import CommsTrial
from hmapsearch.sim import trial_seed

FIVE = {"vehicles": {"count": 5, "converging": 4}}
CHANNELS = [{"range": math.inf}, {"range": 6.0, "loss": 0.3}, {"latency": 3},
            {"range": 8.0, "loss": 0.5, "relay": True, "period": 2, "latency": 1}]


def _pair(monkeypatch, comms, seed):
    setup = setup_of(comms, **FIVE)
    shared = CommsTrial(setup, seed)
    monkeypatch.setattr(CommsTrial, "share_beliefs", False)
    own = CommsTrial(setup, seed)
    monkeypatch.undo()
    return shared, own


@pytest.mark.parametrize("comms", CHANNELS)
def test_sharing_beliefs_gives_the_trial_of_a_belief_per_vehicle(monkeypatch, comms):
    for i in range(2):
        a, b = _pair(monkeypatch, comms, trial_seed(7, i))
        assert len(distinct(b.beliefs)) == 5
        while not a.done:
            a.run_until(a.k + 1)
            b.run_until(b.k + 1)
            assert (a.k, a.done) == (b.k, b.done)
            assert np.array_equal(a.positions, b.positions)
            for x, y in zip(a.beliefs, b.beliefs, strict=True):
                assert np.array_equal(x.mp, y.mp)
                if y.density:
                    assert np.array_equal(x.p, y.p)
                    assert np.array_equal(x.msm, y.msm)
                    assert x.late == y.late
        ra, rb = a.result(), b.result()
        assert (ra.found, ra.T, ra.steps) == (rb.found, rb.T, rb.steps)


def test_a_perfect_channel_keeps_one_belief_and_a_limited_one_copies(monkeypatch):
    a, _ = _pair(monkeypatch, {"range": math.inf}, trial_seed(7, 0))
    a.run_until(20)
    assert len(distinct(a.beliefs)) == 2  # the converging vehicles', the drive-search one's
    c, _ = _pair(monkeypatch, {"range": 6.0, "loss": 0.3}, trial_seed(7, 0))
    c.run_until(20)
    assert len(distinct(c.beliefs)) == 5


def test_a_vehicle_that_hears_more_gets_a_copy_and_the_others_keep_theirs():
    t = CommsTrial(setup_of({"range": math.inf}, **FIVE), trial_seed(7, 0))
    beliefs = list(t.beliefs)
    conv = [v for v in range(5) if beliefs[v].density]
    b0 = beliefs[conv[0]]
    b0.mp[3, 4] = 0.5  # a static prior there, for the look to clear
    cell = np.array([[3, 4]], dtype=np.int64)
    heard = [[] for _ in range(5)]
    heard[conv[-1]] = [(0, 0, cell, True)]  # the last converging vehicle alone hears a look
    apply_looks(beliefs, heard)
    assert all(beliefs[v] is b0 for v in conv[:-1])
    assert beliefs[conv[-1]] is not b0
    assert b0.mp[3, 4] == 0.5  # the original is untouched
    assert beliefs[conv[-1]].mp[3, 4] == 0.0
    assert (0, 0) in beliefs[conv[-1]].looks[0] and 0 not in b0.looks
