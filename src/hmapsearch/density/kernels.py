"""Numba kernels of the FTCS density step (paper eq. 6) fused with the measurement (eq. 7).

Pure functions of arrays and scalars, so they can be compiled once, called from the Python
propagator, from the batched propagator and from the compiled Monte Carlo trial alike.

One fused sweep reads ``p`` and ``H``, writes the new array and accumulates its sum. The
normalisation ``1/sum`` is not a separate pass: the step is linear, so it is folded into the
next step's coefficients as ``scale`` and applied once at the end.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

ROW_BLOCK = 32  # rows per block: partial sums are added in block order, whatever the threads
_FAST = {"reassoc", "contract", "arcp"}


@njit(cache=True, nogil=True, boundscheck=False, fastmath=_FAST)
def _ftcs_rows(p, h, out, cx, cy, scale, absorbing, use_h, i0, i1):  # pragma: no cover
    """Rows ``i0 .. i1-1`` of one FTCS step ``out = scale · stencil(p) [· h]``; returns their sum.

    ``cx`` and ``cy`` are ``Δt·σ²/(2Δ²)`` along the columns (``x1``) and rows (``x2``).
    Reflecting walls mirror the edge cell (zero flux: mass is conserved to round-off);
    absorbing walls take zero outside the map.
    """
    ny, nx = p.shape
    c0 = 1.0 - 2.0 * cx - 2.0 * cy
    zero = np.zeros(nx)
    total = 0.0
    for i in range(i0, i1):
        pc = p[i]
        if i > 0:
            pd = p[i - 1]
        elif absorbing:
            pd = zero
        else:
            pd = pc
        if i < ny - 1:
            pu = p[i + 1]
        elif absorbing:
            pu = zero
        else:
            pu = pc
        o = out[i]
        left = 0.0 if absorbing else pc[0]
        v = (c0 * pc[0] + cx * (left + pc[1]) + cy * (pd[0] + pu[0])) * scale
        if use_h:
            v *= h[i, 0]
        o[0] = v
        total += v
        if use_h:
            hr = h[i]
            for j in range(1, nx - 1):
                v = (c0 * pc[j] + cx * (pc[j - 1] + pc[j + 1]) + cy * (pd[j] + pu[j])) * scale
                v *= hr[j]
                o[j] = v
                total += v
        else:
            for j in range(1, nx - 1):
                v = (c0 * pc[j] + cx * (pc[j - 1] + pc[j + 1]) + cy * (pd[j] + pu[j])) * scale
                o[j] = v
                total += v
        j = nx - 1
        right = 0.0 if absorbing else pc[j]
        v = (c0 * pc[j] + cx * (pc[j - 1] + right) + cy * (pd[j] + pu[j])) * scale
        if use_h:
            v *= h[i, j]
        o[j] = v
        total += v
    return total


@njit(cache=True, nogil=True, boundscheck=False, fastmath=_FAST)
def barrier_step(p, w, out, cx, cy, absorbing):  # pragma: no cover - compiled
    """One step of the mass-conserving walk on the hospitable cells; returns ``sum(out)``.

    A move from a cell to a neighbour is taken with the FTCS weight (``cx`` along the
    columns, ``cy`` along the rows) times ``w`` of the neighbour (``w = H / max H`` in
    ``[0, 1]``); a refused move leaves the mass where it was. With ``w ≡ 1`` this is exactly
    :func:`ftcs_step`; with a binary road map mass never enters a cell with ``H = 0`` and the
    density spreads along the roads as a plain diffusion. Off the map ``w`` is 0 (reflecting
    walls) or the move leaves the map (absorbing).
    """
    ny, nx = p.shape
    wall = 1.0 if absorbing else 0.0
    zero = np.zeros(nx)
    wallrow = np.full(nx, wall)
    total = 0.0
    for i in range(ny):
        pc = p[i]
        wc = w[i]
        if i > 0:
            pd = p[i - 1]
            wd = w[i - 1]
        else:
            pd = zero
            wd = wallrow
        if i < ny - 1:
            pu = p[i + 1]
            wu = w[i + 1]
        else:
            pu = zero
            wu = wallrow
        o = out[i]
        for j in range(1, nx - 1):
            v = pc[j] * (1.0 - cx * (wc[j - 1] + wc[j + 1]) - cy * (wd[j] + wu[j])) + wc[j] * (
                cx * (pc[j - 1] + pc[j + 1]) + cy * (pd[j] + pu[j]))
            o[j] = v
            total += v
        for j in (0, nx - 1):
            wl = wc[j - 1] if j > 0 else wall
            wr = wc[j + 1] if j < nx - 1 else wall
            pl = pc[j - 1] if j > 0 else 0.0
            pr = pc[j + 1] if j < nx - 1 else 0.0
            v = pc[j] * (1.0 - cx * (wl + wr) - cy * (wd[j] + wu[j])) + wc[j] * (
                cx * (pl + pr) + cy * (pd[j] + pu[j]))
            o[j] = v
            total += v
    return total


@njit(cache=True, nogil=True, boundscheck=False)
def ftcs_step(p, h, out, cx, cy, scale, absorbing, use_h):  # pragma: no cover - compiled
    """One FTCS step ``out = scale · stencil(p) [· h]`` on one thread; returns ``sum(out)``."""
    ny = p.shape[0]
    total = 0.0
    for i0 in range(0, ny, ROW_BLOCK):
        total += _ftcs_rows(p, h, out, cx, cy, scale, absorbing, use_h, i0,
                            min(i0 + ROW_BLOCK, ny))
    return total


@njit(cache=True, parallel=True, boundscheck=False)
def ftcs_step_parallel(p, h, out, cx, cy, scale, absorbing, use_h):  # pragma: no cover
    """:func:`ftcs_step` with row blocks spread over the threads; the same result to the bit."""
    ny = p.shape[0]
    nblocks = (ny + ROW_BLOCK - 1) // ROW_BLOCK
    partial = np.empty(nblocks)
    for b in prange(nblocks):
        i0 = b * ROW_BLOCK
        partial[b] = _ftcs_rows(p, h, out, cx, cy, scale, absorbing, use_h, i0,
                                min(i0 + ROW_BLOCK, ny))
    total = 0.0
    for b in range(nblocks):
        total += partial[b]
    return total


@njit(cache=True, nogil=True, boundscheck=False)
def propagate_substeps(a, b, h, s0, s1, nsub, cx, cy, scale, absorbing, use_h, parallel
                       ):  # pragma: no cover - compiled
    """Sub-steps ``s0 .. s1 - 1`` (counted over the whole run, ``nsub`` per step) of a
    propagation from ``a`` (``b`` its scratch, never aliasing ``a``: a Numba parallel trap,
    see PERFORMANCE). With ``use_h`` the map multiplies once per step, after its sub-steps,
    and the density is renormalised, folded into the next sub-step as ``scale``, which is
    carried in and out, so that a run cut into pieces gives the same bits; the caller
    multiplies by the last ``scale`` at the end. ``parallel`` steps with
    :func:`ftcs_step_parallel` (the same result to the bit).

    Returns ``(step whose product had zero mass or -1, scale)``; the density is in ``a`` when
    ``s1 - s0`` is even, else in ``b``.
    """
    for s in range(s0, s1):
        last = s % nsub == nsub - 1
        if parallel:
            total = ftcs_step_parallel(a, h, b, cx, cy, scale, absorbing, use_h and last)
        else:
            total = ftcs_step(a, h, b, cx, cy, scale, absorbing, use_h and last)
        scale = 1.0
        if use_h and last:
            if not total > 0.0:
                return s // nsub, scale
            scale = 1.0 / total
        a, b = b, a
    return -1, scale


@njit(cache=True, nogil=True, boundscheck=False)
def barrier_into(p0, w, out, work, nsteps, cx, cy, absorbing):  # pragma: no cover - compiled
    """``nsteps`` steps of :func:`barrier_step` from ``p0`` into ``out``; ``p0`` is not written."""
    ny, nx = p0.shape
    a = out
    b = work
    if nsteps % 2 == 1:
        a, b = work, out
    for i in range(ny):
        for j in range(nx):
            a[i, j] = p0[i, j]
    for _ in range(nsteps):
        barrier_step(a, w, b, cx, cy, absorbing)
        a, b = b, a


@njit(cache=True, parallel=True, boundscheck=False)
def propagate_batch_substeps(A, B, H, s0, s1, nsub, cx, cy, scales, status, absorbing, use_h,
                             shared_h, barrier):  # pragma: no cover - compiled
    """Sub-steps ``s0 .. s1 - 1`` of every density ``A[b]`` still without a zero-mass step
    (``status[b] < 0``), each thread whole densities: :func:`propagate_substeps`, its
    ``scale`` carried in ``scales[b]``, the step with zero mass written to ``status[b]``; or,
    with ``barrier``, :func:`barrier_into` into ``B[b]``. The densities are in ``A`` when
    ``s1 - s0`` is even (FTCS), else in ``B`` (and always in ``B`` for the barrier walk).
    """
    nb, ny, nx = A.shape
    for b in prange(nb):
        hb = H[0] if shared_h else H[b]
        if barrier:
            work = np.empty((ny, nx))
            barrier_into(A[b], hb, B[b], work, s1 - s0, cx, cy, absorbing)
            continue
        if status[b] >= 0:
            continue
        bad, sc = propagate_substeps(A[b], B[b], hb, s0, s1, nsub, cx, cy, scales[b],
                                     absorbing, use_h, False)
        scales[b] = sc
        status[b] = bad
