r"""A particle density on the hospitability map (SPEC §11): a target density that knows the
target moves.

Each particle is a hypothetical target: a continuous position (cell units, ``x`` along the
columns, ``y`` along the rows), a heading, a speed drawn once from the prior ``[lo, hi]`` cells
per step, a motion model, and a weight. Particles move by the true target's own kernels
(:mod:`hmapsearch.target`): ``road`` drivers, ``random-heading`` walkers, or a ``mixed`` cloud of
both, with an optional per-step probability of a random turn (a reversal, on a plain road).
The map shapes them by the barrier rule: a particle never enters ``H = 0``, and a move into
another cell is taken with probability ``H / max H``; a refused move stays where it was.

A look is negative information: the weight of a particle in a looked-at cell is multiplied by
``1 - Pd``. When the effective sample size falls below ``ess · N`` the cloud is resampled
(``density.resampler``: systematic, stratified or multinomial), and each copy moved a little by
the ``density.regulariser`` (a jitter that stays on ``H > 0``, or one that stays in the copy's
cell; :mod:`hmapsearch.density.pfilter` holds these parts); when a look leaves almost no
weight, the cloud is drawn afresh from the motion model (the initial density advanced to the
current step) and the re-seed is counted. Binning the weights onto the grid gives the density
that planners and figures see.

Everything lives in plain arrays so that the kernels can run inside a compiled trial loop:

- ``state``: ``(N, N_PSTATE)`` float64, one row per particle: the target's state vector
  (``x, y, theta, cos theta, sin theta``; see :data:`hmapsearch.target.N_STATE`) then the
  particle's speed and motion code (:data:`hmapsearch.target.ROAD` or ``RANDOM_HEADING``);
- ``weights``: ``(N,)`` float64;
- ``counters``: ``(N_COUNTERS,)`` int64: steps taken, resamplings, re-seeds, then the log of
  the looks (``C_NLOG`` cells logged so far; the last :data:`LOG_CAP` of them kept from
  ``LOG0`` on as ``step, row, col``, a ring) that a re-seed on the looks replays;
- ``w``: ``(ny, nx)`` float64, ``H / max H`` (the acceptance of a move into each cell);
- ``cdf``: ``(ny * nx,)`` float64, the cumulative initial density on ``H > 0`` (row-major);
- ``dirs``: the road directions as a :func:`hmapsearch.target.direction_table`;
- ``params``: ``(N_PARAMS,)`` float64, see the ``P_*`` indices and
  :meth:`hmapsearch.density.cloud.ParticleModel.params`.

:class:`hmapsearch.density.cloud.ParticleDensity` holds one cloud with its work arrays and
calls the kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hmapsearch import target as tgt
from hmapsearch.density import pfilter as pf
from hmapsearch.density.pfilter import ess  # noqa: F401 - the ESS, as it was named here

# particle row: the target's state, then the speed and the motion code
SPEED = tgt.N_STATE
MOTION = tgt.N_STATE + 1
N_PSTATE = tgt.N_STATE + 2
# params vector
(P_JX, P_JY, P_JRAD, P_ROADS, P_LO, P_HI, P_TURN, P_ROAD_SHARE, P_ESS, P_JITTER,
 P_SPEED_JITTER, P_RESEED, P_RESAMPLER, P_REGULARISER, P_RESEED_FROM, P_PREDICT_N) = range(16)
N_PARAMS = 16
# re-seeding (P_RESEED_FROM): from the motion model alone, or conditioned on the logged looks
RESEED_PRIOR, RESEED_LOOKS = 0, 1
# counters
C_STEPS, C_RESAMPLES, C_RESEEDS, C_NLOG = range(4)
LOG0 = 4
#: Looked-at cells the log keeps (the latest): a re-seed on the looks replays these.
LOG_CAP = 4096
N_COUNTERS = LOG0 + 3 * LOG_CAP
# what update() did
KEPT, RESAMPLED, RESEEDED = 0, 1, 2


# ---------------------------------------------------------------------------- draws
@njit(cache=True, nogil=True)
def _skip(p, n, rng):  # pragma: no cover - compiled
    """Failures before the next success of a Bernoulli(``p``) sequence, capped at ``n``: one
    draw per event instead of one per particle."""
    if p <= 0.0:
        return n
    if p >= 1.0:
        return 0
    g = math.log(1.0 - rng.random()) / math.log1p(-p)
    return n if g >= n else int(g)


@njit(cache=True, nogil=True)
def _draw_particle(row, road, cdf, w, dirs, params, rng):  # pragma: no cover - compiled
    """One particle (a road driver or a walker) from the initial density: a cell by ``cdf``,
    uniform inside it; its speed from the prior; its first heading."""
    nx = w.shape[1]
    k = min(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"), cdf.shape[0] - 1)
    while k > 0 and cdf[k] <= cdf[k - 1]:  # u rounded up to the total: the last cell with mass
        k -= 1
    i, j = k // nx, k % nx
    # uniform inside the cell (j + u may round up to j + 1 in floating point: kept inside)
    row[tgt.X] = min(j + rng.random(), j + 1.0 - 1e-9)
    row[tgt.Y] = min(i + rng.random(), i + 1.0 - 1e-9)
    lo, hi = params[P_LO], params[P_HI]
    speed = lo + (hi - lo) * rng.random() if hi > lo else lo
    row[SPEED] = speed
    if road:
        row[MOTION] = tgt.ROAD
        if not tgt.turn_to(row, w, dirs, speed, math.nan, rng):
            tgt.set_heading(row, math.nan)  # boxed in
    else:
        row[MOTION] = tgt.RANDOM_HEADING
        tgt.uniform_heading(row, w, speed, rng)


@njit(cache=True, nogil=True)
def init_particles(state, weights, cdf, w, dirs, params, rng):  # pragma: no cover - compiled
    """Fill ``state`` with particles drawn from the initial density, weights ``1 / N``.

    The first ``round(road_share · N)`` are road drivers, the others walkers (kept in two
    blocks, which resampling preserves, so the step's branch on the motion is predictable).
    """
    n = state.shape[0]
    n_road = int(params[P_ROAD_SHARE] * n + 0.5)
    for i in range(n):
        _draw_particle(state[i], i < n_road, cdf, w, dirs, params, rng)
        weights[i] = 1.0 / n


# ---------------------------------------------------------------------------- motion
@njit(cache=True, nogil=True)
def _turn(row, w, dirs, road, rng):  # pragma: no cover - compiled
    """A random turn: another admissible road direction (straight back on a plain road), or a
    new uniform heading."""
    if road:
        tgt.turn_to(row, w, dirs, row[SPEED], row[tgt.THETA], rng)
    else:
        tgt.uniform_heading(row, w, row[SPEED], rng)


@njit(cache=True, nogil=True, boundscheck=False)
def move_particles(state, w, dirs, params, rng):  # pragma: no cover - compiled
    """Move every particle one step by its motion model, then apply the barrier rule.

    The common case (the next position lies on ``H > 0`` and a road driver does not cross the
    junction) is done inline; every other case goes to the target's own kernel
    (:func:`hmapsearch.target.road_step`, :func:`hmapsearch.target.heading_step`), which gives
    the same result in the common case too.
    """
    n = state.shape[0]
    ny, nx = w.shape
    jx, jy, jrad = params[P_JX], params[P_JY], params[P_JRAD]
    roads = params[P_ROADS] != 0.0
    pturn = params[P_TURN]
    turn_at = _skip(pturn, n, rng)
    for i in range(n):
        x0, y0 = state[i, tgt.X], state[i, tgt.Y]
        speed = state[i, SPEED]
        road = state[i, MOTION] == tgt.ROAD
        if i == turn_at:
            _turn(state[i], w, dirs, road, rng)
            turn_at = min(n, i + 1 + _skip(pturn, n, rng))
        c, s = state[i, tgt.COS], state[i, tgt.SIN]
        x1, y1 = x0 + speed * c, y0 + speed * s
        a = 0.0  # w of the next cell: on the map, > 0 is the common case (tgt.on_hospitable)
        if x1 >= 0.0 and y1 >= 0.0 and x1 < nx and y1 < ny:
            a = w[int(y1), int(x1)]
        fast = a > 0.0
        if fast and road and roads:
            prev = (jx - x0) * c + (jy - y0) * s
            along = (jx - x1) * c + (jy - y1) * s
            fast = not (prev > 0.0 and along <= 0.0 and abs(-(jx - x1) * s + (jy - y1) * c)
                        <= jrad)
        if fast:
            state[i, tgt.X] = x1
            state[i, tgt.Y] = y1
        else:
            if road:
                tgt.road_step(state[i], w, dirs, jx, jy, jrad, roads, speed, rng)
            else:
                tgt.heading_step(state[i], w, speed, rng)
            x1, y1 = state[i, tgt.X], state[i, tgt.Y]
            a = w[int(y1), int(x1)]
        # the barrier rule: a move into another cell is taken with probability w; refused
        # moves stay (w < 1 only on graded maps: a binary map never draws here)
        if a < 1.0 and (int(x1) != int(x0) or int(y1) != int(y0)) and rng.random() >= a:
            state[i, tgt.X] = x0
            state[i, tgt.Y] = y0


@njit(cache=True, nogil=True)
def advance(state, counters, w, dirs, params, steps, rng):  # pragma: no cover - compiled
    """``steps`` steps of :func:`move_particles`, counted in ``counters``."""
    for _ in range(steps):
        move_particles(state, w, dirs, params, rng)
    counters[C_STEPS] += steps


# ---------------------------------------------------------------------------- looks
@njit(cache=True, nogil=True, boundscheck=False)
def look(state, weights, sensed, nsensed, pd, mark):  # pragma: no cover - compiled
    """Negative information: the weight of every particle in one of the cells
    ``sensed[:nsensed]`` (``(row, col)`` pairs) is multiplied by ``1 - pd``.

    ``mark`` is a ``(ny, nx)`` bool scratch array, all False before and after. Returns the
    weight removed.
    """
    for q in range(nsensed):
        mark[sensed[q, 0], sensed[q, 1]] = True
    keep = 1.0 - pd
    removed = 0.0
    for i in range(state.shape[0]):
        if mark[int(state[i, tgt.Y]), int(state[i, tgt.X])]:
            old = weights[i]
            new = old * keep
            weights[i] = new
            removed += old - new
    for q in range(nsensed):
        mark[sensed[q, 0], sensed[q, 1]] = False
    return removed


@njit(cache=True, nogil=True)
def resample(state, weights, scratch, w, params, rng):  # pragma: no cover - compiled
    """Resampling by the cloud's resampler (``P_RESAMPLER``: :mod:`hmapsearch.density.pfilter`),
    weights ``1 / N``, then each copy moved by its regulariser (``P_REGULARISER``, by up to
    ``jitter`` cells and ``speed_jitter · (hi - lo)``). ``scratch`` is a work array like
    ``state``."""
    n = state.shape[0]
    idx = np.empty(n, dtype=np.int64)
    pf.draw_indices(int(params[P_RESAMPLER]), weights, rng, idx)
    pf.gather(state, idx, scratch)
    kind = int(params[P_REGULARISER])
    d = params[P_JITTER]
    lo, hi = params[P_LO], params[P_HI]
    ds = params[P_SPEED_JITTER] * (hi - lo)
    for i in range(n):
        state[i, :] = scratch[i, :]
        weights[i] = 1.0 / n
        pf.regularise(kind, state[i], w, d, ds, lo, hi, rng)


@njit(cache=True, nogil=True)
def reseed_due(left, before, share):  # pragma: no cover - compiled
    """The re-seed policy: a look that left at most ``share`` of the weight ``before`` it (or
    nothing at all) calls for a fresh cloud."""
    return not left > share * before


@njit(cache=True, nogil=True)
def reseed(state, weights, counters, cdf, w, dirs, params, rng):  # pragma: no cover
    """Draw the cloud afresh from the motion model: the initial density advanced as many steps
    as the cloud has taken, weights ``1 / N``; counted in ``counters``."""
    init_particles(state, weights, cdf, w, dirs, params, rng)
    for _ in range(counters[C_STEPS]):
        move_particles(state, w, dirs, params, rng)
    counters[C_RESEEDS] += 1


@njit(cache=True, nogil=True)
def log_looks(counters, sensed, nsensed):  # pragma: no cover - compiled
    """Log the cells ``sensed[:nsensed]`` as looked at on the cloud's current step (a ring of
    the last :data:`LOG_CAP`)."""
    k = counters[C_STEPS]
    for q in range(nsensed):
        base = LOG0 + 3 * (counters[C_NLOG] % LOG_CAP)
        counters[base] = k
        counters[base + 1] = sensed[q, 0]
        counters[base + 2] = sensed[q, 1]
        counters[C_NLOG] += 1


@njit(cache=True, nogil=True, boundscheck=False)
def _replay_looks(state, weights, counters, e, step, pd, mark):  # pragma: no cover - compiled
    """The logged looks of ``step`` from entry ``e`` on, applied to the weights as
    :func:`look` applies a step's looks (``mark`` its scratch). Returns ``(next entry, weight
    left, weight before)``."""
    nlog = counters[C_NLOG]
    e1 = e
    while e1 < nlog and counters[LOG0 + 3 * (e1 % LOG_CAP)] == step:
        base = LOG0 + 3 * (e1 % LOG_CAP)
        mark[counters[base + 1], counters[base + 2]] = True
        e1 += 1
    before = pf.total(weights)
    keep = 1.0 - pd
    left = before
    if e1 > e:
        for i in range(state.shape[0]):
            if mark[int(state[i, tgt.Y]), int(state[i, tgt.X])]:
                old = weights[i]
                weights[i] = old * keep
                left -= old - weights[i]
    for q in range(e, e1):
        base = LOG0 + 3 * (q % LOG_CAP)
        mark[counters[base + 1], counters[base + 2]] = False
    return e1, left, before


@njit(cache=True, nogil=True)
def reseed_on_looks(state, weights, counters, pd, mark, scratch, cdf, w, dirs, params,
                    rng):  # pragma: no cover - compiled
    """Draw the cloud afresh from the motion model *conditioned on the looks so far*: the
    initial density advanced step by step as the cloud was, each step's logged looks
    (the last :data:`LOG_CAP` cells, at ``pd``) lowering the weights, resampled by the cloud's
    own resampler and regulariser below ``ess · N``. A replayed look that would leave at most
    ``reseed_below`` of the weight is passed over (the weights stay as they were). Counted
    in ``counters`` like :func:`reseed`."""
    init_particles(state, weights, cdf, w, dirs, params, rng)
    saved = weights.copy()
    nlog = counters[C_NLOG]
    e = max(0, nlog - LOG_CAP)
    for s in range(counters[C_STEPS]):
        while e < nlog and counters[LOG0 + 3 * (e % LOG_CAP)] < s:
            e += 1  # entries of steps the cloud has not replayed (none in a trial)
        saved[:] = weights
        e, left, before = _replay_looks(state, weights, counters, e, s, pd, mark)
        if reseed_due(left, before, params[P_RESEED]):
            weights[:] = saved
        else:
            pf.scale(weights, 1.0 / left)
            if pf.below_ess(weights, params[P_ESS]):
                resample(state, weights, scratch, w, params, rng)
        move_particles(state, w, dirs, params, rng)
    counters[C_RESEEDS] += 1


@njit(cache=True, nogil=True)
def update(state, weights, counters, sensed, nsensed, pd, mark, scratch, cdf, w, dirs, params,
           rng):  # pragma: no cover - compiled
    """A look and what follows it, in parts: the weights lowered (:func:`look`); a re-seed when
    the look left at most ``reseed_below`` of the weight (:func:`reseed_due`; from the motion
    model, :func:`reseed`, or conditioned on the earlier looks, :func:`reseed_on_looks`, as
    ``reseed_from`` says; the fresh cloud takes the same look; if that too leaves nothing, its
    weights stay uniform); normalised to sum 1; resampled (:func:`resample`) when the effective
    sample size is below ``ess · N`` (:func:`hmapsearch.density.pfilter.below_ess`).

    Returns :data:`KEPT`, :data:`RESAMPLED` or :data:`RESEEDED`.
    """
    log_looks(counters, sensed, nsensed)
    before = pf.total(weights)
    left = before - look(state, weights, sensed, nsensed, pd, mark)
    out = KEPT
    if reseed_due(left, before, params[P_RESEED]):
        if params[P_RESEED_FROM] == RESEED_LOOKS:
            reseed_on_looks(state, weights, counters, pd, mark, scratch, cdf, w, dirs, params,
                            rng)
        else:
            reseed(state, weights, counters, cdf, w, dirs, params, rng)
        left = 1.0 - look(state, weights, sensed, nsensed, pd, mark)
        if reseed_due(left, 1.0, params[P_RESEED]):
            weights[:] = 1.0 / state.shape[0]
            left = 1.0
        out = RESEEDED
    pf.scale(weights, 1.0 / left)
    if pf.below_ess(weights, params[P_ESS]):
        resample(state, weights, scratch, w, params, rng)
        counters[C_RESAMPLES] += 1
        if out == KEPT:
            out = RESAMPLED
    return out


# ---------------------------------------------------------------------------- binning
@njit(cache=True, nogil=True, boundscheck=False)
def bin_density(state, weights, out):  # pragma: no cover - compiled
    """The cloud binned onto the grid: ``out[i, j]`` = share of the weight in cell ``(i, j)``
    (sums to 1). Returns the total weight (0: ``out`` is left all zero)."""
    out[:, :] = 0.0
    total = 0.0
    for v in weights:
        total += v
    if total > 0.0:
        inv = 1.0 / total  # normalised as it is binned: no second pass over the grid
        for q in range(state.shape[0]):
            out[int(state[q, tgt.Y]), int(state[q, tgt.X])] += weights[q] * inv
    return total


@njit(cache=True, nogil=True)
def predict(state, weights, scratch, w, dirs, params, rng, out):  # pragma: no cover
    """The densities predicted ``1 .. h`` steps ahead without looks (``h = out.shape[0]``):
    a copy of the cloud (in ``scratch``) advanced step by step, binned into ``out[j - 1]``.
    With ``predict_particles = M`` (``0 < M < N``) the copy is a summary of ``M`` particles
    drawn from the cloud by systematic resampling (equal weights): a coarser prediction at
    ``M / N`` of the cost. The cloud itself is not changed."""
    n = state.shape[0]
    m = int(params[P_PREDICT_N])
    if 0 < m < n:
        idx = np.empty(m, dtype=np.int64)
        pf.systematic(weights, rng.random(), idx)
        copy = scratch[:m]
        pf.gather(state, idx, copy)
        wts = np.full(m, 1.0 / m)
    else:
        copy = scratch[:n]
        copy[:, :] = state
        wts = weights
    for j in range(out.shape[0]):
        move_particles(copy, w, dirs, params, rng)
        bin_density(copy, wts, out[j])
