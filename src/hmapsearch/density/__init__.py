"""Target density: Fokker-Planck propagation and the hospitability measurement update."""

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
    "StepPlan",
    "SubstepWarning",
    "courant_number",
    "gaussian_initial",
    "plan_step",
    "propagate",
    "propagate_batch",
]
