"""The field plan's clock and scales: its step, its search leg, the target's speed in cells
per step and the density's spread (see :mod:`hmapsearch.field.plan`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta

from hmapsearch.common.guards import format_duration
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.budget import geometry, search_start
from hmapsearch.field.geomap import FieldMap
from hmapsearch.field.mission import Mission, iso

#: A static target (speed 0) still gets this diffusion (cells per sqrt(step)), as σ must be > 0.
SIGMA_FLOOR = 1e-6


@dataclass(frozen=True, kw_only=True)
class Timing:
    """The plan's clock and scales, derived from the mission and the map.

    Attributes:
        cell_m: Cell side (the footprint), metres.
        step_s: Seconds per step (one footprint at the fastest UAV's speed).
        steps: Steps of the sortie (the endurance).
        sighting: When the target was seen.
        launch: When the UAVs take off.
        v_cells: The target's speed range in cells per step.
        v_rms: Its root-mean-square speed in cells per step.
        kappa: 1 in the plane, 2 on roads (see the module docstring).
        pace: Footprints of flight per step: 1 (a plan of an earlier version, whose steps
            were longer, is re-planned on its own clock).
        takeoff_s: Seconds from the launch to the search leg's first step
            (:func:`hmapsearch.field.budget.search_start`): step 0 is at
            ``launch + takeoff_s``.
    """

    cell_m: float
    step_s: float
    steps: int
    sighting: datetime
    launch: datetime
    v_cells: tuple[float, float]
    v_rms: float
    kappa: float
    pace: float = 1.0
    takeoff_s: float = 0.0

    @property
    def start(self) -> datetime:
        """When the search leg begins (step 0): the launch and the take-off."""
        return self.launch + timedelta(seconds=self.takeoff_s)

    @property
    def elapsed_steps(self) -> float:
        """Steps from the sighting to the search leg's first step."""
        return (self.start - self.sighting).total_seconds() / self.step_s

    def tau(self, t0: float, t1: float) -> float:
        """Integrated variance (cells²) of the density from ``t0`` to ``t1`` steps after the
        sighting."""
        return self.kappa * self.v_rms**2 * (t1 * t1 - t0 * t0) / 2.0

    @property
    def sigma(self) -> float:
        """The constant σ (cells per sqrt(step)) of the sortie."""
        t0 = self.elapsed_steps
        return max(math.sqrt(self.tau(t0, t0 + self.steps) / self.steps), SIGMA_FLOOR)

    def at(self, k: float) -> datetime:
        """The time of step ``k`` of the sortie."""
        return self.start + timedelta(seconds=float(k) * self.step_s)


def timing(mission: Mission, fm: FieldMap, pace: float = 1.0,
           search_s: float | None = None) -> Timing:
    """The :class:`Timing` of a mission on its map, a step lasting ``pace`` footprints, the
    search leg ``search_s`` seconds long (default: the endurance less the take-off and the
    reserve).

    Raises:
        HmapsearchError: a search leg shorter than one step.
    """
    seen, launch = mission.times()
    u = mission.uavs
    fleet = u.fleet()
    speed = max(a.speed_ms for a in fleet)
    step = pace * fm.cell / speed
    t0 = search_start(geometry(mission, fm))
    # the aircraft that may search longest: its own endurance less its own reserve
    a = max(fleet, key=lambda a: 60.0 * a.endurance_min - a.reserve_s)
    endurance, reserve = a.endurance_min, a.reserve_s
    if search_s is None:
        search_s = endurance * 60.0 - reserve - t0
    steps = math.floor(search_s / step + 1e-9)
    if steps < 1:
        raise HmapsearchError(
            f"uavs.endurance_min = {endurance!r} leaves {max(search_s, 0):.0f} s to "
            f"search after the take-off ({t0:.0f} s) and the reserve ({reserve:.0f} s), "
            f"before the way home: less than one step ({step:.3g} s: one {fm.cell:g} m "
            f"footprint at {speed:g} m/s)")
    per = step / fm.cell / 3.6  # km/h -> cells per step
    lo, hi = mission.target.speed_kmh
    return Timing(cell_m=fm.cell, step_s=step, steps=steps, sighting=seen, launch=launch,
                  v_cells=(lo * per, hi * per), v_rms=mission.target.rms_ms * step / fm.cell,
                  kappa=2.0 if mission.target.motion == "road" else 1.0, pace=pace,
                  takeoff_s=t0)


def since_sighting(t: Timing) -> str:
    """What the spread before the launch covers, for its messages."""
    return (f"the sighting at {iso(t.sighting)}, {format_duration(t.elapsed_steps * t.step_s)} "
            f"before the search starts at {iso(t.start)}: spreading the density over that "
            "time")


def snapshot_steps(mission: Mission, t: Timing) -> list[int]:
    """The steps at which the density is written."""
    if mission.output.snapshots_min:
        ks = [round(m * 60.0 / t.step_s) for m in mission.output.snapshots_min]
    else:
        ks = [round(f * (t.steps - 1)) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    return sorted({min(max(k, 0), t.steps - 1) for k in ks})


