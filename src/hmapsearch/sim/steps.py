"""The step of a trial, written once (SPEC §4, §6-9), as compiled halves.

Within step ``k``:

1. every vehicle looks at its footprint (a detecting vehicle finds the target there with
   probability ``Pd``); the clock starts when a converging vehicle first covers the last-known
   position (:func:`sense`);
2. the density model advances, ``p(k+1) = normalise(FP(p(k)) ⊙ Mv(k))``, and the search map
   takes eq. 12 (:func:`hmapsearch.density.model.advance`); 1 and 2 with the clock are
   :func:`sense_advance`;
3. the planners choose a turn for each vehicle: drive-search vehicles PPP on the static prior
   (:func:`plan_drive`), converging vehicles the scenario's planner — compiled
   (:func:`plan_builtin`) or in Python — after the density predicted for the steps ahead has
   been computed, once, if that planner reads it (:func:`predict_ahead`);
4. the vehicles move one cell and the target moves on (:func:`move_target`).

:func:`run_steps` strings them together for the built-in planners; the Python engine calls the
same halves with its planner in between, so both give the same trial for the same seed.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from hmapsearch import target as tgt
from hmapsearch.common import jitcache
from hmapsearch.density.model import RESAMPLES, RESEEDS, advance, predict, start_density
from hmapsearch.planners import kernels as pk
from hmapsearch.planners.compiled import plan, start_planner
from hmapsearch.sim.setup import CLOCK_LAUNCH, CLOCK_REACH
from hmapsearch.vehicle import footprint_bounds, next_cell

# counter slots of TrialState.counters
K = 0  # the current step
KARR = 1  # the arrival step (-1 until a converging vehicle covers the last-known cell)
FALSE_ALARMS = 2
STATIC_FOUND = 3
FOUND = 4
KDET = 5  # the step of the first detection
STATUS = 6
DONE = 7
STEPS = 8  # steps simulated, once done
N_COUNTERS = 9
N_OUTCOME = 9  # the columns of outcome()

# status codes
OK = 0
NO_MASS = 1  # the density lost all its mass
BAD_MOVE = 2  # a planner's turn was not admissible
STOPPED = 3  # a tracker stopped the trial

#: A trial's mutable state: the density model's state ``ds``, the counters, the looked-at
#: cells (``sensed``, with ``sstamp`` marking cells already listed this step), stamped planner
#: scratch (``blocked``, ``seen``, ``stamp``), the compiled converging planner's own state
#: ``ps``, vehicles, the static maps, the search map, the target, and ``ahead``: the converging
#: planner's maps ahead (``(npred, ny, nx)``; the predicted densities, which a compiled planner
#: on the search map turns into eq. 12 advanced).
TrialState = namedtuple("TrialState", [
    "ds", "counters", "sensed", "sstamp", "blocked", "seen", "stamp", "ps", "pos", "head",
    "turns", "conv_out", "drive_out", "mp", "mt", "msm", "tstate", "ahead"])


@njit(cache=True, nogil=True)
def new_state(P, trng, rng):  # pragma: no cover - compiled
    """A fresh :class:`TrialState` from ``P.start`` (copied), the target placed with ``trng``;
    the density model's state starts from ``p0`` (a particle density's cloud is drawn with
    ``rng``, the sensor/planner stream that its steps draw from too; the diffusions draw
    nothing: :func:`hmapsearch.density.model.start_density`)."""
    st = P.start
    ny, nx = st.p0.shape
    m = st.pos.shape[0]
    r = P.sensing.r
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    counters[KARR] = -1
    counters[KDET] = -1
    tstate = np.zeros(tgt.N_STATE)
    S = TrialState(
        start_density(P.density, st.p0, rng), counters, np.empty((m * r * r, 2), dtype=np.int64),
        np.zeros((ny, nx), dtype=np.int64), np.zeros((ny, nx), dtype=np.int64),
        np.zeros((ny, nx), dtype=np.int64), np.zeros(1, dtype=np.int64),
        start_planner(P.planner.kernel, P), st.pos.copy(), st.head.copy(),
        np.zeros(m, dtype=np.int64),
        np.zeros(P.planner.conv_idx.shape[0], dtype=np.int64),
        np.zeros(P.planner.drive_idx.shape[0], dtype=np.int64),
        st.mp.copy(), st.mt.copy(), st.msm.copy(), tstate,
        np.zeros((P.planner.npred, ny, nx)))
    tp = P.target
    if tp.present:
        tgt.target_start(tstate, tp.h, tp.dirs, tp.jx, tp.jy, tp.half, tp.roads,
                         tp.speed, trng, tp.motion)  # a square on roads
    else:  # no target (a field plan): off the map, boxed in, so no look covers it
        tstate[tgt.X] = -1.0
        tstate[tgt.Y] = -1.0
        tstate[tgt.THETA] = np.nan
    return S


@njit(cache=True, nogil=True, inline="always")
def sense(P, S, rng):  # pragma: no cover - compiled
    """Step 1: the looks. Returns ``(detected, number of cells looked at without a find)``."""
    sn = P.sensing
    k = S.counters[K]
    mp, mt, pos = S.mp, S.mt, S.pos
    ny, nx = mp.shape
    ty = int(S.tstate[tgt.Y])
    tx = int(S.tstate[tgt.X])
    lk_r, lk_c, arad = P.clock.lk_r, P.clock.lk_c, P.clock.arad
    counters = S.counters
    detected = False
    n = 0
    for v in range(pos.shape[0]):
        r0, r1, c0, c1 = footprint_bounds(pos[v, 0], pos[v, 1], sn.r, ny, nx)
        # static targets (eq. 12: M ← M ⊙ Ms): every vehicle's sensor sees them
        for i in range(r0, r1):
            for j in range(c0, c1):
                if mt[i, j] > 0.0:
                    counters[STATIC_FOUND] += 1
                    mt[i, j] = 0.0
                mp[i, j] = 0.0
        if (sn.conv[v] and counters[KARR] < 0 and r0 - arad <= lk_r < r1 + arad
                and c0 - arad <= lk_c < c1 + arad):
            counters[KARR] = k
        if not (sn.conv[v] or sn.drive_detects):
            continue
        covers = r0 <= ty < r1 and c0 <= tx < c1
        if covers:
            if sn.pd >= 1.0 or rng.random() < sn.pd:
                detected = True
        elif sn.pfa > 0.0 and rng.random() < sn.pfa:
            counters[FALSE_ALARMS] += 1
            continue  # an inconclusive look lowers nothing
        for i in range(r0, r1):
            for j in range(c0, c1):
                if S.sstamp[i, j] != k + 1:
                    S.sstamp[i, j] = k + 1
                    S.sensed[n, 0] = i
                    S.sensed[n, 1] = j
                    n += 1
    return detected, n


@njit(cache=True, nogil=True, inline="always")
def _end(S, status, steps):  # pragma: no cover - compiled
    S.counters[STATUS] = status
    S.counters[STEPS] = steps
    S.counters[DONE] = 1


@njit(cache=True, nogil=True, inline="always")
def sense_advance(P, S, rng):  # pragma: no cover - compiled
    """Steps 1-2 and the clock. Returns False when the trial ends within this step."""
    c = S.counters
    k = c[K]
    detected, nsensed = sense(P, S, rng)
    if detected and c[FOUND] == 0:
        c[FOUND] = 1
        c[KDET] = k
        if P.clock.stop:
            _end(S, OK, k + 1)
            return False
    if not advance(P.density, S.ds, S.sensed, nsensed, S.msm, rng):
        _end(S, NO_MASS, k + 1)
        return False
    ck = P.clock
    if ck.kind == CLOCK_LAUNCH:
        clock = k
    elif ck.kind == CLOCK_REACH:
        clock = k - ck.k0
    else:
        clock = k - c[KARR] if c[KARR] >= 0 else -1
    if clock >= ck.max_steps - 1 or k >= ck.cap - 1:
        _end(S, OK, k + 1)
        return False
    return True


@njit(cache=True, nogil=True, inline="always")
def plan_drive(P, S):  # pragma: no cover - compiled
    """Step 3 for the drive-search vehicles: PPP on the static prior ``Mp``."""
    pl = P.planner
    pk.plan_lookahead(S.mp, S.ahead[:0], S.pos, S.head, pl.drive_idx, pl.drive_h, P.sensing.r,
                      pl.drive_tol, True, S.blocked, S.seen, S.stamp, S.drive_out)
    for q in range(pl.drive_idx.shape[0]):
        S.turns[pl.drive_idx[q]] = S.drive_out[q]


@njit(cache=True, nogil=True, inline="always")
def predict_ahead(P, S, rng):  # pragma: no cover - compiled
    """Before step 3 of the converging planner: the density predicted ``1 .. npred`` steps
    ahead into ``S.ahead``, once, only for a planner that reads it (``npred > 0``)."""
    n = P.planner.npred
    if n > 0:
        predict(P.density, S.ds, n, S.ahead, rng)


@njit(cache=True, nogil=True)
def sense_to_plan(P, S, rng):  # pragma: no cover - compiled
    """Steps 1-3 up to the converging planner, for a planner asked from Python: the looks,
    the density, the drive-search turns and the predictions (:func:`sense_advance`,
    :func:`plan_drive`, :func:`predict_ahead`; one compiled call). False when the trial ends
    within this step."""
    if not sense_advance(P, S, rng):
        return False
    plan_drive(P, S)
    predict_ahead(P, S, rng)
    return True


@njit(cache=True, nogil=True, inline="always")
def plan_builtin(P, S, rng):  # pragma: no cover - compiled
    """Step 3 for the converging vehicles, with the compiled planner of ``P.planner.kernel``
    (after :func:`predict_ahead`; :func:`hmapsearch.planners.compiled.plan`)."""
    pl = P.planner
    plan(pl.kernel, S.ps, P, S, rng, S.conv_out)
    for q in range(pl.conv_idx.shape[0]):
        S.turns[pl.conv_idx[q]] = S.conv_out[q]


@njit(cache=True, nogil=True, inline="always")
def move_target(P, S, trng):  # pragma: no cover - compiled
    """Step 4: the vehicles take ``S.turns``, the target moves on, the step count advances.
    Returns False (nobody moves, the trial ends) when a turn is not admissible."""
    pos, head, turns = S.pos, S.head, S.turns
    ny, nx = S.mp.shape
    for v in range(pos.shape[0]):
        t = turns[v]
        if t < -3 or t > 3 or not next_cell(pos[v, 0], pos[v, 1], head[v], t, ny, nx)[3]:
            _end(S, BAD_MOVE, S.counters[K] + 1)
            return False
    for v in range(pos.shape[0]):
        r, c, hh, _ = next_cell(pos[v, 0], pos[v, 1], head[v], turns[v], ny, nx)
        pos[v, 0] = r
        pos[v, 1] = c
        head[v] = hh
    tp = P.target
    tgt.target_step(S.tstate, tp.h, tp.dirs, tp.jx, tp.jy, tp.jrad, tp.roads, tp.speed,
                    trng, tp.motion)
    S.counters[K] += 1
    return True


@njit(cache=True, nogil=True)
def run_steps(P, S, kstop, trng, rng):  # pragma: no cover - compiled
    """Whole steps with the built-in planner until step ``kstop`` is reached or the trial
    ends (resumable: call again with a later ``kstop``)."""
    c = S.counters
    while c[DONE] == 0 and c[K] < kstop:
        if not sense_advance(P, S, rng):
            return
        plan_drive(P, S)
        predict_ahead(P, S, rng)
        plan_builtin(P, S, rng)
        if not move_target(P, S, trng):
            return


@njit(cache=True, nogil=True)
def outcome(S):  # pragma: no cover - compiled
    """``[found, k_detect, k_arrival, steps, false_alarms, static_found, status, resamples,
    reseeds]`` (the last two -1 for a density model that keeps no such counters: see
    :data:`hmapsearch.density.model.RESAMPLES`)."""
    c = S.counters
    out = np.full(N_OUTCOME, -1, dtype=np.int64)
    out[0] = c[FOUND]
    out[1] = c[KDET]
    out[2] = c[KARR]
    out[3] = c[STEPS]
    out[4] = c[FALSE_ALARMS]
    out[5] = c[STATIC_FOUND]
    out[6] = c[STATUS]
    if S.ds.stats.shape[0] > RESEEDS:  # a model that resamples (a particle cloud)
        out[7] = S.ds.stats[RESAMPLES]
        out[8] = S.ds.stats[RESEEDS]
    return out


@njit(cache=True, nogil=True)
def run_batch(P, trngs, rngs):  # pragma: no cover - compiled
    """Whole trials, each from a fresh state with its generator pair: one :func:`outcome`
    row per trial (a trial run alone is the same calls from Python: :class:`Trial`)."""
    out = np.empty((len(trngs), N_OUTCOME), dtype=np.int64)
    for b in range(len(trngs)):
        trng, rng = trngs[b], rngs[b]
        S = new_state(P, trng, rng)
        run_steps(P, S, np.iinfo(np.int64).max, trng, rng)
        out[b] = outcome(S)
    return out


jitcache.package_only(globals())  # a model or planner of the user's is compiled, not cached
