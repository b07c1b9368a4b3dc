"""Forecast scores: how honest a target density is about where the true target is.

:func:`score` scores densities against true cells (coverage of the highest-density regions
by a randomised PIT, the log score, the share of zero mass on the true cell, the area of the
90 % region; :mod:`~hmapsearch.forecast.scoring`); :func:`forecast` runs a scenario's trials
and scores the densities they carry, without and with their looks, beside the uniform
density on ``H > 0`` (:mod:`~hmapsearch.forecast.collect`). ``hmapsearch forecast`` prints
the table (:mod:`~hmapsearch.forecast.report`).
"""

from hmapsearch.forecast.collect import Forecast, StepScores, forecast, target_cells
from hmapsearch.forecast.scoring import (
    FLOOR,
    LEVELS,
    RELIABILITY,
    Scores,
    Terms,
    score,
    summarise,
    terms,
    uniform,
)

__all__ = ["FLOOR", "LEVELS", "RELIABILITY", "Forecast", "Scores", "StepScores", "Terms",
           "forecast", "score", "summarise", "target_cells", "terms", "uniform"]
