"""The particle filter's components, each a small compiled function with its own tests: the
effective-sample-size test, three resamplers and two regularisers.

:func:`hmapsearch.density.particles.update` composes them (look, normalise, re-seed policy,
ESS test, resample, regularise); they take plain arrays and scalars, so a test can pin each on
a cloud of four particles worked out by hand.

Resamplers (``density.resampler``) write the parent index of each of ``idx.shape[0]`` copies
(any count, so that a smaller summary of the cloud can be drawn too); every one keeps the
expected number of copies of a particle at ``M · w_i / Σw``:

- :data:`SYSTEMATIC`: one uniform ``u``, copies at ``(u + i) · Σw / M`` of the cumulative weight;
- :data:`STRATIFIED`: one uniform per copy, ``(i + u_i) · Σw / M``;
- :data:`MULTINOMIAL`: ``M`` independent draws from the weights.

Regularisers (``density.regulariser``) move each resampled copy a little, so that copies of
one parent do not stay identical:

- :data:`JITTER`: up to ``d`` cells each way, onto any cell with ``H > 0`` (a move onto a cell
  that a look has cleared is allowed: the posterior is biased);
- :data:`CELL`: up to ``d`` cells each way, but only within the copy's own cell (a move that
  would leave it is not taken), so the binned posterior is exactly what the resampler drew.

Both also move the copy's speed by up to ``ds`` within ``[lo, hi]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hmapsearch import target as tgt

SPEED = tgt.N_STATE  # the particle row's speed column (see hmapsearch.density.particles)

SYSTEMATIC, STRATIFIED, MULTINOMIAL = 0, 1, 2
#: ``density.resampler`` names, by code.
RESAMPLERS = ("systematic", "stratified", "multinomial")
JITTER, CELL = 0, 1
#: ``density.regulariser`` names, by code.
REGULARISERS = ("jitter", "cell")


# ---------------------------------------------------------------------------- weights
@njit(cache=True, nogil=True)
def total(weights):  # pragma: no cover - compiled
    """``Σ w``."""
    s = 0.0
    for v in weights:
        s += v
    return s


@njit(cache=True, nogil=True)
def scale(weights, factor):  # pragma: no cover - compiled
    """``w *= factor`` (normalising: ``factor = 1 / Σw``)."""
    for i in range(weights.shape[0]):
        weights[i] *= factor


@njit(cache=True, nogil=True)
def ess(weights):  # pragma: no cover - compiled
    """The effective sample size ``(Σw)² / Σw²`` (0 when no weight is left)."""
    s = 0.0
    s2 = 0.0
    for v in weights:
        s += v
        s2 += v * v
    return s * s / s2 if s2 > 0.0 else 0.0


@njit(cache=True, nogil=True)
def below_ess(weights, share):  # pragma: no cover - compiled
    """The ESS test: is the effective sample size below ``share · N``?"""
    return ess(weights) < share * weights.shape[0]


# ---------------------------------------------------------------------------- resamplers
@njit(cache=True, nogil=True)
def _walk(weights, t, j, c):  # pragma: no cover - compiled
    """From particle ``j`` with cumulative weight ``c`` (through ``j``), on to the first
    particle whose cumulative weight reaches ``t``. Returns ``(j, c)``."""
    n = weights.shape[0]
    while c < t and j < n - 1:
        j += 1
        c += weights[j]
    return j, c


@njit(cache=True, nogil=True)
def _live(weights, j):  # pragma: no cover - compiled
    """``j``, or, when ``t`` rounded past the total onto a particle of weight 0, the last live
    particle before it."""
    while weights[j] <= 0.0 and j > 0:
        j -= 1
    return j


@njit(cache=True, nogil=True, boundscheck=False)
def systematic(weights, u, idx):  # pragma: no cover - compiled
    """Systematic resampling with the uniform ``u`` in ``[0, 1)``: copy ``i`` of
    ``M = idx.shape[0]`` is the particle at ``(u + i) · Σw / M`` of the cumulative weight."""
    m = idx.shape[0]
    step = total(weights) / m
    u = u * step
    j = 0
    c = weights[0]
    for i in range(m):
        j, c = _walk(weights, u + i * step, j, c)
        idx[i] = _live(weights, j)


@njit(cache=True, nogil=True, boundscheck=False)
def stratified(weights, rng, idx):  # pragma: no cover - compiled
    """Stratified resampling: copy ``i`` at ``(i + u_i) · Σw / M``, one uniform per copy."""
    m = idx.shape[0]
    step = total(weights) / m
    j = 0
    c = weights[0]
    for i in range(m):
        j, c = _walk(weights, (i + rng.random()) * step, j, c)
        idx[i] = _live(weights, j)


@njit(cache=True, nogil=True, boundscheck=False)
def multinomial(weights, rng, idx):  # pragma: no cover - compiled
    """Multinomial resampling: ``M`` independent draws from the weights (sorted uniforms
    walked once along the cumulative weight)."""
    m = idx.shape[0]
    t = np.sort(rng.random(m)) * total(weights)
    j = 0
    c = weights[0]
    for i in range(m):
        j, c = _walk(weights, t[i], j, c)
        idx[i] = _live(weights, j)


@njit(cache=True, nogil=True)
def draw_indices(kind, weights, rng, idx):  # pragma: no cover - compiled
    """The parents of ``idx.shape[0]`` copies by the resampler ``kind`` (:data:`SYSTEMATIC`,
    :data:`STRATIFIED` or :data:`MULTINOMIAL`)."""
    if kind == STRATIFIED:
        stratified(weights, rng, idx)
    elif kind == MULTINOMIAL:
        multinomial(weights, rng, idx)
    else:
        systematic(weights, rng.random(), idx)


@njit(cache=True, nogil=True, boundscheck=False)
def gather(state, idx, out):  # pragma: no cover - compiled
    """``out[i] = state[idx[i]]`` (``out`` another array than ``state``)."""
    for i in range(idx.shape[0]):
        out[i, :] = state[idx[i], :]


# ---------------------------------------------------------------------------- regularisers
@njit(cache=True, nogil=True)
def jitter_speed(row, ds, lo, hi, rng):  # pragma: no cover - compiled
    """The copy's speed moved by up to ``ds`` each way, kept within ``[lo, hi]``."""
    if ds > 0.0:
        row[SPEED] = min(hi, max(lo, row[SPEED] + ds * (2.0 * rng.random() - 1.0)))


@njit(cache=True, nogil=True)
def jitter(row, w, d, ds, lo, hi, rng):  # pragma: no cover - compiled
    """:data:`JITTER`: the position moved by up to ``d`` cells each way (not taken if it would
    leave ``H > 0``), then the speed (:func:`jitter_speed`)."""
    if d > 0.0:
        x = row[tgt.X] + d * (2.0 * rng.random() - 1.0)
        y = row[tgt.Y] + d * (2.0 * rng.random() - 1.0)
        if tgt.on_hospitable(w, x, y):
            row[tgt.X] = x
            row[tgt.Y] = y
    jitter_speed(row, ds, lo, hi, rng)


@njit(cache=True, nogil=True)
def jitter_in_cell(row, d, ds, lo, hi, rng):  # pragma: no cover - compiled
    """:data:`CELL`: the position moved by up to ``d`` cells each way, not taken if it would
    leave the copy's own cell (so no weight moves between cells), then the speed."""
    if d > 0.0:
        x0, y0 = row[tgt.X], row[tgt.Y]
        x = x0 + d * (2.0 * rng.random() - 1.0)
        y = y0 + d * (2.0 * rng.random() - 1.0)
        if x >= 0.0 and y >= 0.0 and int(x) == int(x0) and int(y) == int(y0):
            row[tgt.X] = x
            row[tgt.Y] = y
    jitter_speed(row, ds, lo, hi, rng)


@njit(cache=True, nogil=True)
def regularise(kind, row, w, d, ds, lo, hi, rng):  # pragma: no cover - compiled
    """One resampled copy moved by the regulariser ``kind`` (:data:`JITTER`, :data:`CELL`)."""
    if kind == CELL:
        jitter_in_cell(row, d, ds, lo, hi, rng)
    else:
        jitter(row, w, d, ds, lo, hi, rng)
