"""Compiled planning kernels shared by the Python planners and the compiled trial loop.

Every kernel writes one turn ``δ ∈ {-3..3}`` per planned vehicle into ``out`` and never
returns an inadmissible one (a move off the map).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from hmapsearch.vehicle import TURNS, footprint_bounds, next_cell

NTURN = 7
#: A goal-list entry that is no goal: the vehicle forgets what it has seen (:func:`plan_goals`).
FORGET = (-1, -1)

# The compiled planners' kernels as the trial loop calls them: hmapsearch.planners.compiled.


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


@njit(cache=True, nogil=True, inline="always")
def _block_present(pos, blocked, stamp):  # pragma: no cover - compiled
    """*Present*: a fresh stamp in ``blocked`` on every vehicle's cell; returns the stamp."""
    stamp[0] += 1
    bst = stamp[0]
    for v in range(pos.shape[0]):
        blocked[pos[v, 0], pos[v, 1]] = bst
    return bst


@njit(cache=True, nogil=True, inline="always")
def _block_path(rows, cols, n, r, blocked, bst):  # pragma: no cover - compiled
    """*Predicted future*: the footprints of the first ``n`` cells of a chosen path blocked."""
    ny, nx = blocked.shape
    for step in range(n):
        r0, r1, c0, c1 = footprint_bounds(rows[step], cols[step], r, ny, nx)
        for i in range(r0, r1):
            for j in range(c0, c1):
                blocked[i, j] = bst


@njit(cache=True, nogil=True)
def plan_lookahead(m, ahead, pos, head, order, horizon, r, flat_tol, share_future, blocked,
                   seen, stamp, out):  # pragma: no cover - compiled
    """PPP by surrogate optimisation (SPEC §8), and the greedy planner (``horizon = 1``).

    Each vehicle of ``order`` in turn scores every path of ``horizon`` admissible moves by the
    mass its footprints would cover, each cell counted once (at its first visit); the first
    move of the best path is taken. A path's first step is scored on ``m``; with an empty
    ``ahead`` (``(0, ny, nx)``) so is every step, else step ``j >= 2`` on ``ahead[j - 2]``, the
    map ``j - 1`` steps ahead (time-indexed PPP; ``ahead`` holds ``>= horizon - 1`` maps).
    *Present*: the cells where vehicles stand now count zero. *Predicted future*: with
    ``share_future``, the cells of the paths chosen by earlier vehicles count zero. When the
    best score is at most ``flat_tol`` times the largest value of ``m``, the vehicle steers
    toward the highest cell of ``m`` instead; on an all-zero map it holds its course.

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
    bst = _block_present(pos, blocked, stamp)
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
        best, bturn = _best_path(m, ahead, row, col, hd, horizon, r, blocked, bst, seen, stamp,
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
            _block_path(brow, bcol, blen, r, blocked, bst)


@njit(cache=True, nogil=True)
def _best_path(m, ahead, row, col, hd, horizon, r, blocked, bst, seen, stamp, prow, pcol, brow,
               bcol):  # pragma: no cover - compiled
    """The best of the ``7**horizon`` paths from ``(row, col, hd)``: ``(score, first turn)``,
    its cells in ``brow, bcol``; score -1 when no path of that length stays on the map.

    A path scores the mass under its footprints (step ``j`` on ``m`` or ``ahead[j - 2]``, see
    :func:`plan_lookahead`), each cell once (``seen`` holds the path's stamp), cells holding
    ``bst`` in ``blocked`` excluded.
    """
    timed = ahead.shape[0] > 0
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
        if timed:  # the loops written out: through a helper Numba compiles them 2.7 x slower
            for step in range(horizon):
                r0, r1, c0, c1 = footprint_bounds(prow[step], pcol[step], r, ny, nx)
                if step == 0:
                    for i in range(r0, r1):
                        for j in range(c0, c1):
                            if seen[i, j] != sst and blocked[i, j] != bst:
                                seen[i, j] = sst
                                score += m[i, j]
                else:
                    a = ahead[step - 1]
                    for i in range(r0, r1):
                        for j in range(c0, c1):
                            if seen[i, j] != sst and blocked[i, j] != bst:
                                seen[i, j] = sst
                                score += a[i, j]
        else:  # plain PPP apart: a branch per step would cost it 5 %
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


#: The best path from one vehicle's cell (:func:`_best_path`), for planners that plan one
#: vehicle at a time on a belief of its own (:mod:`hmapsearch.comms`).
best_path = _best_path


@njit(cache=True, nogil=True, inline="always")
def _accumulate(prev, pq, h, cinv, oq):  # pragma: no cover - compiled
    ny, nx = oq.shape
    for i in range(ny):
        for j in range(nx):
            oq[i, j] = prev[i, j] + pq[i, j] * h[i, j] * cinv


@njit(cache=True, nogil=True)
def search_ahead(msm, h, cinv, pred, n, out):  # pragma: no cover - compiled
    r"""Eq. 12's search map advanced ``1 .. n`` steps without looks (``Ms = 1``, ``Mv = H``)
    on the predicted densities: ``out[0] = M + pred[0] ⊙ H / c`` and
    ``out[j] = out[j - 1] + pred[j] ⊙ H / c``. ``out`` may be ``pred`` itself (each cell is
    read before it is written)."""
    for q in range(n):
        if q == 0:
            _accumulate(msm, pred[0], h, cinv, out[0])
        else:
            _accumulate(out[q - 1], pred[q], h, cinv, out[q])


#: The beam of :func:`plan_beam`: two generations (``[2, width, ...]``) of paths (cells per
#: step, the heading at the end, the score, the code: the turns' indices as base-7 digits, the
#: first the most significant), and the candidates kept for the next (``k*``, best first).
_Beam = namedtuple("_Beam", ["row", "col", "head", "score", "code", "kpar", "krow", "kcol",
                             "khead", "kscore", "kcode"])


@njit(cache=True, nogil=True)
def _new_beam(width, horizon):  # pragma: no cover - compiled
    i2 = np.empty((2, width, horizon), dtype=np.int64)
    i1 = np.empty(width, dtype=np.int64)
    return _Beam(i2, i2.copy(), np.empty((2, width), dtype=np.int64), np.empty((2, width)),
                 np.empty((2, width), dtype=np.int64), i1, i1.copy(), i1.copy(), i1.copy(),
                 np.empty(width), i1.copy())


@njit(cache=True, nogil=True, inline="always")
def _keep(bm, kn, width, par, rr, cc, hh, score, code):  # pragma: no cover - compiled
    """Insert a candidate into the kept list, ordered by score (higher first), then code (lower
    first: the order in which PPP meets paths, so ties break alike); at most ``width`` kept.
    Returns the new count."""
    if kn == width:
        last = kn - 1
        if not (score > bm.kscore[last] or (score == bm.kscore[last] and code < bm.kcode[last])):
            return kn
        q = last
    else:
        q = kn
        kn += 1
    while q > 0 and (score > bm.kscore[q - 1] or (score == bm.kscore[q - 1]
                                                   and code < bm.kcode[q - 1])):
        bm.kpar[q] = bm.kpar[q - 1]
        bm.krow[q] = bm.krow[q - 1]
        bm.kcol[q] = bm.kcol[q - 1]
        bm.khead[q] = bm.khead[q - 1]
        bm.kscore[q] = bm.kscore[q - 1]
        bm.kcode[q] = bm.kcode[q - 1]
        q -= 1
    bm.kpar[q] = par
    bm.krow[q] = rr
    bm.kcol[q] = cc
    bm.khead[q] = hh
    bm.kscore[q] = score
    bm.kcode[q] = code
    return kn


@njit(cache=True, nogil=True)
def _expand(mm, bm, cur, n, d, row, col, r, blocked, bst, width):  # pragma: no cover - compiled
    """Depth ``d`` of the beam: every path of generation ``cur`` (``n`` of them) extended by
    each admissible move, scored on ``mm`` (cells of the path's earlier footprints and blocked
    cells excluded); the best ``width`` are kept in ``bm.k*``. Returns how many."""
    ny, nx = mm.shape
    kn = 0
    for b in range(n):
        pr = row if d == 0 else bm.row[cur, b, d - 1]
        pc = col if d == 0 else bm.col[cur, b, d - 1]
        for t in range(NTURN):
            rr, cc, hh, ok = next_cell(pr, pc, bm.head[cur, b], TURNS[t], ny, nx)
            if not ok:
                continue
            score = bm.score[cur, b]
            r0, r1, c0, c1 = footprint_bounds(rr, cc, r, ny, nx)
            for i in range(r0, r1):
                for j in range(c0, c1):
                    if blocked[i, j] == bst:
                        continue
                    fresh = True
                    for s in range(d):  # each cell counts once, at its first visit
                        a0, a1, b0, b1 = footprint_bounds(bm.row[cur, b, s], bm.col[cur, b, s],
                                                          r, ny, nx)
                        if a0 <= i < a1 and b0 <= j < b1:
                            fresh = False
                            break
                    if fresh:
                        score += mm[i, j]
            kn = _keep(bm, kn, width, b, rr, cc, hh, score, bm.code[cur, b] * NTURN + t)
    return kn


@njit(cache=True, nogil=True)
def _beam_search(m, ahead, bm, row, col, hd, horizon, r, blocked, bst
                 ):  # pragma: no cover - compiled
    """The beam's best path from ``(row, col, hd)``; returns its generation (its cells are
    ``bm.row[g, 0]``, ``bm.col[g, 0]``, its score ``bm.score[g, 0]``), or -1 when no path of
    ``horizon`` moves stays on the map."""
    width = bm.kpar.shape[0]
    timed = ahead.shape[0] > 0
    cur, n = 0, 1
    bm.head[0, 0] = hd
    bm.score[0, 0] = 0.0
    bm.code[0, 0] = 0
    for d in range(horizon):
        if d == 0 or not timed:
            kn = _expand(m, bm, cur, n, d, row, col, r, blocked, bst, width)
        else:
            kn = _expand(ahead[d - 1], bm, cur, n, d, row, col, r, blocked, bst, width)
        if kn == 0:
            return -1
        nxt = 1 - cur
        for q in range(kn):
            b = bm.kpar[q]
            for s in range(d):
                bm.row[nxt, q, s] = bm.row[cur, b, s]
                bm.col[nxt, q, s] = bm.col[cur, b, s]
            bm.row[nxt, q, d] = bm.krow[q]
            bm.col[nxt, q, d] = bm.kcol[q]
            bm.head[nxt, q] = bm.khead[q]
            bm.score[nxt, q] = bm.kscore[q]
            bm.code[nxt, q] = bm.kcode[q]
        cur, n = nxt, kn
    return cur


@njit(cache=True, nogil=True)
def plan_beam(m, ahead, pos, head, order, horizon, width, r, flat_tol, share_future, blocked,
              stamp, out):  # pragma: no cover - compiled
    """Beam search over look-ahead paths: :func:`plan_lookahead` with the ``7**horizon`` paths
    replaced by a beam of ``width``.

    Each vehicle of ``order`` in turn grows its paths one move at a time, scoring step ``j`` on
    ``m`` (``j = 1``, or every step with an empty ``ahead``) or on ``ahead[j - 2]``, and keeps
    the ``width`` best (ties: the order of :func:`plan_lookahead`, so a beam that prunes nothing
    chooses as PPP does); it takes the first move of the best path of ``horizon`` moves.
    *Present*, *predicted future* (``share_future``), the flat fallback and the scratch
    ``blocked``/``stamp`` are those of :func:`plan_lookahead`.
    """
    ny, nx = m.shape
    nv = order.shape[0]
    if nv == 0:
        return
    mmax = map_max(m)
    gr = -1
    gc = -1
    bst = _block_present(pos, blocked, stamp)
    bm = _new_beam(width, horizon)
    top = NTURN ** (horizon - 1)
    for oi in range(nv):
        v = order[oi]
        row, col, hd = pos[v, 0], pos[v, 1], head[v]
        if mmax <= 0.0:
            out[oi] = hold(row, col, hd, ny, nx)
            continue
        g = _beam_search(m, ahead, bm, row, col, hd, horizon, r, blocked, bst)
        if g < 0:
            out[oi] = hold(row, col, hd, ny, nx)
            continue
        blen = horizon
        if bm.score[g, 0] <= flat_tol * mmax:
            if gr < 0:
                gr, gc = first_at(m, mmax)
            out[oi] = steer(row, col, hd, gr, gc, ny, nx)
            rr, cc, _, _ = next_cell(row, col, hd, out[oi], ny, nx)
            bm.row[g, 0, 0] = rr
            bm.col[g, 0, 0] = cc
            blen = 1
        else:
            out[oi] = TURNS[bm.code[g, 0] // top]
        if share_future:
            _block_path(bm.row[g, 0], bm.col[g, 0], blen, r, blocked, bst)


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
