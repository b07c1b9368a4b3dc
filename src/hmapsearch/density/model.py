r"""The density-model seam: how a trial advances the target density, one step at a time.

A trial calls one compiled function, :func:`advance`, once per step; it dispatches on the
model's ``kind``. Every model does the same three things in that call:

1. moves the density one vehicle step forward (its own motion model);
2. applies the step's looks: the cells looked at without a detection are multiplied by
   ``min(ε, H) / H`` (eq. 13's ``Mv(k)``);
3. normalises, and updates the mobile-target search map of eq. 12,
   :math:`M \leftarrow M \odot M_s + \tfrac1c\, p(k+1) \odot M_v(k)`
   (:func:`look_normalise_accumulate`, shared by every model).

Planners that score a look-ahead path step by step on the future (time-indexed PPP, the
beam) call a second compiled function, :func:`predict`, at most once per step: it writes the
densities predicted ``1 .. horizon`` steps ahead *without looks* (normalised), and leaves the
model's state as it is. For the diffusions that is the model's own step repeated.

The models of the paper's diffusion are :class:`MultiplyDiffusion` (FTCS, then eq. 7's
``p ⊙ H``) and :class:`BarrierDiffusion` (the mass-conserving walk); :class:`ParticleCloud`
(:data:`PARTICLES`) is a cloud of hypothetical targets that move by the true target's motion
models (:mod:`hmapsearch.density.particles`). The particles do steps 1-2 the other way round
and on the weights, not on the grid: the step's looks first lower the weight of every particle
in a looked-at cell by ``1 - Pd`` (then re-seed / resample as
:func:`hmapsearch.density.particles.update` does), then the particles move one step and are
binned into ``buf[cur]``. The looks are not applied a second time to the binned density (no
eq. 13 factor ``min(ε, H) / H``): for the particles eq. 12 reads
:math:`M \leftarrow M \odot M_s + \tfrac1c\, p(k+1) \odot H`, the looked-at cells reset
(``Ms = 0``) and then gathering the binned density like every other cell, the look's negative
information being in ``p(k+1)`` already.

A new model adds a kind, a compiled step, **a branch of both** :func:`advance` **and**
:func:`predict`, and a :class:`DensityModel` subclass that builds its parameters; the trial
loop stays as it is. Its state lives in :class:`DensityState`: the grid density every planner
and tracker sees (``buf[cur]``), plus ``extra`` and ``stats`` arrays for model state that is
not a grid (the particles and their counters), and the particles' weights and work arrays.
``buf[1 - cur]`` is scratch between steps: ``advance`` and ``predict`` may overwrite it.
"""

from __future__ import annotations

from collections import namedtuple
from typing import ClassVar

import numpy as np
from numba import njit

from hmapsearch.density import particles as pt
from hmapsearch.density.ftcs import barrier_weights
from hmapsearch.density.kernels import barrier_step, ftcs_step

# the compiled model kinds
MULTIPLY = 0
BARRIER = 1
PARTICLES = 2

#: What a compiled model needs, built once per setup. ``h`` the map, ``w = H / max H``,
#: ``ones`` a 1 x 1 stand-in map, ``cx, cy, nsub`` the FTCS step plan, ``eps`` the ε of eq. 13,
#: ``cinv = 1 / c``; for :data:`PARTICLES` (empty / unused for the diffusions): the sensors'
#: ``pd``, the number of particles ``npart``, the cumulative initial density ``cdf`` on
#: ``H > 0``, the road directions ``dirs`` (:func:`hmapsearch.target.direction_table`) and the
#: kernels' ``pparams`` vector (:meth:`hmapsearch.density.cloud.ParticleModel.params`).
DensityParams = namedtuple(
    "DensityParams", ["kind", "h", "w", "ones", "cx", "cy", "nsub", "absorbing", "eps", "cinv",
                      "pd", "npart", "cdf", "dirs", "pparams"])

#: A trial's density: ``buf[cur[0]]`` is the current ``p`` (``buf[1 - cur[0]]`` is scratch);
#: ``extra`` and ``stats`` belong to the model (empty for the diffusions). For
#: :data:`PARTICLES`: ``extra`` the ``(N, 7)`` particles, ``weights`` theirs (summing to 1),
#: ``stats`` the cloud's counters (steps, resamplings, re-seeds:
#: :data:`hmapsearch.density.particles.C_STEPS` ...), ``scratch`` and ``mark`` the kernels'
#: work arrays.
DensityState = namedtuple("DensityState",
                          ["buf", "cur", "extra", "stats", "weights", "scratch", "mark"])


@njit(cache=True, nogil=True)
def new_density_state(p0):  # pragma: no cover - compiled
    """A fresh :class:`DensityState` holding a copy of ``p0``."""
    ny, nx = p0.shape
    buf = np.empty((2, ny, nx))
    for i in range(ny):
        for j in range(nx):
            buf[0, i, j] = p0[i, j]
    return DensityState(buf, np.zeros(1, dtype=np.int64), np.zeros((0, 0)),
                        np.zeros(1, dtype=np.int64), np.zeros(0), np.zeros((0, 0)),
                        np.zeros((0, 0), dtype=np.bool_))


@njit(cache=True, nogil=True)
def start_density(dp, p0, rng):  # pragma: no cover - compiled
    """A trial's fresh :class:`DensityState` for model ``dp.kind``: a copy of ``p0`` for the
    diffusions (no draw); for :data:`PARTICLES`, ``dp.npart`` particles drawn from ``p0``
    with ``rng`` (the trial's sensor/planner stream) and binned into ``buf[cur]``."""
    if dp.kind != PARTICLES:
        return new_density_state(p0)
    ny, nx = p0.shape
    n = dp.npart
    ds = DensityState(np.zeros((2, ny, nx)), np.zeros(1, dtype=np.int64),
                      np.zeros((n, pt.N_PSTATE)), np.zeros(pt.N_COUNTERS, dtype=np.int64),
                      np.zeros(n), np.zeros((n, pt.N_PSTATE)),
                      np.zeros((ny, nx), dtype=np.bool_))
    pt.init_particles(ds.extra, ds.weights, dp.cdf, dp.w, dp.dirs, dp.pparams, rng)
    pt.bin_density(ds.extra, ds.weights, ds.buf[0])
    return ds


@njit(cache=True, nogil=True)
def look_normalise_accumulate(p, total, h, eps, cinv, sensed, nsensed, msm
                              ):  # pragma: no cover - compiled
    """Steps 2-3 of every model: eq. 13's looks, normalising, eq. 12's search map.

    ``total`` is the mass of ``p`` before the looks. Returns False when no mass is left.
    ``Ms`` is 0 on the cells looked at without a find and 1 elsewhere, so a look resets a cell
    of ``msm``, which then gathers density again step by step (PPP's *past*).
    """
    for q in range(nsensed):
        i, j = sensed[q, 0], sensed[q, 1]
        hv = h[i, j]
        if hv > eps:  # Mv = min(ε, H) on the cells looked at (eq. 13)
            old = p[i, j]
            p[i, j] = old * (eps / hv)
            total -= old - p[i, j]
    if not total > 0.0:
        return False
    inv = 1.0 / total
    ny, nx = p.shape
    for i in range(ny):
        pr = p[i]
        hr = h[i]
        mr = msm[i]
        for j in range(nx):
            v = pr[j] * inv
            pr[j] = v
            mr[j] += v * hr[j] * cinv
    for q in range(nsensed):
        i, j = sensed[q, 0], sensed[q, 1]
        msm[i, j] = p[i, j] * min(eps, h[i, j]) * cinv
    return True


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
def _step_particles(dp, ds, sensed, nsensed, rng):  # pragma: no cover - compiled
    """The looks on the weights (× ``1 - Pd``, then re-seed / resample), one move, binned into
    the other buffer (which becomes ``buf[cur]``). Returns the mass (1)."""
    pt.update(ds.extra, ds.weights, ds.stats, sensed, nsensed, dp.pd, ds.mark, ds.scratch,
              dp.cdf, dp.w, dp.dirs, dp.pparams, rng)
    pt.advance(ds.extra, ds.stats, dp.w, dp.dirs, dp.pparams, 1, rng)
    cur = 1 - ds.cur[0]
    ds.cur[0] = cur
    return 1.0 if pt.bin_density(ds.extra, ds.weights, ds.buf[cur]) > 0.0 else 0.0


@njit(cache=True, nogil=True)
def advance(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
    """One step of the density model ``dp.kind`` (see the module docstring).

    ``sensed[:nsensed]`` are the ``(row, col)`` cells looked at without a find; ``rng`` the
    trial's sensor/planner stream, for models that draw. Returns False when no mass is left.
    """
    if dp.kind == PARTICLES:  # the looks act on the weights: eq. 12 with Mv = H (eps = inf)
        total = _step_particles(dp, ds, sensed, nsensed, rng)
        return look_normalise_accumulate(ds.buf[ds.cur[0]], total, dp.h, np.inf, dp.cinv,
                                         sensed, nsensed, msm)
    if dp.kind == BARRIER:
        total = _step_barrier(dp, ds)
    else:
        total = _step_multiply(dp, ds)
    return look_normalise_accumulate(ds.buf[ds.cur[0]], total, dp.h, dp.eps, dp.cinv, sensed,
                                     nsensed, msm)


@njit(cache=True, nogil=True)
def _scale(a, total):  # pragma: no cover - compiled
    """``a /= total`` (``total > 0``); an all-zero ``a`` stays zero."""
    if total > 0.0:
        inv = 1.0 / total
        ny, nx = a.shape
        for i in range(ny):
            for j in range(nx):
                a[i, j] *= inv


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
def predict(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
    """The densities predicted ``j = 1 .. horizon`` steps ahead of ``ds`` without looks, each
    normalised, into ``out[j - 1]`` (``out`` is ``(>= horizon, ny, nx)``).

    The model's state is not changed (only the scratch ``buf[1 - cur]``); ``rng`` is the
    trial's sensor/planner stream, for models that draw. For the diffusions this is the
    model's own step repeated: FTCS and eq. 7's ``⊙ H`` (:data:`MULTIPLY`), or the barrier
    walk (:data:`BARRIER`). A density with no mass left predicts all zeros.
    """
    if dp.kind == PARTICLES:  # a copy of the cloud moved on (in ds.scratch), binned
        pt.predict(ds.extra, ds.weights, ds.scratch, dp.w, dp.dirs, dp.pparams, rng,
                   out[:horizon])
        return
    tmp = ds.buf[1 - ds.cur[0]]
    for j in range(horizon):
        src = ds.buf[ds.cur[0]] if j == 0 else out[j - 1]
        if dp.kind == BARRIER:
            _predict_barrier(dp, src, out[j], tmp)
        else:
            _predict_multiply(dp, src, out[j], tmp)


class DensityModel:
    """A density model as the trial sees it: a compiled kind and the parameters it needs.

    Attributes:
        name: The model's name (``density.hmap_mode`` for the diffusions).
        kind: Its compiled kind (:data:`MULTIPLY`, :data:`BARRIER`, ...).
    """

    name: ClassVar[str] = ""
    kind: ClassVar[int] = -1

    def params(self, h: np.ndarray, *, cx: float, cy: float, nsub: int, absorbing: bool,
               eps: float, c: float, pd: float = 1.0,
               p0: np.ndarray | None = None) -> DensityParams:
        """The compiled parameters for map ``h`` and an FTCS step plan (``pd`` and the
        initial density ``p0`` are read by the particle model only)."""
        h = np.ascontiguousarray(h, dtype=np.float64)
        return DensityParams(self.kind, h, barrier_weights(h), np.ones((1, 1)), float(cx),
                             float(cy), int(nsub), bool(absorbing), float(eps), 1.0 / float(c),
                             float(pd), 0, np.zeros(0), np.zeros((0, 3)),
                             np.zeros(pt.N_PARAMS))

    def start(self, dp: DensityParams, p: np.ndarray,
              rng: np.random.Generator | None = None) -> DensityState:
        """A :class:`DensityState` from ``p`` (:func:`start_density`; a cloud is drawn from
        ``p`` with ``rng``)."""
        return start_density(dp, np.ascontiguousarray(p, dtype=np.float64),
                             np.random.default_rng(0) if rng is None else rng)

    def step(self, dp: DensityParams, p: np.ndarray, sensed: np.ndarray | None = None,
             search_map: np.ndarray | None = None,
             rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One step from ``p`` outside a trial: ``(p(k+1), search map)`` (inputs unchanged).

        Raises:
            ZeroMassError: no mass is left.
        """
        from hmapsearch.errors import ZeroMassError

        rng = np.random.default_rng(0) if rng is None else rng
        ds = self.start(dp, p, rng)
        looks = np.zeros((0, 2), np.int64) if sensed is None else np.asarray(sensed, np.int64)
        msm = (np.zeros_like(ds.buf[0]) if search_map is None
               else np.array(search_map, dtype=np.float64))
        if not advance(dp, ds, looks.reshape(-1, 2), looks.size // 2, msm, rng):
            raise ZeroMassError("the density lost all its mass on hospitable cells")
        return ds.buf[ds.cur[0]].copy(), msm

    def predict(self, dp: DensityParams, p: np.ndarray, horizon: int,
                rng: np.random.Generator | None = None) -> np.ndarray:
        """``(horizon, ny, nx)``: the densities predicted ``1 .. horizon`` steps ahead of
        ``p`` without looks (:func:`predict` outside a trial; ``p`` unchanged)."""
        rng = np.random.default_rng(0) if rng is None else rng
        ds = self.start(dp, p, rng)
        out = np.empty((int(horizon), *ds.buf.shape[1:]))
        predict(dp, ds, int(horizon), out, rng)
        return out

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class MultiplyDiffusion(DensityModel):
    """The paper's diffusion: FTCS (eq. 6), then eq. 7's ``p ⊙ H`` once per step."""

    name = "multiply"
    kind = MULTIPLY


class BarrierDiffusion(DensityModel):
    """The mass-conserving barrier walk (a move into a cell taken with probability
    ``H / max H``); see :func:`hmapsearch.density.propagate`."""

    name = "barrier"
    kind = BARRIER


class ParticleCloud(DensityModel):
    """The particle density (:mod:`hmapsearch.density.particles`) as a trial's density model.

    Args:
        settings: The cloud's settings (:class:`hmapsearch.density.cloud.ParticleModel`).
        dirs: The road directions (:func:`hmapsearch.target.direction_table`), as the true
            target sees them.
        junction: The junction ``(x, y)`` in cell units.
        jrad: The junction's crossing half-width (cells).
        roads: Whether the map has a road network.
    """

    name = "particles"
    kind = PARTICLES

    def __init__(self, settings, *, dirs: np.ndarray, junction: tuple[float, float],
                 jrad: float, roads: bool) -> None:
        self.settings = settings
        self._dirs = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
        self._net = {"junction": (float(junction[0]), float(junction[1])), "jrad": float(jrad),
                     "roads": bool(roads)}

    def params(self, h: np.ndarray, *, cx: float, cy: float, nsub: int, absorbing: bool,
               eps: float, c: float, pd: float = 1.0,
               p0: np.ndarray | None = None) -> DensityParams:
        """As :meth:`DensityModel.params`, with the cloud's: ``p0`` (required) is where the
        particles are drawn from."""
        from hmapsearch.density.cloud import initial_cdf
        from hmapsearch.errors import HmapsearchError

        if p0 is None:
            raise HmapsearchError("the particle density needs the initial density p0")
        base = super().params(h, cx=cx, cy=cy, nsub=nsub, absorbing=absorbing, eps=eps, c=c,
                              pd=pd)
        return base._replace(npart=int(self.settings.particles), cdf=initial_cdf(p0, base.h),
                             dirs=self._dirs, pparams=self.settings.params(**self._net))

    def __repr__(self) -> str:
        return f"ParticleCloud({self.settings!r})"


MODELS: dict[str, type[DensityModel]] = {m.name: m for m in (MultiplyDiffusion, BarrierDiffusion)}


def density_model(name: str) -> DensityModel:
    """The diffusion of ``density.hmap_mode = name`` (the particle density is built with
    :class:`ParticleCloud`)."""
    from hmapsearch.errors import HmapsearchError

    if name not in MODELS:
        raise HmapsearchError(f"density model must be one of {', '.join(MODELS)}; got {name!r}")
    return MODELS[name]()
