"""One vehicle's belief (:class:`hmapsearch.comms.belief.Belief`), by hand: a late look within
the window gives the belief it would have given on time, one older than the window is applied
when it arrives (counted), a look heard twice counts once."""

from __future__ import annotations

import numpy as np
from comms_helpers import rebuilt, setup_of

from hmapsearch.comms.belief import Belief
from hmapsearch.density.model import stepper_of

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
