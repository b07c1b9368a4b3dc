"""The paper's diffusion as trial density models (:mod:`hmapsearch.density.model`):
:class:`MultiplyDiffusion` (FTCS, then eq. 7's ``p ⊙ H``) and :class:`BarrierDiffusion` (the
mass-conserving walk), each with its parameters and its compiled stepper."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from hmapsearch.density.ftcs import barrier_weights
from hmapsearch.density.kernels import barrier_step, ftcs_step
from hmapsearch.density.model import DensityModel, Stepper, look_normalise_accumulate, start_grid

#: :class:`MultiplyDiffusion`'s parameters: the map ``h``, a ``1 x 1`` stand-in map ``ones``
#: (the sub-steps before the last), the FTCS step plan ``cx, cy, nsub``, the boundary, the ε
#: of eq. 13 and ``cinv = 1 / c``.
MultiplyParams = namedtuple("MultiplyParams",
                            ["h", "ones", "cx", "cy", "nsub", "absorbing", "eps", "cinv"])
#: :class:`BarrierDiffusion`'s parameters: as :data:`MultiplyParams` with ``w = H / max H``
#: (the acceptance of a move into a cell) instead of ``ones``.
BarrierParams = namedtuple("BarrierParams",
                           ["h", "w", "cx", "cy", "nsub", "absorbing", "eps", "cinv"])


@njit(cache=True, nogil=True)
def _step_multiply(dp, ds):  # pragma: no cover - compiled
    """FTCS sub-steps, eq. 7's ``⊙ H`` fused into the last. Returns the mass."""
    cur = ds.cur[0]
    buf = ds.buf
    for _ in range(dp.nsub - 1):
        ftcs_step(buf[cur], dp.ones, buf[1 - cur], dp.cx, dp.cy, 1.0, dp.absorbing, False)
        cur = 1 - cur
    total = ftcs_step(buf[cur], dp.h, buf[1 - cur], dp.cx, dp.cy, 1.0, dp.absorbing, True)
    ds.cur[0] = 1 - cur
    return total


@njit(cache=True, nogil=True)
def advance_multiply(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
    """:class:`MultiplyDiffusion`'s step: FTCS and ``⊙ H``, then the shared looks."""
    total = _step_multiply(dp, ds)
    return look_normalise_accumulate(ds.buf[ds.cur[0]], total, dp.h, dp.eps, dp.cinv, sensed,
                                     nsensed, msm)


@njit(cache=True, nogil=True)
def _predict_multiply(dp, src, out, tmp):  # pragma: no cover - compiled
    """One step of :func:`_step_multiply` from ``src`` into ``out``, normalised; ``tmp`` is
    the sub-steps' scratch (they alternate so that the last lands in ``out``)."""
    a = src
    for s in range(dp.nsub - 1):
        b = out if (dp.nsub - 1 - s) % 2 == 0 else tmp
        ftcs_step(a, dp.ones, b, dp.cx, dp.cy, 1.0, dp.absorbing, False)
        a = b
    _scale(out, ftcs_step(a, dp.h, out, dp.cx, dp.cy, 1.0, dp.absorbing, True))


@njit(cache=True, nogil=True)
def predict_multiply(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
    """:class:`MultiplyDiffusion`'s own step repeated, no looks (a density with no mass left
    predicts all zeros)."""
    tmp = ds.buf[1 - ds.cur[0]]
    for j in range(horizon):
        _predict_multiply(dp, ds.buf[ds.cur[0]] if j == 0 else out[j - 1], out[j], tmp)


@njit(cache=True, nogil=True)
def _step_barrier(dp, ds):  # pragma: no cover - compiled
    """The barrier walk's sub-steps (moves into a cell taken with probability ``H / max H``).
    Returns the mass."""
    cur = ds.cur[0]
    total = 0.0
    for _ in range(dp.nsub):
        total = barrier_step(ds.buf[cur], dp.w, ds.buf[1 - cur], dp.cx, dp.cy, dp.absorbing)
        cur = 1 - cur
    ds.cur[0] = cur
    return total


@njit(cache=True, nogil=True)
def advance_barrier(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
    """:class:`BarrierDiffusion`'s step: the walk, then the shared looks."""
    total = _step_barrier(dp, ds)
    return look_normalise_accumulate(ds.buf[ds.cur[0]], total, dp.h, dp.eps, dp.cinv, sensed,
                                     nsensed, msm)


@njit(cache=True, nogil=True)
def _predict_barrier(dp, src, out, tmp):  # pragma: no cover - compiled
    """One step of :func:`_step_barrier` from ``src`` into ``out``, normalised."""
    a = src
    total = 0.0
    for s in range(dp.nsub):
        b = out if (dp.nsub - 1 - s) % 2 == 0 else tmp
        total = barrier_step(a, dp.w, b, dp.cx, dp.cy, dp.absorbing)
        a = b
    _scale(out, total)


@njit(cache=True, nogil=True)
def predict_barrier(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
    """:class:`BarrierDiffusion`'s walk repeated, no looks."""
    tmp = ds.buf[1 - ds.cur[0]]
    for j in range(horizon):
        _predict_barrier(dp, ds.buf[ds.cur[0]] if j == 0 else out[j - 1], out[j], tmp)



@njit(cache=True, nogil=True)
def _scale(a, total):  # pragma: no cover - compiled
    """``a /= total`` (``total > 0``); an all-zero ``a`` stays zero."""
    if total > 0.0:
        inv = 1.0 / total
        ny, nx = a.shape
        for i in range(ny):
            for j in range(nx):
                a[i, j] *= inv


def _diffusion_args(h, cx, cy, nsub, absorbing, eps, c) -> tuple:
    return (float(cx), float(cy), int(nsub), bool(absorbing), float(eps), 1.0 / float(c))


class MultiplyDiffusion(DensityModel):
    """The paper's diffusion: FTCS (eq. 6), then eq. 7's ``p ⊙ H`` once per step."""

    name = "multiply"

    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None) -> MultiplyParams:
        h = np.ascontiguousarray(h, dtype=np.float64)
        return MultiplyParams(h, np.ones((1, 1)), *_diffusion_args(h, cx, cy, nsub, absorbing,
                                                                   eps, c))

    def stepper(self) -> Stepper:
        return Stepper(start_grid, advance_multiply, predict_multiply)


class BarrierDiffusion(DensityModel):
    """The mass-conserving barrier walk (a move into a cell taken with probability
    ``H / max H``); see :func:`hmapsearch.density.propagate`."""

    name = "barrier"

    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None) -> BarrierParams:
        h = np.ascontiguousarray(h, dtype=np.float64)
        return BarrierParams(h, barrier_weights(h), *_diffusion_args(h, cx, cy, nsub, absorbing,
                                                                    eps, c))

    def stepper(self) -> Stepper:
        return Stepper(start_grid, advance_barrier, predict_barrier)


MODELS: dict[str, type[DensityModel]] = {m.name: m for m in (MultiplyDiffusion, BarrierDiffusion)}


def density_model(name: str) -> DensityModel:
    """The diffusion of ``density.hmap_mode = name`` (the particle density is built with
    :class:`ParticleCloud`)."""
    from hmapsearch.errors import HmapsearchError

    if name not in MODELS:
        raise HmapsearchError(f"density model must be one of {', '.join(MODELS)}; got {name!r}")
    return MODELS[name]()
