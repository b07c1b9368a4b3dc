"""The particle density (:mod:`hmapsearch.density.particles`) as a trial density model
(:mod:`hmapsearch.density.model`): :class:`ParticleCloud`, its parameters, state and compiled
stepper."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from hmapsearch.density import particles as pt
from hmapsearch.density.ftcs import barrier_weights
from hmapsearch.density.model import (
    RESAMPLES,
    RESEEDS,
    DensityModel,
    Stepper,
    look_normalise_accumulate,
)

# the trial's record reads the cloud's counters at the seam's slots
assert (pt.C_RESAMPLES, pt.C_RESEEDS) == (RESAMPLES, RESEEDS)

#: :class:`ParticleCloud`'s parameters: the map ``h``, ``w = H / max H``, ``cinv = 1 / c``, the
#: sensors' ``pd``, the number of particles ``npart``, the cumulative initial density ``cdf``
#: on ``H > 0``, the road directions ``dirs`` (:func:`hmapsearch.target.direction_table`) and
#: the kernels' ``pparams`` vector (:meth:`hmapsearch.density.cloud.ParticleModel.params`).
ParticleParams = namedtuple("ParticleParams",
                            ["h", "w", "cinv", "pd", "npart", "cdf", "dirs", "pparams"])
#: A cloud's state: the grid (``buf``, ``cur``), ``extra`` the ``(N, 7)`` particles,
#: ``stats`` the cloud's counters (steps, resamplings, re-seeds:
#: :data:`hmapsearch.density.particles.C_STEPS` ...), ``weights`` theirs (summing to 1),
#: ``scratch`` and ``mark`` the kernels' work arrays.
CloudState = namedtuple("CloudState",
                        ["buf", "cur", "extra", "stats", "weights", "scratch", "mark"])


@njit(cache=True, nogil=True)
def start_particles(dp, p0, rng):  # pragma: no cover - compiled
    """``dp.npart`` particles drawn from ``p0`` with ``rng`` (the trial's sensor/planner
    stream) and binned into ``buf[cur]``."""
    ny, nx = p0.shape
    n = dp.npart
    ds = CloudState(np.zeros((2, ny, nx)), np.zeros(1, dtype=np.int64),
                    np.zeros((n, pt.N_PSTATE)), np.zeros(pt.N_COUNTERS, dtype=np.int64),
                    np.zeros(n), np.zeros((n, pt.N_PSTATE)), np.zeros((ny, nx), dtype=np.bool_))
    pt.init_particles(ds.extra, ds.weights, dp.cdf, dp.w, dp.dirs, dp.pparams, rng)
    pt.bin_density(ds.extra, ds.weights, ds.buf[0])
    return ds


@njit(cache=True, nogil=True)
def advance_particles(dp, ds, sensed, nsensed, msm, rng):  # pragma: no cover - compiled
    """The looks on the weights (× ``1 - Pd``, then re-seed / resample), one move, binned into
    the other buffer (which becomes ``buf[cur]``); eq. 12 with ``Mv = H`` (``eps = inf``)."""
    pt.update(ds.extra, ds.weights, ds.stats, sensed, nsensed, dp.pd, ds.mark, ds.scratch,
              dp.cdf, dp.w, dp.dirs, dp.pparams, rng)
    pt.advance(ds.extra, ds.stats, dp.w, dp.dirs, dp.pparams, 1, rng)
    cur = 1 - ds.cur[0]
    ds.cur[0] = cur
    total = 1.0 if pt.bin_density(ds.extra, ds.weights, ds.buf[cur]) > 0.0 else 0.0
    return look_normalise_accumulate(ds.buf[cur], total, dp.h, np.inf, dp.cinv, sensed, nsensed,
                                     msm)


@njit(cache=True, nogil=True)
def predict_particles(dp, ds, horizon, out, rng):  # pragma: no cover - compiled
    """A copy of the cloud moved on (in ``ds.scratch``), binned step by step."""
    pt.predict(ds.extra, ds.weights, ds.scratch, dp.w, dp.dirs, dp.pparams, rng, out[:horizon])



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

    def __init__(self, settings, *, dirs: np.ndarray, junction: tuple[float, float],
                 jrad: float, roads: bool) -> None:
        self.settings = settings
        self._dirs = np.ascontiguousarray(dirs, dtype=np.float64).reshape(-1, 3)
        self._net = {"junction": (float(junction[0]), float(junction[1])), "jrad": float(jrad),
                     "roads": bool(roads)}

    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None) -> ParticleParams:
        """The cloud's parameters: ``p0`` (required) is where the particles are drawn from;
        the FTCS plan and ε are not read."""
        from hmapsearch.density.cloud import initial_cdf
        from hmapsearch.errors import HmapsearchError

        if p0 is None:
            raise HmapsearchError("the particle density needs the initial density p0")
        h = np.ascontiguousarray(h, dtype=np.float64)
        return ParticleParams(h, barrier_weights(h), 1.0 / float(c), float(pd),
                              int(self.settings.particles), initial_cdf(p0, h), self._dirs,
                              self.settings.params(**self._net))

    def stepper(self) -> Stepper:
        return Stepper(start_particles, advance_particles, predict_particles)

    def cloud(self, ds) -> tuple[np.ndarray, np.ndarray]:
        from hmapsearch import target as tgt

        return ds.extra[:, [tgt.X, tgt.Y]].copy(), ds.weights.copy()

    def __repr__(self) -> str:
        return f"ParticleCloud({self.settings!r})"
