"""Small hand-built scenes that pin PPP's three parts (SPEC §8): removing *past* (eq. 12's
accumulation), *present* (other vehicles' cells) or *predicted future* (earlier vehicles'
paths) changes the turn PPP chooses, so each of those mutations turns a test here red."""

from __future__ import annotations

import numpy as np

from hmapsearch.density.diffusion import BarrierDiffusion
from hmapsearch.planners import PPPPlanner, SimState
from hmapsearch.vehicle import next_cell

N = 11


def _state(m, pos, head, controlled, density=None) -> SimState:
    pos = np.asarray(pos, dtype=np.int64)
    ro = np.zeros((N, N))
    return SimState(k=0, density=m if density is None else density, search_map=m, hmap=ro,
                    prior=ro, positions=pos, headings=np.asarray(head, dtype=np.int64),
                    converging=np.ones(len(pos), dtype=bool), controlled=tuple(controlled),
                    last_known=(5, 5), footprint=1, rng=np.random.default_rng(0))


def _row_after(pos, head, turn) -> int:
    return int(next_cell(pos[0], pos[1], head, turn, N, N)[0])


def test_present_cells_of_other_vehicles_count_zero():
    m = np.zeros((N, N))
    m[5, 5] = 10.0  # vehicle 1 stands here, right ahead of vehicle 0
    m[6, 5:8] = 1.0  # less mass one row north
    state = _state(m, [(5, 4), (5, 5)], [0, 0], controlled=[0])
    turn = PPPPlanner().plan(state)[0]
    # without the zeroing, the straight path (through vehicle 1's cell, 10) would win
    assert turn != 0 and _row_after((5, 4), 0, turn) == 6


def test_predicted_future_of_earlier_vehicles_counts_zero():
    m = np.zeros((N, N))
    m[5, 4:9] = 1.0  # a row of mass ahead of both
    m[3, 4:9] = 0.4  # a weaker row south
    pos, head = [(5, 3), (4, 3)], [0, 0]
    turns = PPPPlanner().plan(_state(m, pos, head, controlled=[0, 1]))
    assert _row_after(pos[0], 0, turns[0]) == 5  # the first takes the strong row
    # the second finds that row claimed and heads for the weaker one instead of following
    assert _row_after(pos[1], 0, turns[1]) == 3

    class NoShare(PPPPlanner):
        share_future = False

    alone = NoShare().plan(_state(m, pos, head, controlled=[0, 1]))
    assert _row_after(pos[1], 0, alone[1]) == 5  # without sharing it would follow


def test_the_search_map_keeps_the_past():
    """Eq. 12 accumulates: a region long unvisited holds its old search-map mass, even when
    the density has moved away from it; PPP on the search map goes there."""
    h = np.ones((N, N))
    model = BarrierDiffusion()
    dp = model.params(h, cx=0.1, cy=0.1, nsub=1, absorbing=False, eps=1e-3, c=1.0)
    p = np.zeros((N, N))
    p[5, 8] = 1.0  # the density now: east of the vehicle
    past = np.zeros((N, N))
    past[5, 0:4] = 5.0  # accumulated west of the vehicle, not looked at since
    _, msm = model.step(dp, p, sensed=np.zeros((0, 2), np.int64), search_map=past)
    assert msm[5, 0:4].sum() >= 5.0 * 4  # kept (and grown by p ⊙ H / c), not replaced
    pos, head = [(5, 5)], [4]  # heading west
    turn = PPPPlanner(map="search").plan(_state(msm, pos, head, controlled=[0]))[0]
    assert turn == 0  # on to the past mass; on the density alone it would turn back east
    on_density = PPPPlanner(map="density").plan(
        _state(msm, pos, head, controlled=[0], density=model.step(dp, p)[0]))[0]
    assert on_density != 0


def test_ppp_shares_its_future_and_greedy_does_not():
    from hmapsearch.planners import GreedyPlanner

    assert PPPPlanner.share_future is True and GreedyPlanner.share_future is False
    assert GreedyPlanner().lookahead == 1
