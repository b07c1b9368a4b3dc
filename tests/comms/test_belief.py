"""One vehicle's belief (:mod:`hmapsearch.comms.belief`). By hand: a late look within the window
gives the belief it would have given on time, one older than the window is applied when it
arrives (counted), a look heard twice counts once. Beliefs shared while they agree: copy on
write when a vehicle first hears what the others of its group do not, shared again once they
agree again (by hand: a delayed look arrives; a broadcast every third step tells everyone
everything), and the same trial, bit for bit, as a belief per vehicle from the start."""

from __future__ import annotations

import math

import numpy as np
import pytest
from comms_helpers import rebuilt, setup_of

from hmapsearch.comms.belief import Belief, apply_looks, distinct, merge_agreeing
from hmapsearch.comms.engine import CommsTrial
from hmapsearch.density.model import stepper_of
from hmapsearch.sim import trial_seed

FIVE = {"vehicles": {"count": 5, "converging": 4}}
CHANNELS = [{"range": math.inf}, {"range": 6.0, "loss": 0.3}, {"latency": 3},
            {"range": 8.0, "loss": 0.5, "relay": True, "period": 2, "latency": 1},
            {"period": 3}, {"range": 8.0, "relay": True, "period": 2}]  # the last two re-merge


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


def test_what_the_first_vehicle_alone_hears_does_not_leak_into_the_others_copy():
    t = CommsTrial(setup_of({"range": math.inf}, **FIVE), trial_seed(7, 0))
    beliefs = list(t.beliefs)
    conv = [v for v in range(5) if beliefs[v].density]
    b0 = beliefs[conv[0]]
    cell = np.array([[3, 4]], dtype=np.int64)
    heard = [[] for _ in range(5)]
    heard[conv[0]] = [(0, 0, cell, True)]  # the first converging vehicle alone hears a look
    apply_looks(beliefs, heard)
    assert beliefs[conv[0]] is b0 and (0, 0) in b0.looks[0]
    rest = beliefs[conv[1]]
    assert rest is not b0 and all(beliefs[v] is rest for v in conv[1:])
    assert 0 not in rest.looks  # the copy was taken before the look went in


#: Two footprints on the road through the junction, at steps 2 and 6 (the other vehicle's).
MINE = {j: np.array([[12, 10], [12, 11]]) for j in range(12)}
THEIRS = {2: np.array([[11, 12], [12, 12], [13, 12]]), 6: np.array([[12, 14], [12, 15]])}


def _belief(setup, window: int) -> Belief:
    P = setup.params_for(False)
    return Belief(P, stepper_of(type(P.density)), density=True, window=window,
                  rng=np.random.default_rng(0))


def _log(theirs_at: dict[int, int]) -> dict[int, list]:
    """The looks of every step as the shared loop would list them: vehicle 0's own each step,
    vehicle 1's at the step ``theirs_at`` puts them (made at ``j``, counted at ``theirs_at[j]``)."""
    log = {j: [(0, MINE[j], True)] for j in range(12)}
    for j, at in theirs_at.items():
        log[at].append((1, THEIRS[j], True))
    return log


def _run(b: Belief, arrive: dict[int, int], steps: int = 12, *, twice: bool = False) -> None:
    """Vehicle 0's own look each step; vehicle 1's look of step ``j`` heard at ``arrive[j]``."""
    for k in range(steps):
        b.add(0, k, MINE[k], True)
        for j, at in arrive.items():
            if at == k:
                for _ in range(2 if twice else 1):
                    b.add(1, j, THEIRS[j], True)
        assert b.advance()


def test_a_late_look_within_the_window_gives_the_belief_of_the_look_on_time():
    setup = setup_of()
    b = _belief(setup, window=5)
    _run(b, {2: 6, 6: 9})  # 4 and 3 steps late
    p, msm = rebuilt(setup, _log({2: 2, 6: 6}), 12, lambda j, s: True)
    assert np.array_equal(b.p, p) and np.array_equal(b.msm, msm)
    assert b.late == 0
    late, _ = rebuilt(setup, _log({2: 6, 6: 9}), 12, lambda j, s: True)
    assert not np.array_equal(b.p, late)  # applying them on arrival is another belief


def test_a_look_older_than_the_window_is_applied_when_it_arrives_and_counted():
    setup = setup_of()
    b = _belief(setup, window=2)
    _run(b, {2: 6, 6: 7})  # 4 steps late: beyond the window; 1 step late: within it
    p, _ = rebuilt(setup, _log({2: 6, 6: 6}), 12, lambda j, s: True)
    assert np.array_equal(b.p, p)
    assert b.late == 1


def test_a_look_heard_twice_counts_once():
    setup = setup_of()
    once, twice = _belief(setup, window=5), _belief(setup, window=5)
    _run(once, {2: 4, 6: 6})
    _run(twice, {2: 4, 6: 6}, twice=True)  # relayed: heard again
    assert np.array_equal(once.p, twice.p) and np.array_equal(once.msm, twice.msm)


def _arrays(beliefs: list[Belief]) -> set[int]:
    """The distinct arrays the beliefs hold (static prior, density state, search map, kept
    states)."""
    held = [a for b in beliefs for a in (b.mp, *b.ds, b.msm, *(x for s in b._hist.values()
                                                               for x in s))]
    return {id(a) for a in held}


def _step(beliefs: list[Belief], heard) -> None:
    apply_looks(beliefs, heard)
    for b in distinct(beliefs):
        assert b.advance()


def _fed(setup, looks: dict[int, list]) -> Belief:
    """A belief of its own, fed ``looks[k]`` (``(sender, step, cells)``) at each step ``k``."""
    b = _belief(setup, window=2)
    for k in range(max(looks) + 1):
        for sender, j, cells in looks.get(k, []):
            b.add(sender, j, cells, True)
        assert b.advance()
    return b


def _same(a: Belief, b: Belief) -> bool:
    return all(np.array_equal(x, y) for x, y in ((a.mp, b.mp), (a.p, b.p), (a.msm, b.msm)))


def test_beliefs_that_agree_again_are_shared_again_until_a_look_parts_them():
    setup = setup_of()
    b = _belief(setup, window=2)
    beliefs = [b, b]  # two vehicles, one belief
    mine, theirs = MINE[0], THEIRS[2]
    _step(beliefs, [[(0, 0, mine, True)], []])  # step 0: vehicle 1 has not heard the look yet
    assert beliefs[0] is not beliefs[1] and merge_agreeing(beliefs) == 0
    _step(beliefs, [[], [(0, 0, mine, True)]])  # step 1: it arrives, 1 step late: replayed
    # each: prior, 2 density buffers, the buffer index, the (empty) counters, the search map,
    # and a density and search map for each of steps 0 and 1 (window 2): 9 arrays
    assert len(_arrays(beliefs)) == 2 * 9
    assert merge_agreeing(beliefs) == 1 and beliefs[0] is beliefs[1]
    assert len(_arrays(beliefs)) == 9
    assert _same(beliefs[0], _fed(setup, {0: [(0, 0, mine)], 1: []}))  # as if on time
    _step(beliefs, [[], [(1, 2, theirs, True)]])  # step 2: only vehicle 1 hears this one
    assert beliefs[0] is not beliefs[1] and merge_agreeing(beliefs) == 0
    # 6 arrays each of its own (5, and its state of step 2) + step 1's, still shared: 16
    assert len(_arrays(beliefs)) == 16
    assert _same(beliefs[0], _fed(setup, {0: [(0, 0, mine)], 2: []}))
    assert _same(beliefs[1], _fed(setup, {0: [(0, 0, mine)], 2: [(1, 2, theirs)]}))
    assert not _same(beliefs[0], beliefs[1])


def test_beliefs_of_the_same_looks_but_other_numbers_stay_apart():
    setup = setup_of()
    a = _fed(setup, {0: [(0, 0, MINE[0])], 1: []})
    b = a.copy()
    assert a.key() == b.key() and a.agrees(b)
    b.p[12, 12] = np.nextafter(b.p[12, 12], 1.0)  # one ulp: what a hash collision would hide
    beliefs = [a, b]
    assert a.key() == b.key() and merge_agreeing(beliefs) == 0 and beliefs[1] is b
    c, d = a.copy(), a.copy()  # both hear a late look: each would replay step 0
    for x in (c, d):
        x.add(1, 0, THEIRS[2], True)
    assert c.agrees(d)
    p0, msm0 = d._hist[0]
    p0 = p0.copy()
    p0[12, 12] = np.nextafter(p0[12, 12], 1.0)
    d._hist[0] = (p0, msm0)  # another state to replay from
    beliefs = [c, d]
    assert c.key() == d.key() and merge_agreeing(beliefs) == 0 and beliefs[1] is d


def test_two_vehicles_that_swap_their_delayed_looks_replay_once_on_one_belief():
    setup = setup_of()
    b = _belief(setup, window=2)
    beliefs = [b, b]
    mine, theirs = MINE[0], THEIRS[2]
    _step(beliefs, [[(0, 0, mine, True)], [(1, 0, theirs, True)]])  # step 0: each its own
    assert len(_arrays(beliefs)) == 2 * 7  # 5 each, and its state before step 0
    heard = [[(1, 0, theirs, True)], [(0, 0, mine, True)]]  # step 1: the messages arrive
    apply_looks(beliefs, heard)
    assert beliefs[0]._dirty == beliefs[1]._dirty == 0  # both would replay step 0
    assert merge_agreeing(beliefs) == 1 and beliefs[0] is beliefs[1]  # before the replay
    assert len(_arrays(beliefs)) == 7
    assert beliefs[0].advance()
    assert _same(beliefs[0], _fed(setup, {0: [(0, 0, mine), (1, 0, theirs)], 1: []}))


def test_a_broadcast_every_third_step_shares_the_beliefs_again_at_each(monkeypatch):
    """Range inf, loss 0, latency 0, period 3: at steps 0, 3, 6 ... every vehicle hears every
    look since the last broadcast, so the converging vehicles agree again (one belief, and the
    drive-search vehicle's); in between each knows its own looks only (five). At a broadcast
    the four converging beliefs replay steps 1 and 2 as one: 3 density steps, not 12."""
    t = CommsTrial(setup_of({"period": 3}, **FIVE), trial_seed(7, 0))
    steps = []
    one = Belief._advance_one
    monkeypatch.setattr(Belief, "_advance_one", lambda b, j: steps.append(j) or one(b, j))
    counts, done = [], []
    for k in range(12):
        steps.clear()
        t.run_until(k + 1)
        counts.append(len(distinct(t.beliefs)))
        done.append(len(steps))
    assert counts == [2, 5, 5] * 4
    assert done == [1, 4, 4] + [3, 4, 4] * 3
    monkeypatch.setattr(CommsTrial, "merge_beliefs", False)  # parted once, parted for good
    u = CommsTrial(setup_of({"period": 3}, **FIVE), trial_seed(7, 0))
    u.run_until(12)
    assert len(distinct(u.beliefs)) == 5
    assert all(np.array_equal(x.p, y.p) for x, y in zip(t.beliefs, u.beliefs, strict=True)
               if x.density)
