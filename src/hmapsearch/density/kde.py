"""The kernels that turn a particle histogram into a density estimate
(:mod:`hmapsearch.density.mixture` reads its particle components through them): fixed
passes of the 3 × 3 binomial kernel (:func:`smooth`), a kernel of any variance at a cost
that does not grow with it (:func:`blur`), and the variance that follows a cloud
(:func:`kde_variance`; the effective count is :func:`hmapsearch.density.pfilter.ess`).
Each keeps the mass on ``H > 0`` and renormalises it."""

from __future__ import annotations

import numpy as np
from numba import njit

#: The widest kernel :func:`kde_variance` gives (cells² per axis).
MAX_KDE_VARIANCE = 25.0


@njit(cache=True, nogil=True)
def total_mass(p):  # pragma: no cover - compiled
    """``Σ p`` over a contiguous grid by four running sums over its cells in order, added
    pairwise at the end: four chains of additions instead of one (a quarter of a sequential
    sum's latency, which dominates a small kernel's cost), in a fixed order, so one grid
    always gives the same sum."""
    f = p.ravel()
    n = f.shape[0]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    m = n - n % 4
    for k in range(0, m, 4):
        s0 += f[k]
        s1 += f[k + 1]
        s2 += f[k + 2]
        s3 += f[k + 3]
    for k in range(m, n):
        s0 += f[k]
    return (s0 + s1) + (s2 + s3)


@njit(cache=True, nogil=True)
def smooth(p, h, passes):  # pragma: no cover - compiled
    """``passes`` passes of the binomial kernel ``[1, 2, 1] / 4`` along the columns, then the
    rows, over ``p`` in place, kept on ``H > 0`` (mass moved onto ``H = 0`` or off the map is
    dropped) and renormalised to the mass ``p`` had. A cell with ``H > 0`` keeps at least a
    sixteenth of its own mass each pass, so the total stays > 0."""
    if passes <= 0:
        return
    ny, nx = p.shape
    before = total_mass(p)
    tmp = np.empty((ny, nx))
    for _ in range(passes):
        for i in range(ny):
            for j in range(nx):
                s = 2.0 * p[i, j]
                if j > 0:
                    s += p[i, j - 1]
                if j < nx - 1:
                    s += p[i, j + 1]
                tmp[i, j] = 0.25 * s
        for i in range(ny):
            for j in range(nx):
                if h[i, j] > 0.0:
                    s = 2.0 * tmp[i, j]
                    if i > 0:
                        s += tmp[i - 1, j]
                    if i < ny - 1:
                        s += tmp[i + 1, j]
                    p[i, j] = 0.25 * s
                else:
                    p[i, j] = 0.0
    after = total_mass(p)
    if after > 0.0:
        scale = before / after
        for i in range(ny):
            for j in range(nx):
                p[i, j] *= scale


@njit(cache=True, nogil=True)
def kde_variance(p, neff, bw):  # pragma: no cover - compiled
    """The kernel's variance per axis (cells²) for the histogram ``p`` of a cloud of ``neff``
    effective particles: ``bw A / neff``, ``A`` the cells with mass, at most
    :data:`MAX_KDE_VARIANCE`; 0 when ``bw <= 0``."""
    if bw <= 0.0 or neff <= 0.0:
        return 0.0
    ny, nx = p.shape
    support = 0
    for i in range(ny):
        for j in range(nx):
            if p[i, j] > 0.0:
                support += 1
    return min(bw * support / neff, MAX_KDE_VARIANCE)


@njit(cache=True, nogil=True)
def _box(src, dst, h, r, masked, c):  # pragma: no cover - compiled
    """``dst`` = the mean of ``src`` over ``2r + 1`` cells down each column (cells off the map
    count 0), kept on ``H > 0`` when ``masked`` (the second of a pass's two sweeps); ``c`` is
    scratch of ``(ny + 1, nx)``. By prefix sums down the columns, a row at a time (the sums of
    all columns advance together), whatever ``r``: a window without mass gets exactly 0 (the
    sums are equal at both ends), and none gets less (they never decrease). Along the rows it
    is called on the transposed views (``src.T``, ``dst.T``, ``h.T``: no copies)."""
    ny, nx = src.shape
    inv = 1.0 / (2 * r + 1)
    for j in range(nx):
        c[0, j] = 0.0
    for i in range(ny):
        ci = c[i]
        cn = c[i + 1]
        sr = src[i]
        for j in range(nx):
            cn[j] = ci[j] + sr[j]
    for i in range(ny):
        ch = c[min(i + r, ny - 1) + 1]
        cl = c[max(i - r, 0)]
        hr = h[i]
        dr = dst[i]
        for j in range(nx):
            dr[j] = (ch[j] - cl[j]) * inv if not masked or hr[j] > 0.0 else 0.0


@njit(cache=True, nogil=True)
def blur(p, h, var):  # pragma: no cover - compiled
    """A kernel of variance ``var`` per axis over ``p`` in place, kept on ``H > 0`` and
    renormalised: below 1.5 cells², ``round(2 var)`` passes of :func:`smooth`; above, three
    box passes (a box of radius ``r`` adds ``r (r + 1) / 3``; radii ``r`` and ``r + 1``
    mixed to come nearest ``var``), each along the rows, then down the columns, kept on
    ``H > 0``.
    Its cost does not grow with ``var`` as the binomial passes' does."""
    if var < 1.5:
        smooth(p, h, int(2.0 * var + 0.5))
        return
    r = int((np.sqrt(1.0 + 4.0 * var) - 1.0) / 2.0)  # r (r + 1) <= var
    lo = r * (r + 1) / 3.0
    hi = (r + 1) * (r + 2) / 3.0
    nlo = 3
    for n in range(4):  # n passes at r, 3 - n at r + 1
        if abs(n * lo + (3 - n) * hi - var) < abs(nlo * lo + (3 - nlo) * hi - var):
            nlo = n
    ny, nx = p.shape
    before = total_mass(p)
    tmp = np.empty((ny, nx))
    cr = np.empty((nx + 1, ny))
    cc = np.empty((ny + 1, nx))
    for q in range(3):
        rq = r if q < nlo else r + 1
        _box(p.T, tmp.T, h.T, rq, False, cr)  # along the rows
        _box(tmp, p, h, rq, True, cc)
    after = total_mass(p)
    if after > 0.0:
        p *= before / after
