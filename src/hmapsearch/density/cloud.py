"""The particle density's settings and state: :class:`ParticleModel` (validated settings, the
kernels' ``params`` vector) and :class:`ParticleDensity` (one cloud, its work arrays, and thin
calls of the kernels of :mod:`hmapsearch.density.particles`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hmapsearch import target as tgt
from hmapsearch.common.validate import choice, integer, number, pair
from hmapsearch.density.particles import (
    C_RESAMPLES,
    C_RESEEDS,
    C_STEPS,
    N_COUNTERS,
    N_PARAMS,
    N_PSTATE,
    P_ESS,
    P_HI,
    P_JITTER,
    P_JRAD,
    P_JX,
    P_JY,
    P_LO,
    P_PREDICT_N,
    P_REGULARISER,
    P_RESAMPLER,
    P_RESEED,
    P_RESEED_FROM,
    P_ROAD_SHARE,
    P_ROADS,
    P_SPEED_JITTER,
    P_TURN,
    advance,
    bin_density,
    init_particles,
    predict,
    update,
)
from hmapsearch.density.pfilter import REGULARISERS, RESAMPLERS
from hmapsearch.errors import HmapsearchError, ZeroMassError
from hmapsearch.hmap import HospitabilityMap, as_array

MOTIONS = ("road", "random-heading", "mixed")
#: The most particles a cloud may hold: a trial moves every particle every step.
MAX_PARTICLES = 1_000_000
#: Particle-steps a CPU second of the kernels (PERFORMANCE.md: 80-89 M on the Table II map),
#: and bytes per particle (the state, its scratch copy and the weight), for the message.
PARTICLE_STEPS_PER_S, PARTICLE_BYTES = 80e6, 120
#: ``density.reseed_from`` names, by code (:data:`hmapsearch.density.particles.RESEED_PRIOR` ...).
RESEED_FROM = ("prior", "looks")


@dataclass(frozen=True, kw_only=True, slots=True)
class ParticleModel:
    """The particle density's settings (the ``density.*`` keys of the particle model).

    Attributes:
        particles: Number of particles ``N``.
        motion: ``road``, ``random-heading`` or ``mixed`` (each particle one of the two).
        speed: The speed prior ``[lo, hi]``, cells per step, drawn once per particle.
        turn_prob: Per-step probability that a particle turns at random (another admissible
            road direction, a reversal on a plain road; a new heading for a walker).
        road_share: ``mixed``: the share of road drivers (the rest walk at random headings).
        ess: Resample when the effective sample size falls below ``ess · N``.
        resampler: ``systematic``, ``stratified`` or ``multinomial`` (see
            :mod:`hmapsearch.density.pfilter`).
        regulariser: How a resampled copy moves: ``jitter`` (up to ``jitter`` cells each way,
            onto any cell with ``H > 0``, also onto one a look has cleared) or ``cell`` (the
            same, but only within the copy's own cell: the binned posterior stays as drawn).
        jitter: Half-width (cells) of the uniform jitter of a resampled copy's position (a
            jitter that would leave ``H > 0``, or with ``cell`` the copy's cell, is not taken).
        speed_jitter: Half-width of the jitter of a resampled copy's speed, as a share of
            ``hi - lo``.
        reseed_below: Re-seed the cloud when a look leaves at most this share of the weight.
        reseed_from: What a re-seed draws from: ``prior`` (the motion model alone, the initial
            density advanced to the current step) or ``looks`` (the motion model conditioned
            on the looks so far: the fresh cloud replays the logged looks as it advances).
        predict_particles: The planners' predicted densities come from a summary of this many
            particles drawn from the cloud (``0``: the whole cloud), so that a large cloud
            costs its planner no more than a small one.
    """

    # chosen by scenarios/particles/count.toml (N = 1000 trials, 250 ... 8000 particles):
    # the smallest count whose P is not significantly below the best count's (paired McNemar
    # p >= 0.05) nor its T above, on Tables I and II with both readings
    # (hmapsearch.experiments.particle_count)
    particles: int = 1000
    motion: str = "road"
    speed: tuple[float, float] = (0.05, 0.15)
    turn_prob: float = 0.0
    road_share: float = 0.5
    ess: float = 0.5
    resampler: str = "systematic"
    regulariser: str = "jitter"
    jitter: float = 0.2
    speed_jitter: float = 0.05
    reseed_below: float = 1e-3
    reseed_from: str = "prior"
    predict_particles: int = 0

    def __post_init__(self) -> None:
        n = integer(self.particles, "density.particles", lo=1)
        if n > MAX_PARTICLES:
            from hmapsearch.common.guards import format_bytes, format_duration

            raise HmapsearchError(
                f"density.particles must be <= {MAX_PARTICLES}, got {n!r}: every particle moves "
                f"every step of every trial (about {PARTICLE_STEPS_PER_S / 1e6:.0f} M "
                f"particle-steps a CPU second), so {n} particles take about "
                f"{format_duration(n / PARTICLE_STEPS_PER_S)} a step and "
                f"{format_bytes(n * PARTICLE_BYTES)} per trial")
        choice(self.motion, "density.motion", MOTIONS)
        lo, hi = pair(self.speed, "density.speed", lo=0, hi=1.0)
        if lo > hi:
            raise HmapsearchError(f"density.speed must be [lo, hi] with lo <= hi, got "
                                  f"{list(self.speed)!r}")
        number(self.turn_prob, "density.turn_prob", lo=0, hi=1)
        number(self.road_share, "density.road_share", lo=0, hi=1)
        number(self.ess, "density.ess", lo=0, hi=1)
        choice(self.resampler, "density.resampler", RESAMPLERS)
        choice(self.regulariser, "density.regulariser", REGULARISERS)
        number(self.jitter, "density.jitter", lo=0, hi=1)
        number(self.speed_jitter, "density.speed_jitter", lo=0, hi=1)
        number(self.reseed_below, "density.reseed_below", lo=0, hi=1)
        choice(self.reseed_from, "density.reseed_from", RESEED_FROM)
        integer(self.predict_particles, "density.predict_particles", lo=0, hi=10_000_000)

    def params(self, *, junction: tuple[float, float] = (0.0, 0.0), jrad: float = 0.0,
               roads: bool = False) -> np.ndarray:
        """The kernels' ``params`` vector.

        Args:
            junction: The road junction ``(x, y)`` in cell units (road drivers turn there).
            jrad: Distance (cells) from the junction's axis within which a crossing counts.
            roads: Whether the map has a road network (else drivers turn only when blocked).
        """
        p = np.zeros(N_PARAMS)
        p[P_JX], p[P_JY] = junction
        p[P_JRAD] = jrad
        p[P_ROADS] = 1.0 if roads else 0.0
        p[P_LO], p[P_HI] = self.speed
        p[P_TURN] = self.turn_prob
        p[P_ROAD_SHARE] = {"road": 1.0, "random-heading": 0.0}.get(self.motion, self.road_share)
        p[P_ESS] = self.ess
        p[P_RESAMPLER] = RESAMPLERS.index(self.resampler)
        p[P_REGULARISER] = REGULARISERS.index(self.regulariser)
        p[P_JITTER] = self.jitter
        p[P_SPEED_JITTER] = self.speed_jitter
        p[P_RESEED] = self.reseed_below
        p[P_RESEED_FROM] = RESEED_FROM.index(self.reseed_from)
        p[P_PREDICT_N] = self.predict_particles
        return p


def initial_cdf(p0: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The cumulative initial density over the cells (row-major), on ``H > 0`` only.

    Raises:
        ZeroMassError: ``p0`` has no mass on a cell with ``H > 0``.
    """
    p = np.where(np.asarray(h) > 0.0, np.asarray(p0, dtype=np.float64), 0.0)
    if p.shape != np.shape(h) or not np.isfinite(p).all() or (p < 0).any():
        raise HmapsearchError(f"p0 must be a finite array >= 0 of the map's shape {np.shape(h)}")
    cdf = np.cumsum(p.ravel())
    if not cdf[-1] > 0.0:
        raise ZeroMassError("the initial density has no mass on a cell with H > 0: no particle "
                            "can be drawn")
    return cdf


@dataclass(frozen=True, kw_only=True, eq=False)
class ParticleDensity:
    """One particle cloud and the arrays its kernels need (see the module docstring).

    The arrays change in place; the container does not. Build one with :meth:`start`.
    """

    state: np.ndarray
    weights: np.ndarray
    counters: np.ndarray
    w: np.ndarray
    cdf: np.ndarray
    dirs: np.ndarray
    params: np.ndarray
    mark: np.ndarray
    scratch: np.ndarray

    @classmethod
    def start(cls, model: ParticleModel, hmap: HospitabilityMap | np.ndarray, p0: np.ndarray,
              rng: np.random.Generator, *,
              dirs: np.ndarray | None = None, junction: tuple[float, float] | None = None,
              jrad: float | None = None, roads: bool | None = None) -> ParticleDensity:
        """A cloud of ``model.particles`` particles drawn from the initial density ``p0``.

        Args:
            model: The settings.
            hmap: A :class:`~hmapsearch.hmap.HospitabilityMap` or a plain array ``H``.
            p0: The initial density (e.g. :func:`~hmapsearch.density.gaussian_initial`).
            rng: The generator of every draw.
            dirs, junction, jrad, roads: The road network as the true target sees it
                (junction in cell units); by default taken from the map's roads, as the
                simulation does, or none.
        """
        from hmapsearch.density.ftcs import barrier_weights

        h = as_array(hmap)
        net = hmap.roads if isinstance(hmap, HospitabilityMap) else None
        if net is not None:
            dx, dy = hmap.grid.dx, hmap.grid.dy
            junction = junction or (net.junction[0] / dx, net.junction[1] / dy)
            jrad = max(net.width, 1.0) / 2 + 0.5 if jrad is None else jrad
            dirs = tgt.directions(net.angles) if dirs is None else dirs
            roads = True if roads is None else roads
        w = barrier_weights(h)
        n = model.particles
        out = cls(state=np.zeros((n, N_PSTATE)), weights=np.zeros(n),
                  counters=np.zeros(N_COUNTERS, dtype=np.int64), w=w, cdf=initial_cdf(p0, h),
                  dirs=tgt.direction_table(tgt.directions(None) if dirs is None else dirs),
                  params=model.params(junction=junction or (0.0, 0.0), jrad=jrad or 0.0,
                                      roads=bool(roads)),
                  mark=np.zeros(h.shape, dtype=np.bool_), scratch=np.zeros((n, N_PSTATE)))
        init_particles(out.state, out.weights, out.cdf, out.w, out.dirs, out.params, rng)
        return out

    @property
    def steps(self) -> int:
        return int(self.counters[C_STEPS])

    @property
    def resamples(self) -> int:
        return int(self.counters[C_RESAMPLES])

    @property
    def reseeds(self) -> int:
        return int(self.counters[C_RESEEDS])

    def step(self, rng: np.random.Generator, steps: int = 1) -> None:
        """Move the cloud ``steps`` steps."""
        advance(self.state, self.counters, self.w, self.dirs, self.params, steps, rng)

    def look(self, sensed: np.ndarray, pd: float, rng: np.random.Generator) -> int:
        """The looks at the ``(row, col)`` cells ``sensed`` found nothing (:func:`update`).

        Returns ``particles.KEPT``, ``RESAMPLED`` or ``RESEEDED``.
        """
        cells = np.ascontiguousarray(np.asarray(sensed, dtype=np.int64).reshape(-1, 2))
        ny, nx = self.w.shape
        off = (cells[:, 0] < 0) | (cells[:, 0] >= ny) | (cells[:, 1] < 0) | (cells[:, 1] >= nx)
        if off.any():
            r, c = cells[off][0].tolist()
            raise HmapsearchError(f"sensed cell (row, col) = ({r}, {c}) lies off the {ny} x {nx} "
                                  "map")
        return int(update(self.state, self.weights, self.counters, cells, cells.shape[0],
                          float(pd), self.mark, self.scratch, self.cdf, self.w, self.dirs,
                          self.params, rng))

    def density(self, out: np.ndarray | None = None) -> np.ndarray:
        """The cloud binned onto the grid (sums to 1)."""
        out = np.empty(self.w.shape) if out is None else out
        bin_density(self.state, self.weights, out)
        return out

    def predict(self, horizon: int, rng: np.random.Generator) -> np.ndarray:
        """``(horizon, ny, nx)``: the densities predicted ``1 .. horizon`` steps ahead."""
        out = np.empty((horizon, *self.w.shape))
        predict(self.state, self.weights, self.scratch, self.w, self.dirs, self.params, rng, out)
        return out
