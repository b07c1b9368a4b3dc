"""Compiled planning kernels shared by the Python planners and the compiled trial loop.

Every kernel writes one turn ``δ ∈ {-3..3}`` per planned vehicle into ``out`` and never
returns an inadmissible one (a move off the map).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hmapsearch.vehicle import TURNS, footprint_bounds, next_cell

NTURN = 7
#: A goal-list entry that is no goal: the vehicle forgets what it has seen (:func:`plan_goals`).
FORGET = (-1, -1)

# The compiled planner kinds a planner class may declare (``Planner.compiled``); the compiled
# trial loop dispatches on them.
LOOKAHEAD = 0  # plan_lookahead on the search map or the density (PPP, greedy)
RANDOM = 1  # plan_random
GOALS = 2  # plan_goals on per-vehicle goal lists (exhaustive-road, -expanding, lawnmower)


@njit(cache=True, nogil=True, fastmath={"nnan", "ninf", "nsz"})
def map_max(m):  # pragma: no cover - compiled
    """The largest value of ``m`` (finite maps only). Eight running maxima break the
    dependency chain, so the loop vectorises: about 5 x a plain scan."""
    ny, nx = m.shape
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = -np.inf
    for i in range(ny):
        r = m[i]
        j = 0
        while j + 8 <= nx:
            a0 = max(a0, r[j])
            a1 = max(a1, r[j + 1])
            a2 = max(a2, r[j + 2])
            a3 = max(a3, r[j + 3])
            a4 = max(a4, r[j + 4])
            a5 = max(a5, r[j + 5])
            a6 = max(a6, r[j + 6])
            a7 = max(a7, r[j + 7])
            j += 8
        while j < nx:
            a0 = max(a0, r[j])
            j += 1
    return max(max(max(a0, a1), max(a2, a3)), max(max(a4, a5), max(a6, a7)))


@njit(cache=True, nogil=True)
def first_at(m, value):  # pragma: no cover - compiled
    """``(row, col)`` of the first cell (in row order) that holds ``value``."""
    ny, nx = m.shape
    for i in range(ny):
        for j in range(nx):
            if m[i, j] == value:
                return i, j
    return 0, 0


@njit(cache=True, nogil=True)
def steer(row, col, head, grow, gcol, ny, nx):  # pragma: no cover - compiled
    """The admissible turn that brings the vehicle closest to cell ``(grow, gcol)``.

    Closest in steps (Chebyshev distance, diagonal steps count one), then in straight-line
    distance, then the smaller turn (the order of ``TURNS``).
    """
    best = 99
    bd = 1 << 62
    be = 1 << 62
    for t in range(NTURN):
        turn = TURNS[t]
        r, c, _, ok = next_cell(row, col, head, turn, ny, nx)
        if not ok:
            continue
        d = max(abs(r - grow), abs(c - gcol))
        e = (r - grow) ** 2 + (c - gcol) ** 2
        if d < bd or (d == bd and e < be):
            bd, be, best = d, e, turn
    return best


@njit(cache=True, nogil=True)
def hold(row, col, head, ny, nx):  # pragma: no cover - compiled
    """Keep going straight, or take the smallest turn that stays on the map."""
    for t in range(NTURN):
        if next_cell(row, col, head, TURNS[t], ny, nx)[3]:
            return TURNS[t]
    return 0


@njit(cache=True, nogil=True)
def plan_lookahead(m, pos, head, order, horizon, r, flat_tol, share_future, blocked, seen,
                   stamp, out):  # pragma: no cover - compiled
    """PPP by surrogate optimisation (SPEC §8), and the greedy planner (``horizon = 1``).

    Each vehicle of ``order`` in turn scores every path of ``horizon`` admissible moves by the
    mass of ``m`` its footprints would cover, each cell counted once; the first move of the
    best path is taken. *Present*: the cells where vehicles stand now count zero. *Predicted
    future*: with ``share_future``, the cells of the paths chosen by earlier vehicles count
    zero. When the best score is at most ``flat_tol`` times the map's largest value, the vehicle
    steers toward the map's highest cell instead; on an all-zero map it holds its course.

    ``blocked`` and ``seen`` are int64 scratch arrays of the map's shape; ``stamp`` a 1-element
    int64 counter: a cell is blocked or seen while it holds the current stamp value.
    """
    ny, nx = m.shape
    nv = order.shape[0]
    if nv == 0:
        return
    # the map's highest value; its cell is looked up only when a vehicle needs it
    mmax = map_max(m)
    gr = -1
    gc = -1
    stamp[0] += 1
    bst = stamp[0]
    for v in range(pos.shape[0]):  # present: every vehicle's cell
        blocked[pos[v, 0], pos[v, 1]] = bst
    prow = np.empty(horizon, dtype=np.int64)
    pcol = np.empty(horizon, dtype=np.int64)
    brow = np.empty(horizon, dtype=np.int64)
    bcol = np.empty(horizon, dtype=np.int64)
    for oi in range(nv):
        v = order[oi]
        row, col, hd = pos[v, 0], pos[v, 1], head[v]
        if mmax <= 0.0:  # nothing to look for: hold the course (no path can score)
            out[oi] = hold(row, col, hd, ny, nx)
            continue
        best, bturn = _best_path(m, row, col, hd, horizon, r, blocked, bst, seen, stamp,
                                 prow, pcol, brow, bcol)
        blen = horizon
        if best < 0.0:  # no admissible path of this length: fall back to one move
            out[oi] = hold(row, col, hd, ny, nx)
            continue
        if best <= flat_tol * mmax:
            if gr < 0:
                gr, gc = first_at(m, mmax)
            out[oi] = steer(row, col, hd, gr, gc, ny, nx)
            rr, cc, _, _ = next_cell(row, col, hd, out[oi], ny, nx)
            brow[0] = rr
            bcol[0] = cc
            blen = 1
        else:
            out[oi] = bturn
        if share_future:
            for step in range(blen):
                r0, r1, c0, c1 = footprint_bounds(brow[step], bcol[step], r, ny, nx)
                for i in range(r0, r1):
                    for j in range(c0, c1):
                        blocked[i, j] = bst


@njit(cache=True, nogil=True)
def _best_path(m, row, col, hd, horizon, r, blocked, bst, seen, stamp, prow, pcol, brow, bcol
               ):  # pragma: no cover - compiled
    """The best of the ``7**horizon`` paths from ``(row, col, hd)``: ``(score, first turn)``,
    its cells in ``brow, bcol``; score -1 when no path of that length stays on the map.

    A path scores the mass of ``m`` under its footprints, each cell once (``seen`` holds the
    path's stamp), cells holding ``bst`` in ``blocked`` excluded.
    """
    ny, nx = m.shape
    npaths = NTURN**horizon
    best = -1.0
    bturn = 0
    for code in range(npaths):
        # decode: the first move is the most significant digit, so ties keep the earlier
        # path, whose first move is the straighter one
        rr, cc, hh = row, col, hd
        div = npaths // NTURN
        rem = code
        ok = True
        first = 0
        for step in range(horizon):
            digit = rem // div
            rem = rem % div
            div = max(div // NTURN, 1)
            turn = TURNS[digit]
            if step == 0:
                first = turn
            rr, cc, hh, ok = next_cell(rr, cc, hh, turn, ny, nx)
            if not ok:
                break
            prow[step] = rr
            pcol[step] = cc
        if not ok:
            continue
        stamp[0] += 1
        sst = stamp[0]
        score = 0.0
        for step in range(horizon):
            r0, r1, c0, c1 = footprint_bounds(prow[step], pcol[step], r, ny, nx)
            for i in range(r0, r1):
                for j in range(c0, c1):
                    if seen[i, j] != sst and blocked[i, j] != bst:
                        seen[i, j] = sst
                        score += m[i, j]
        if score > best:
            best = score
            bturn = first
            for step in range(horizon):
                brow[step] = prow[step]
                bcol[step] = pcol[step]
    return best, bturn


@njit(cache=True, nogil=True)
def plan_random(pos, head, order, ny, nx, rng, out):  # pragma: no cover - compiled
    """A uniformly random admissible move for each vehicle: the floor of the comparison."""
    ok = np.empty(NTURN, dtype=np.int64)
    for oi in range(order.shape[0]):
        v = order[oi]
        n = 0
        for t in range(NTURN):
            if next_cell(pos[v, 0], pos[v, 1], head[v], TURNS[t], ny, nx)[3]:
                ok[n] = TURNS[t]
                n += 1
        out[oi] = ok[rng.integers(0, n)]


@njit(cache=True, nogil=True)
def _mark_footprint(seen, row, col, r, ny, nx):  # pragma: no cover - compiled
    r0, r1, c0, c1 = footprint_bounds(row, col, r, ny, nx)
    for i in range(r0, r1):
        for j in range(c0, c1):
            seen[i, j] = True


@njit(cache=True, nogil=True)
def plan_goals(pos, head, order, goals, offsets, cursor, own_seen, r, ny, nx, out
               ):  # pragma: no cover - compiled
    """Follow a list of goal cells per vehicle, skipping those it has already sensed.

    Vehicle ``v``'s goals are ``goals[offsets[v]:offsets[v + 1]]``; ``cursor[v]`` is its place
    in them and ``own_seen[v]`` what it has sensed itself (vehicles do not share). An entry
    :data:`FORGET` (a negative row) is no goal: the vehicle forgets what it saw, all but the
    cells under it now, and goes on with the list (so that a later pattern may look at the
    same cells again). When a list is done, the vehicle forgets what it saw and starts it again.
    """
    for oi in range(order.shape[0]):
        v = order[oi]
        row, col = pos[v, 0], pos[v, 1]
        _mark_footprint(own_seen[v], row, col, r, ny, nx)
        start, end = offsets[v], offsets[v + 1]
        if end == start:
            out[oi] = hold(row, col, head[v], ny, nx)
            continue
        for _ in range(2):
            while cursor[v] < end:
                gr, gc = goals[cursor[v], 0], goals[cursor[v], 1]
                if gr < 0:  # FORGET
                    own_seen[v, :, :] = False
                    _mark_footprint(own_seen[v], row, col, r, ny, nx)
                elif not own_seen[v, gr, gc]:
                    break
                cursor[v] += 1
            if cursor[v] < end:
                break
            own_seen[v, :, :] = False  # list done: sweep again
            cursor[v] = start
        g = cursor[v]
        if g >= end:  # nothing but markers and the cells under it: hold the course
            out[oi] = hold(row, col, head[v], ny, nx)
            continue
        out[oi] = steer(row, col, head[v], goals[g, 0], goals[g, 1], ny, nx)
