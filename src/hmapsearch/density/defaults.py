"""The shipped defaults of the multiple-model density (``density.model = "mixture"``):
its components when a scenario lists none and its smoothing (``density.smooth``).

The components were chosen on tuning seed 3141 (``hmapsearch forecast --trials 200 --seed
3141``); the held-out studies ran them. A smoothed candidate of three 1000-particle clouds
(the ``*/ppp-ti-mixture-smooth/1`` variants of ``scenarios/particles/mixture.toml``) was
measured on tuning seeds 3141 and 2718 and not adopted: it did not pass the forecast checks
there either (docs/concepts/density-models.md gives the figures).
"""

from __future__ import annotations

from typing import Any

#: ``density.smooth``'s default: no smoothing, the mixture's density is the blend of its
#: components as they are (the results of the shipped default were made so). One pass gives
#: the true cell mass in every trial but widens the early 90 % region (see the module note).
DEFAULT_SMOOTH = 0

#: The mixture's components when none are listed: road and random-heading particles (the
#: planners reading 1000 of each) and the diffusion for "unknown motion", chosen on tuning
#: seed 3141 (`hmapsearch forecast --trials 200 --seed 3141`); the held-out studies ran it.
DEFAULT_COMPONENTS: tuple[tuple[tuple[str, Any], ...], ...] = tuple(
    tuple(sorted(t.items())) for t in (
        {"model": "particles", "motion": "road", "particles": 2000, "regulariser": "cell",
         "reseed_from": "looks", "predict_particles": 1000, "weight": 0.4},
        {"model": "particles", "motion": "random-heading", "particles": 2000,
         "regulariser": "cell", "reseed_from": "looks", "predict_particles": 1000,
         "weight": 0.4},
        {"model": "diffusion", "weight": 0.2}))
