"""One simulated search (SPEC §4, §6-9): the step (:mod:`~hmapsearch.sim.steps`), the engines
(:mod:`~hmapsearch.sim.engine`), trackers, seeds and the trial record.

Build a :class:`TrialSetup` from a scenario with :func:`hmapsearch.config.assemble.build_setup`.
"""

from hmapsearch.sim.engine import ENGINES, Trial, run_trial, run_trials
from hmapsearch.sim.result import TrialResult, first_arrival_share_on_roads
from hmapsearch.sim.seeds import generators, trial_seed
from hmapsearch.sim.setup import TrialParams, TrialSetup, trial_params
from hmapsearch.sim.trackers import (
    DensityTracker,
    DetectionTracker,
    PathTracker,
    Tracker,
    WeightTracker,
)

__all__ = [
    "ENGINES",
    "DensityTracker",
    "DetectionTracker",
    "PathTracker",
    "Tracker",
    "Trial",
    "TrialParams",
    "TrialResult",
    "TrialSetup",
    "WeightTracker",
    "first_arrival_share_on_roads",
    "generators",
    "run_trial",
    "run_trials",
    "trial_params",
    "trial_seed",
]
