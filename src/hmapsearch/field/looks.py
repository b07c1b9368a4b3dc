"""The density of a field plan: the sighting's, its spread, and the looks along the routes.

See :mod:`hmapsearch.field.plan` for the model.
"""

from __future__ import annotations

import math
import sys
import warnings

import numpy as np

from hmapsearch.common.guards import check_work
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.geomap import FieldMap
from hmapsearch.field.mission import Mission
from hmapsearch.sim import Tracker, TrialSetup
from hmapsearch.vehicle import footprint_bounds


def spread(p: np.ndarray, fm: FieldMap, mission: Mission, tau: float, steps: float,
           what: str = "the spread") -> np.ndarray:
    """Propagate ``p`` with integrated variance ``tau`` (cells²) over ``steps`` steps, with no
    looks (eq. 6 and the map's update, once per step).

    Raises:
        HmapsearchError: it would take more than :func:`hmapsearch.common.guards.work_limit` cell
            updates; the message begins with ``what`` (the time it covers, and from what).
    """
    from hmapsearch.density import propagate

    if tau <= 0.0:
        return p
    n = max(1, round(steps))
    # FTCS sub-steps per step (plan_step): dt·(σx² + σy²) = 2 tau / n; not held to the limit
    # per step of a trial, the whole spread is held to the work limit instead
    nsub = max(1.0, math.ceil(2.0 * tau / n - 1e-12))
    ny, nx = fm.shape
    check_work(n * nsub * nx * ny, f"{what}: {n} steps of {nsub:.3g} FTCS sub-steps on {nx} x "
               f"{ny} cells", "a sighting or a gap that long leaves the target wherever the map "
               "lets it be; give a later time")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sub-steps are expected here
        return propagate(p, steps=n, dt=1.0, sigma=math.sqrt(tau / n), hmap=fm.tm.hmap,
                         hmap_mode=mission.density.hmap_mode,
                         boundary=mission.density.boundary, max_substeps=sys.maxsize)


def sighting_density(mission: Mission, fm: FieldMap) -> np.ndarray:
    """``p`` at the sighting: a Gaussian of ``sigma_m`` times ``H``, normalised (SPEC §3).

    Raises:
        HmapsearchError: the sighting lies outside the map or far from any hospitable cell.
    """
    from hmapsearch.density import gaussian_initial

    s = mission.sighting
    fm.cell_of(s.lonlat, "sighting.lonlat")
    col, row = fm.tm.lonlat_to_cell(*s.lonlat)
    h = fm.tm.hmap
    rr, cc = np.nonzero(h.values > 0)
    near = float(np.min(np.hypot(cc + 0.5 - col, rr + 0.5 - row))) * fm.cell
    if near > 3.0 * s.sigma_m + fm.cell:
        raise HmapsearchError(
            f"sighting.lonlat {list(s.lonlat)!r} lies {near:.0f} m from the nearest hospitable "
            f"cell, more than 3 sighting.sigma_m ({3 * s.sigma_m:g} m)"
            + (" (target.motion = 'road': the map is cut to the roads)"
               if mission.target.motion == "road" else ""))
    sigma0 = max(s.sigma_m / fm.cell, 0.5)  # below half a cell the Gaussian is one cell
    return gaussian_initial(h.grid, (col, row), sigma0, h)


class LookTracker(Tracker):
    """Per step: the probability ``q_k = Pd · (mass of p_k in the looked-at cells)`` of a
    detection at step ``k`` given none before; and the density at the steps in ``keep``."""

    def __init__(self, steps: int, keep, pd: float) -> None:
        self.density_steps = range(steps)  # every step (a range: O(1) membership)
        self.keep = {int(k) for k in keep}
        self.pd = float(pd)

    def start(self, setup: TrialSetup) -> None:
        self._r = setup.footprint
        self._q: list[float] = []
        self.kept: dict[int, np.ndarray] = {}

    def step(self, k, positions, target, density) -> None:
        ny, nx = density.shape
        looked = np.zeros(density.shape, dtype=bool)
        for row, col in positions:
            r0, r1, c0, c1 = footprint_bounds(row, col, self._r, ny, nx)
            looked[r0:r1, c0:c1] = True
        self._q.append(self.pd * min(float(density[looked].sum()), 1.0))
        if k in self.keep:
            self.kept[k] = density.copy()

    @property
    def q(self) -> np.ndarray:
        return np.asarray(self._q)


def success_curve(q: np.ndarray) -> np.ndarray:
    """Cumulative probability of success ``1 - prod(1 - q_k)``."""
    return 1.0 - np.cumprod(1.0 - np.asarray(q, dtype=np.float64))
