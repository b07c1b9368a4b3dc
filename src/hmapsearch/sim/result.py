"""The record of one trial, and metrics computed from it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hmapsearch.errors import HmapsearchError


@dataclass(frozen=True, kw_only=True)
class TrialResult:
    """The record of one trial.

    Attributes:
        found: Whether the mobile target was detected.
        T: Steps to detection on the scenario's clock (``None`` when not found).
        k_detect: Step of the detection (``None`` when not found).
        k_arrival: Step at which a converging vehicle first covered the last-known position
            (``None`` if none did).
        steps: Steps simulated.
        false_alarms: Looks that reported a target where there was none.
        static_found: Static targets found by any vehicle.
        paths: ``(steps, m, 2)`` vehicle cells at the start of every step, when recorded (one
            row more when a tracker stopped the trial: the state it stopped at).
        target_path: ``(steps, 2)`` world ``(x, y)`` of the target, likewise.
        snapshots: ``{step: density}`` at the scenario's snapshot steps, when recorded.
        stopped: A tracker ended the trial early.
        resamples: A particle density's resamplings during the trial (``None`` for the
            diffusions); not in :meth:`record`.
        reseeds: A particle density's re-seeds (a look that left almost no weight: the cloud
            drawn afresh from the motion model); ``None`` for the diffusions; not in
            :meth:`record`.
        weights: ``(steps, components)`` a mixture density's component weights at the start
            of every step (the priors' order), when recorded; ``None`` for another model.
    """

    found: bool
    T: int | None
    k_detect: int | None
    k_arrival: int | None
    steps: int
    false_alarms: int
    static_found: int
    paths: np.ndarray | None = None
    target_path: np.ndarray | None = None
    snapshots: dict[int, np.ndarray] | None = None
    stopped: bool = False
    resamples: int | None = None
    reseeds: int | None = None
    weights: np.ndarray | None = None

    def record(self) -> dict[str, object]:
        """The scalar fields, as plain data."""
        return {"found": self.found, "T": self.T, "k_detect": self.k_detect,
                "k_arrival": self.k_arrival, "steps": self.steps,
                "false_alarms": self.false_alarms, "static_found": self.static_found}


def first_arrival_share_on_roads(setup, result: TrialResult, vehicle: int) -> float:
    """Share of the cells a vehicle visits after it first reaches the last-known position that
    lie on ``H > 0`` (the paper's Fig. 4 behaviour)."""
    if result.paths is None:
        raise HmapsearchError("the trial was run without record=True")
    path = result.paths[:, vehicle]
    lr, lc = setup.last_known_cell
    half = setup.footprint // 2
    hit = np.flatnonzero((np.abs(path[:, 0] - lr) <= half) & (np.abs(path[:, 1] - lc) <= half))
    if hit.size == 0:
        return math.nan
    after = path[hit[0]:]
    return float((setup.hmap[after[:, 0], after[:, 1]] > 0).mean())
