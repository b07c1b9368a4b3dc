"""The compiled parts of the decentralised step: the looks of every vehicle kept apart, and PPP
for one vehicle on a map of its own."""

from __future__ import annotations

import numpy as np
from numba import njit

from hmapsearch import target as tgt
from hmapsearch.common import jitcache
from hmapsearch.planners import kernels as pk
from hmapsearch.sim import steps as st
from hmapsearch.vehicle import footprint_bounds, next_cell


@njit(cache=True, nogil=True)
def sense_looks(P, S, rng, cells, counts, mobile):  # pragma: no cover - compiled
    """Step 1 (:func:`hmapsearch.sim.steps.sense`, the same draws in the same order), each
    vehicle's looks kept apart: vehicle ``v``'s footprint cells in ``cells[v, :counts[v]]``
    (row-major, as the shared loop lists them) and ``mobile[v]`` whether they are looks
    without a find of the mobile target (a converging vehicle, or a detecting drive-search
    one, without a false alarm). The truth (static targets found, the arrival, false alarms)
    is counted in ``S.counters`` as in the shared loop. Returns whether the target was seen."""
    sn = P.sensing
    k = S.counters[st.K]
    mp, mt, pos = S.mp, S.mt, S.pos
    ny, nx = mp.shape
    ty = int(S.tstate[tgt.Y])
    tx = int(S.tstate[tgt.X])
    lk_r, lk_c, arad = P.clock.lk_r, P.clock.lk_c, P.clock.arad
    c = S.counters
    detected = False
    for v in range(pos.shape[0]):
        r0, r1, c0, c1 = footprint_bounds(pos[v, 0], pos[v, 1], sn.r, ny, nx)
        n = 0
        for i in range(r0, r1):
            for j in range(c0, c1):
                if mt[i, j] > 0.0:
                    c[st.STATIC_FOUND] += 1
                    mt[i, j] = 0.0
                mp[i, j] = 0.0
                cells[v, n, 0] = i
                cells[v, n, 1] = j
                n += 1
        counts[v] = n
        mobile[v] = False
        if (sn.conv[v] and c[st.KARR] < 0 and r0 - arad <= lk_r < r1 + arad
                and c0 - arad <= lk_c < c1 + arad):
            c[st.KARR] = k
        if not (sn.conv[v] or sn.drive_detects):
            continue
        if r0 <= ty < r1 and c0 <= tx < c1:
            if sn.pd >= 1.0 or rng.random() < sn.pd:
                detected = True
        elif sn.pfa > 0.0 and rng.random() < sn.pfa:
            c[st.FALSE_ALARMS] += 1
            continue  # an inconclusive look lowers nothing
        mobile[v] = True
    return detected


@njit(cache=True, nogil=True)
def plan_one(m, ahead, row, col, hd, horizon, r, flat_tol, present, npresent, future, nfuture,
             blocked, seen, stamp, path):  # pragma: no cover - compiled
    """One vehicle's turn by PPP (:func:`hmapsearch.planners.kernels.plan_lookahead` for one
    vehicle): on its own map ``m`` (and maps ahead ``ahead``), the cells ``present[:npresent]``
    where it believes the vehicles stand blocked, and the footprints of the cells
    ``future[:nfuture]`` (the paths it last heard from vehicles earlier in the order).
    Returns ``(turn, n)``: the cells of the path it shares are ``path[:n]`` (0 when it holds
    its course, as the shared planner shares nothing then)."""
    ny, nx = m.shape
    mmax = pk.map_max(m)
    if mmax <= 0.0:
        return pk.hold(row, col, hd, ny, nx), 0
    stamp[0] += 1
    bst = stamp[0]
    for q in range(npresent):
        blocked[present[q, 0], present[q, 1]] = bst
    for q in range(nfuture):
        r0, r1, c0, c1 = footprint_bounds(future[q, 0], future[q, 1], r, ny, nx)
        for i in range(r0, r1):
            for j in range(c0, c1):
                blocked[i, j] = bst
    prow = np.empty(horizon, dtype=np.int64)
    pcol = np.empty(horizon, dtype=np.int64)
    brow = np.empty(horizon, dtype=np.int64)
    bcol = np.empty(horizon, dtype=np.int64)
    best, bturn = pk.best_path(m, ahead, row, col, hd, horizon, r, blocked, bst, seen, stamp,
                               prow, pcol, brow, bcol)
    if best < 0.0:
        return pk.hold(row, col, hd, ny, nx), 0
    if best <= flat_tol * mmax:
        gr, gc = pk.first_at(m, mmax)
        turn = pk.steer(row, col, hd, gr, gc, ny, nx)
        rr, cc, _, _ = next_cell(row, col, hd, turn, ny, nx)
        path[0, 0] = rr
        path[0, 1] = cc
        return turn, 1
    for q in range(horizon):
        path[q, 0] = brow[q]
        path[q, 1] = bcol[q]
    return bturn, horizon


jitcache.package_only(globals())
