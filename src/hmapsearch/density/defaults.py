"""The shipped defaults of the multiple-model density (``density.model = "mixture"``):
its components when a scenario lists none and its smoothing (``density.smooth``).

How they were chosen: ``hmapsearch forecast particles/mixture --variant V --trials 200
--steps 25,50,100,200 --seed S`` with ``density.components`` / ``density.smooth`` overridden,
on the tuning seeds 3141 and 2718 only (never the report seed 5119 of
``hmapsearch reproduce forecast``), both target readings, time-indexed PPP; see
docs/concepts/density-models.md for the figures.
"""

from __future__ import annotations

from typing import Any

#: ``density.smooth``'s default: one pass of the binomial kernel over a mixture's density,
#: chosen with :data:`DEFAULT_COMPONENTS` on the same tuning seeds (two passes made the 90 %
#: region too wide at steps 25 and 50, 90 % coverage 1.00, and did not mend step 200 on seed
#: 2718).
DEFAULT_SMOOTH = 1

#: The mixture's components when none are listed, chosen by the forecast scores of
#: `hmapsearch forecast` (time-indexed PPP, Table II, both target readings, 200 trials) on
#: tuning seeds 3141 and 2718 only (never the report seed): 1000 road drivers and 1000
#: random-heading walkers with the speed prior (the two motions the target may have), and for
#: "unknown motion" 1000 walkers at any speed up to twice the prior's top (0 to 0.3 cells per
#: step) that also turn at random (5 % a step: ballistic at first, diffusive later, the shape
#: of a target whose motion is not known). The paper's diffusion is not one of them: it is far
#: too wide early (it spreads at sigma per step whatever the target does) and, for a road
#: driver, behind later. Weights 0.4 / 0.4 / 0.2 (the looks barely move them: "not found" says
#: little about which motion it is). Each cloud: the exact regulariser (a resampled copy stays
#: in its cell) and re-seeding on the looks; the planners read 250 of each (the cost:
#: `python benchmarks/run.py bench_mixture`). With :data:`DEFAULT_SMOOTH` the mixture's
#: histogram is smoothed: unsmoothed, these three clouds gave the true cell no mass in 11-16 %
#: of the unfound trials at step 200 (each cloud alone: 40-55 %).
DEFAULT_COMPONENTS: tuple[tuple[tuple[str, Any], ...], ...] = tuple(
    tuple(sorted(t.items())) for t in (
        {"model": "particles", "motion": "road", "particles": 1000, "regulariser": "cell",
         "reseed_from": "looks", "predict_particles": 250, "weight": 0.4},
        {"model": "particles", "motion": "random-heading", "particles": 1000,
         "regulariser": "cell", "reseed_from": "looks", "predict_particles": 250,
         "weight": 0.4},
        {"model": "particles", "motion": "random-heading", "particles": 1000,
         "speed": (0.0, 0.3), "turn_prob": 0.05, "regulariser": "cell",
         "reseed_from": "looks", "predict_particles": 250, "weight": 0.2}))
