"""Particle density kernels: particle-steps per second on one core, and the cost of a look,
a binning and a prediction (2000 particles, 100 x 100 maps)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from common import header, median_time
from hmapsearch import HospitabilityMap, three_roads
from hmapsearch.density import ParticleDensity, ParticleModel, gaussian_initial
from hmapsearch.density import particles as pt

N = 2000
STEPS = 400  # one Table II trial's horizon


def maps() -> dict[str, HospitabilityMap]:
    return {"three_roads 100, width 4": three_roads(100, 4),
            "three_roads 100, width 1": three_roads(100, 1),
            "open 100 x 100": HospitabilityMap(values=np.ones((100, 100)))}


def cloud(h: HospitabilityMap, model: ParticleModel, seed: int = 1) -> ParticleDensity:
    centre = h.roads.junction if h.roads is not None else (50.0, 50.0)
    p0 = gaussian_initial(h.grid, centre, 1.0, h)
    return ParticleDensity.start(model, h, p0, np.random.default_rng(seed))


def steps_per_second(h: HospitabilityMap, model: ParticleModel,
                     clock: Callable[[], float] = time.process_time) -> float:
    """Particle-steps/s of ``STEPS`` steps from the initial cloud (a trial's worth)."""
    d = cloud(h, model)
    start = d.state.copy()
    rng = np.random.default_rng(2)

    def run() -> None:
        d.state[:] = start
        d.step(rng, STEPS)

    return N * STEPS / median_time(run, repeat=5, clock=clock)


def per_call(h: HospitabilityMap) -> dict[str, float]:
    """Microseconds per kernel call mid-trial (preallocated arrays, as in a compiled loop):
    a look at 4 cells with its update, a binning, a 3-step prediction."""
    d = cloud(h, ParticleModel(particles=N))
    rng = np.random.default_rng(3)
    d.step(rng, 100)
    ny, nx = h.shape
    cells = np.array([[ny // 2, nx // 2 + k] for k in range(4)], dtype=np.int64)
    out = np.empty(h.shape)
    ahead = np.empty((3, *h.shape))

    def look() -> None:
        pt.update(d.state, d.weights, d.counters, cells, 4, 0.9, d.mark, d.scratch, d.cdf, d.w,
                  d.dirs, d.params, rng)

    def predict() -> None:
        pt.predict(d.state, d.weights, d.scratch, d.w, d.dirs, d.params, rng, ahead)

    clock = time.process_time
    return {"look": median_time(look, number=200, clock=clock) * 1e6,
            "bin": median_time(lambda: pt.bin_density(d.state, d.weights, out), number=200,
                               clock=clock) * 1e6,
            "predict3": median_time(predict, number=50, clock=clock) * 1e6}


def accuracy(h: HospitabilityMap, sizes: tuple[int, ...] = (250, 500, 1000, 2000, 4000, 8000),
             at: tuple[int, ...] = (50, 200, 400), ref: int = 400_000) -> dict[int, list[float]]:
    """L1 distance of the binned cloud of ``N`` particles to a ``ref``-particle cloud at the
    steps ``at`` (no looks): how far the density planners see is from the model's own, by N.
    Mean over 4 seeds."""
    model = ParticleModel(particles=ref, motion="mixed")
    exact = []
    d = cloud(h, model, seed=100)
    rng = np.random.default_rng(101)
    for k in np.diff((0, *at)):
        d.step(rng, int(k))
        exact.append(d.density())
    out: dict[int, list[float]] = {}
    for n in sizes:
        errs = np.zeros(len(at))
        for seed in range(4):
            d = cloud(h, ParticleModel(particles=n, motion="mixed"), seed=seed)
            rng = np.random.default_rng(seed + 10)
            for q, k in enumerate(np.diff((0, *at))):
                d.step(rng, int(k))
                errs[q] += np.abs(d.density() - exact[q]).sum() / 4
        out[n] = list(errs)
    return out


def main() -> None:
    header(f"Particle density: {N} particles, {STEPS} steps from the last sighting, one core "
           "(M particle-steps/s per CPU second, median of 5)")
    models = {"road": ParticleModel(particles=N, motion="road"),
              "random-heading": ParticleModel(particles=N, motion="random-heading"),
              "mixed": ParticleModel(particles=N, motion="mixed"),
              "road, turn 0.01": ParticleModel(particles=N, motion="road", turn_prob=0.01),
              "mixed, turn 0.01": ParticleModel(particles=N, motion="mixed",
                                                   turn_prob=0.01)}
    hs = maps()
    print(f"{'motion':<18}" + "".join(f"{name:>26}" for name in hs))
    for label, model in models.items():
        rates = [steps_per_second(h, model) / 1e6 for h in hs.values()]
        print(f"{label:<18}" + "".join(f"{r:>26.1f}" for r in rates))
    h = hs["three_roads 100, width 4"]
    wall = steps_per_second(h, models["road"], clock=time.perf_counter) / 1e6
    print(f"road on three_roads 100, width 4, by the wall clock: {wall:.1f} M particle-steps/s")
    c = per_call(h)
    print(f"three_roads 100, width 4, mid-trial: look + update {c['look']:.1f} us, binning "
          f"{c['bin']:.1f} us, 3-step prediction {c['predict3']:.1f} us")
    at = (50, 200, 400)
    header("Particle density: L1 distance of the binned cloud to a 400 000-particle cloud "
           "(three_roads 100, width 4, mixed motion, no looks; mean of 4 seeds)")
    print(f"{'particles':>9}" + "".join(f"{'step ' + str(k):>10}" for k in at))
    for n, errs in accuracy(h, at=at).items():
        print(f"{n:>9}" + "".join(f"{e:>10.3f}" for e in errs))


if __name__ == "__main__":
    main()
