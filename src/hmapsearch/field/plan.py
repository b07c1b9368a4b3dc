r"""A field plan: where the UAVs should fly now, and how likely they are to find the target.

Units: one cell is one UAV footprint (the smallest of a mixed team), one step the time the
fastest UAV needs to fly it (``step = footprint / speed``). There is no simulated target: the
planners run against the density alone, and every look is negative information, as in a real
search where nothing has been found yet.

**The spread of the density [choice].** The density's variance grows as that of a target that
set off from the sighting at a speed drawn uniformly from ``target.speed_kmh``, in a uniformly
random direction, and kept going (both of SPEC §7's readings drive straight on until blocked):
per axis :math:`\overline{v^2} t^2 / 2` in the plane (``random-heading``), and
:math:`\overline{v^2} t^2` along a road (``road``: the map is cut to the roads, so the
diffusion is one-dimensional). A diffusion has variance :math:`\int \sigma^2 dt`, so the
density is propagated with the integrated variance
:math:`\tau(t_0, t_1) = \kappa \overline{v^2} (t_1^2 - t_0^2) / 2` (``κ = 1`` in the plane,
``2`` on roads): exactly over the time before the launch, and with the constant
:math:`\sigma^2 = \tau / T` over the sortie, which is exact at its end and wider in between.
The speed is the speed on the most hospitable cells; the barrier walk slows it elsewhere.

**The clock as flown [choice].** A step lasts the time the fastest aircraft needs to fly one
footprint straight; each aircraft reaches its next cell at the step nearest the time its
flight there takes (a diagonal 1.41 footprints, a fixed-wing's turn its Dubins curve), so the
density's clock, the planner's present and future and the waypoints' times all follow the
flown times, each arrival within half a step of it (:mod:`hmapsearch.field.sortie`).

**The probability of success.** With :math:`p_k` the density at step ``k`` (conditioned on all
earlier looks) and :math:`L_k` the cells looked at, the chance of a detection at step ``k``,
not before, is :math:`q_k = P_d \sum_{L_k} p_k`, and the plan succeeds by step ``K`` with
probability :math:`1 - \prod_{k \le K} (1 - q_k)`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

from hmapsearch.assemble import build_setup
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.flight import Flight
from hmapsearch.field.geomap import FieldMap, field_map
from hmapsearch.field.mission import Mission, iso
from hmapsearch.field.sortie import Sortie, fly
from hmapsearch.guards import check_work, format_duration
from hmapsearch.sim import Tracker, TrialSetup
from hmapsearch.vehicle import footprint_bounds, heading_towards

#: The most density the recording of one plan may hold (bytes).
MAX_RECORD_BYTES = 2 * 1024**3
#: A static target (speed 0) still gets this diffusion (cells per sqrt(step)), as σ must be > 0.
SIGMA_FLOOR = 1e-6


@dataclass(frozen=True, kw_only=True)
class Timing:
    """The plan's clock and scales, derived from the mission and the map.

    Attributes:
        cell_m: Cell side (the footprint), metres.
        step_s: Seconds per step (``pace`` footprints at the fastest UAV's speed).
        steps: Steps of the sortie (the endurance).
        sighting: When the target was seen.
        launch: When the UAVs take off.
        v_cells: The target's speed range in cells per step.
        v_rms: Its root-mean-square speed in cells per step.
        kappa: 1 in the plane, 2 on roads (see the module docstring).
        pace: Footprints of flight per step: 1 (a plan of an earlier version, whose steps
            were longer, is re-planned on its own clock).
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

    @property
    def elapsed_steps(self) -> float:
        """Steps from the sighting to the launch."""
        return (self.launch - self.sighting).total_seconds() / self.step_s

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
        return self.launch + timedelta(seconds=float(k) * self.step_s)


def timing(mission: Mission, fm: FieldMap, pace: float = 1.0) -> Timing:
    """The :class:`Timing` of a mission on its map, a step lasting ``pace`` footprints.

    Raises:
        HmapsearchError: an endurance shorter than one step.
    """
    seen, launch = mission.times()
    fleet = mission.uavs.fleet()
    speed = max(a.speed_ms for a in fleet)
    endurance = max(a.endurance_min for a in fleet)
    step = pace * fm.cell / speed
    steps = math.floor(endurance * 60.0 / step + 1e-9)
    if steps < 1:
        raise HmapsearchError(f"uavs.endurance_min = {endurance!r} is shorter than one "
                              f"step ({step:.3g} s: one {fm.cell:g} m footprint at "
                              f"{speed:g} m/s)")
    per = step / fm.cell / 3.6  # km/h -> cells per step
    lo, hi = mission.target.speed_kmh
    return Timing(cell_m=fm.cell, step_s=step, steps=steps, sighting=seen, launch=launch,
                  v_cells=(lo * per, hi * per), v_rms=mission.target.rms_ms * step / fm.cell,
                  kappa=2.0 if mission.target.motion == "road" else 1.0, pace=pace)


def spread(p: np.ndarray, fm: FieldMap, mission: Mission, tau: float, steps: float,
           what: str = "the spread") -> np.ndarray:
    """Propagate ``p`` with integrated variance ``tau`` (cells²) over ``steps`` steps, with no
    looks (eq. 6 and the map's update, once per step).

    Raises:
        HmapsearchError: it would take more than :func:`hmapsearch.guards.work_limit` cell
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


def _since_sighting(t: Timing) -> str:
    """What the spread before the launch covers, for its messages."""
    return (f"the sighting at {iso(t.sighting)}, {format_duration(t.elapsed_steps * t.step_s)} "
            f"before the launch at {iso(t.launch)}: spreading the density over that time")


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


@dataclass(frozen=True, kw_only=True)
class Plan:
    """A planned sortie and what it is worth under the model.

    Attributes:
        mission: The mission, its launch time pinned.
        fmap: The map.
        timing: Clock and scales.
        paths: ``(steps, m, 2)`` planned cells ``(row, col)`` of each UAV at each step.
        q: Probability of a detection at each step given none before.
        success: Cumulative probability of success after each step.
        densities: The density at chosen steps (0: at launch).
        p_launch: The density at launch.
        seconds: Planning time.
        notes: Remarks to show the user.
        flown: Flown tracks of the earlier sortie (grid CRS ``(n, 2)`` arrays), for re-plans.
        flights: Each UAV's route as flown (:class:`hmapsearch.field.flight.Flight`): its
            cells, headings, flown times and plan steps.
    """

    mission: Mission
    fmap: FieldMap
    timing: Timing
    paths: np.ndarray
    q: np.ndarray
    success: np.ndarray
    densities: dict[int, np.ndarray]
    p_launch: np.ndarray
    seconds: float
    notes: tuple[str, ...] = ()
    flown: tuple[np.ndarray, ...] = ()
    flights: tuple[Flight, ...] = ()

    def time_to(self, level: float) -> float | None:
        """Seconds after launch at which the success reaches ``level`` (``None``: never)."""
        hit = np.flatnonzero(self.success >= level)
        return float(hit[0] * self.timing.step_s) if hit.size else None


def snapshot_steps(mission: Mission, t: Timing) -> list[int]:
    """The steps at which the density is written."""
    if mission.output.snapshots_min:
        ks = [round(m * 60.0 / t.step_s) for m in mission.output.snapshots_min]
    else:
        ks = [round(f * (t.steps - 1)) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    return sorted({min(max(k, 0), t.steps - 1) for k in ks})


def _starts(mission: Mission, fm: FieldMap) -> tuple[tuple[int, int, int], ...]:
    col, row = fm.tm.lonlat_to_cell(*mission.sighting.lonlat)
    out = []
    where = "uavs.aircraft[{}].launch" if mission.uavs.aircraft else "uavs.launch[{}]"
    for i, ll in enumerate(mission.uavs.launches):
        r, c = fm.cell_of(ll, where.format(i))
        out.append((r, c, heading_towards(r, c, (row - 0.5, col - 0.5))))
    return tuple(out)


def plan_setup(mission: Mission, fm: FieldMap, t: Timing, p0: np.ndarray,
               footprint: int = 1) -> TrialSetup:
    """The trial of a plan: the mission's UAVs and planner on the map, no true target;
    ``footprint`` the side in cells of the vehicles' footprint (the largest of the team's)."""
    from hmapsearch.scenario import (
        DensityConfig,
        MapConfig,
        RunConfig,
        Scenario,
        TargetConfig,
        VehiclesConfig,
    )

    starts = _starts(mission, fm)
    u, d = mission.uavs, mission.density
    eps = d.eps_rel if d.eps_rel is not None else (1.0 - u.pd if u.pd < 1.0 else 1e-3)
    col, row = fm.tm.lonlat_to_cell(*mission.sighting.lonlat)
    ny, nx = fm.shape
    planner = mission.planner.make(mission.base_dir)
    with tempfile.TemporaryDirectory() as tmp:
        np.save(Path(tmp) / "hmap.npy", fm.tm.hmap.values)
        sc = Scenario(
            name=mission.name, base_dir=tmp,
            map=MapConfig(kind="array", file="hmap.npy"),
            density=DensityConfig(sigma=(t.sigma, t.sigma), dt=1.0, eps_rel=eps,
                                  boundary=d.boundary, hmap_mode=d.hmap_mode,
                                  last_known=(col, row)),
            vehicles=VehiclesConfig(count=len(starts), converging=len(starts), starts=starts,
                                    footprint=footprint, pd=u.pd),
            # no simulated target: its start disc only has to reach a hospitable cell
            target=TargetConfig(speed=0.0, start_radius=float(nx + ny)),
            planner=mission.planner,
            run=RunConfig(max_steps=t.steps, clock="launch", stop_on_detection=False,
                          snapshots=()),
        )
        # the sub-steps per step are bounded by the sortie's work (_sortie), not by the limit
        # per step a Monte Carlo trial of unknown length has
        setup = build_setup(sc, planner=planner, max_substeps=sys.maxsize)
    return dataclasses.replace(setup, p0=np.ascontiguousarray(p0), target_present=False)


def _reach_note(mission: Mission, fm: FieldMap, t: Timing) -> str | None:
    col, row = fm.tm.lonlat_to_cell(*mission.sighting.lonlat)
    ny, nx = fm.shape
    edge = min(col, row, nx - col, ny - row) * fm.cell
    reach = mission.target.speed_kmh[1] / 3.6 * (
        (t.launch - t.sighting).total_seconds() + t.steps * t.step_s)
    if reach <= edge:
        return None
    return (f"note: at {mission.target.speed_kmh[1]:g} km/h the target could have reached the "
            f"map's edge by the end of the sortie ({reach / 1000:.2f} km; the nearest edge is "
            f"{edge / 1000:.2f} km from the sighting): the plan assumes it is still on the map")


def plan_mission(mission: Mission, *, fmap: FieldMap | None = None,
                 p_launch: np.ndarray | None = None, notes: tuple[str, ...] = (),
                 flown: tuple[np.ndarray, ...] = ()) -> Plan:
    """Plan a sortie.

    Args:
        mission: The mission.
        fmap: Its map, when already built (:func:`field_map`).
        p_launch: The density at launch; default the sighting's, propagated over the time
            since (a re-plan gives the density updated by the flown tracks).
        notes: Remarks carried into the plan.
        flown: Tracks flown before (for the figure of a re-plan).

    Raises:
        HmapsearchError: a launch point or the sighting outside the map, and the errors of
            :func:`field_map` and :func:`timing`.
    """
    t0 = time.perf_counter()
    _, launch = mission.times()
    mission = mission.with_launch(launch)  # pin "now"
    fm = fmap if fmap is not None else field_map(mission)
    timing(mission, fm)  # the checks first: endurance, launch points, sighting
    _starts(mission, fm)
    seen = sighting_density(mission, fm) if p_launch is None else None
    t = timing(mission, fm)
    p0 = p_launch if seen is None else spread(seen, fm, mission, t.tau(0.0, t.elapsed_steps),
                                              t.elapsed_steps, _since_sighting(t))
    sortie = _sortie(mission, fm, t, p0)
    note = _reach_note(mission, fm, t)
    return Plan(mission=mission, fmap=fm, timing=t, paths=sortie.paths, q=sortie.q,
                success=success_curve(sortie.q), densities=dict(sortie.kept),
                p_launch=p0, seconds=time.perf_counter() - t0,
                notes=tuple(notes) + _team_notes(mission, fm) + ((note,) if note else ()),
                flown=flown, flights=sortie.flights)


def _sortie(mission: Mission, fm: FieldMap, t: Timing, p0: np.ndarray) -> Sortie:
    """Run the plan's trial on the flown clock (:mod:`hmapsearch.field.sortie`)."""
    ny, nx = fm.shape
    need = t.steps * ny * nx * 8
    if need > MAX_RECORD_BYTES:
        raise HmapsearchError(
            f"the plan would record {need / 1024**3:.1f} GB of density ({t.steps} steps of a "
            f"{nx} x {ny} map): give a larger uavs.footprint_m or a shorter "
            "uavs.endurance_min")
    lo, hi = mission.target.speed_kmh
    nsub = max(1, math.ceil(2.0 * t.sigma**2 - 1e-12))  # FTCS sub-steps per step (plan_step)
    check_work(t.steps * nsub * nx * ny,
               f"the sortie: {t.steps} steps of {nsub} FTCS sub-steps on {nx} x {ny} cells "
               f"(the target at {lo:g}-{hi:g} km/h, {t.v_cells[1]:.3g} cells a step at most, "
               f"seen {format_duration(t.elapsed_steps * t.step_s)} before the launch)",
               "give a lower target.speed_kmh, a later sighting or a shorter "
               "uavs.endurance_min")
    fleet = mission.uavs.fleet()
    side = max(a.cells(fm.cell) for a in fleet)
    setup = plan_setup(mission, fm, t, p0, footprint=side)
    return fly(setup, fleet, _starts(mission, fm), fm.cell, t.step_s, t.steps, mission.uavs.pd,
               snapshot_steps(mission, t))


def _team_notes(mission: Mission, fm: FieldMap) -> tuple[str, ...]:
    """A note for each footprint the grid holds only in part."""
    out = []
    for a in mission.uavs.fleet():
        n = a.cells(fm.cell)
        if a.footprint_m > (n + 0.01) * fm.cell:
            out.append(f"note: UAV {a.index + 1}'s footprint ({a.footprint_m:.4g} m) is "
                       f"counted as {n} x {n} cells of {fm.cell:.4g} m (the largest odd square "
                       "it holds whole); the rest of it is not claimed as looked at")
    return tuple(out)


def _minutes(s: float | None) -> str:
    return "not reached" if s is None else f"after {s / 60:.1f} min"


def summary(plan: Plan) -> str:
    """What the plan derived and what it is worth, a few lines."""
    from hmapsearch.field.sortie import flight_lines

    m, t, fm = plan.mission, plan.timing, plan.fmap
    fleet = m.uavs.fleet()
    ny, nx = fm.shape
    lo, hi = m.target.speed_kmh
    elapsed = (t.launch - t.sighting).total_seconds()
    speeds = "/".join(sorted({f"{a.speed_ms:g}" for a in fleet}, key=float))
    endurance = "/".join(sorted({f"{a.endurance_min:g}" for a in fleet}, key=float))
    lines = [
        f"mission {m.name!r}: {len(fleet)} UAV(s) at {speeds} m/s, footprint "
        f"{fm.cell:.4g} m, {endurance} min endurance, planner {m.planner.name!r}, "
        f"launch {iso(t.launch)}",
        f"map: {nx} x {ny} cells of {fm.cell:.4g} m ({fm.source}), "
        f"{100 * (fm.tm.hmap.values > 0).mean():.1f} % hospitable, "
        f"{100 * fm.roads.mean():.1f} % road",
        *flight_lines(fleet, plan.flights, t.step_s, fm.cell),
        f"the sortie: {t.steps} steps",
        f"target: {lo:g}-{hi:g} km/h = {t.v_cells[0]:.3g}-{t.v_cells[1]:.3g} cells/step, "
        f"{m.target.motion}; seen {elapsed / 60:.1f} min before launch "
        f"({t.elapsed_steps:.0f} steps)",
        f"density: sigma = {t.sigma:.3g} cells/sqrt(step) over the sortie (straight-line "
        f"spread at the rms speed {m.target.rms_ms * 3.6:.2f} km/h); sighting sigma "
        f"{m.sighting.sigma_m:g} m",
        f"success: 50 % {_minutes(plan.time_to(0.5))}, 90 % {_minutes(plan.time_to(0.9))}; "
        f"{100 * plan.success[-1]:.1f} % at the end",
        f"planned in {plan.seconds:.2f} s",
    ]
    return "\n".join([*lines, *plan.notes])
