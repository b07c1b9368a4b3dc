"""The shipped defaults of the multiple-model density (``density.model = "mixture"``):
its components when a scenario lists none, its smoothing (``density.smooth``) and the
particle components' kernel (``density.bandwidth``).

Chosen on tuning seeds 3141 and 2718 only, by the forecast scores (``hmapsearch forecast
<scenario> --variant V --trials 200 --steps 25,50,100,200 --seed S`` over candidates of
``particles/mixture``'s settings, with and without looks): the held-out studies (report seed
5119) ran them. Candidates measured on seed 3141: two 1000-particle clouds and the diffusion
at 0.1 with the kernel's bandwidth 0, 2 or 4; the same with 500-particle clouds (bandwidth
2); the diffusion at 0.2 (bandwidth 0); two 2000-particle clouds, and two 4000-particle
clouds read through 1000-particle summaries (bandwidth 2). Seed 2718 re-measured the choice.
How many particles the clouds hold and the planners read was chosen on seed 3141 by P too
(``hmapsearch mc mixture/tuning --trials 1000 --seed 3141``, the ``p-*`` variants).
docs/concepts/density-models.md gives the figures.
"""

from __future__ import annotations

from typing import Any

#: ``density.smooth``'s default: no fixed passes over the blend (the kernel below follows
#: the clouds instead; one fixed pass widens the early 90 % region).
DEFAULT_SMOOTH = 0

#: ``density.bandwidth``'s default: each particle component read through a kernel of
#: variance ``2 A / N`` cells² per axis (about 12 particles under it). Without it the
#: 1000-particle histograms leave the late true cell on an empty or near-empty cell (90 %
#: coverage 0.57-0.60 at step 200 without looks, seed 3141); 4 widens the early regions.
DEFAULT_BANDWIDTH = 2.0

#: The mixture's components when none are listed: road and random-heading particles, 4000
#: each, the planners reading a 1000-particle summary of each cloud's prediction, and the
#: diffusion for "unknown motion" at 0.1 (0.2 made the 90 % region too wide early: coverage
#: 1.00 at step 25). 4000 particles because they scored better than 1000 and 2000 (log score
#: at steps 50-200 in both readings, the 90 % region at step 50 no longer too wide: coverage
#: 0.98 in both readings on seed 3141, 0.99 / 0.97 on seed 2718) and found the target as often
#: as time-indexed PPP on 1000 particles of the target's own motion in every P candidate row
#: (``p-c4000`` against ``p-ti-particles`` and ``p-read-all``, the 1000-particle clouds read
#: whole, in ``scenarios/mixture/tuning.toml``, tuning seed 3141), for 1.0 to 1.9 times the
#: CPU per trial of those rows (their stored trial seconds). Planners reading all 4000 were
#: not measured.
DEFAULT_COMPONENTS: tuple[tuple[tuple[str, Any], ...], ...] = tuple(
    tuple(sorted(t.items())) for t in (
        {"model": "particles", "motion": "road", "particles": 4000, "predict_particles": 1000,
         "regulariser": "cell", "reseed_from": "looks", "weight": 0.45},
        {"model": "particles", "motion": "random-heading", "particles": 4000,
         "predict_particles": 1000, "regulariser": "cell", "reseed_from": "looks",
         "weight": 0.45},
        {"model": "diffusion", "weight": 0.1}))
