"""Target density: Fokker-Planck propagation and the hospitability measurement update; a
particle density (:mod:`hmapsearch.density.particles`)."""

from hmapsearch.density.cloud import ParticleDensity, ParticleModel
from hmapsearch.density.ftcs import (
    StepPlan,
    SubstepWarning,
    courant_number,
    plan_step,
    propagate,
    propagate_batch,
)
from hmapsearch.density.initial import gaussian_initial

__all__ = [
    "ParticleDensity",
    "ParticleModel",
    "StepPlan",
    "SubstepWarning",
    "courant_number",
    "gaussian_initial",
    "plan_step",
    "propagate",
    "propagate_batch",
]
