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

**The search leg [choice].** Every UAV takes off, flies to its first cell, searches and flies
home (:mod:`hmapsearch.field.budget`); step 0 is when every UAV can be at its first cell
(``Timing.takeoff_s`` after the launch). The planners plan one search leg of ``steps`` for the
whole team; each UAV's own part of it (its flown time, at its own speed, to its own
endurance) is cut until take-off + search + its way home + the reserve fits its endurance in
any altitude layer (cut by twice its overshoot, lengthened by half its slack, until within 3 steps):
the routes planned are the routes flown, and the success curve is theirs. The leg's steps are
those of the UAV that may search longest; the others stop where their own cut ends.

**The probability of success.** With :math:`p_k` the density at step ``k`` (conditioned on all
earlier looks) and :math:`L_k` the cells looked at, the chance of a detection at step ``k``,
not before, is :math:`q_k = P_d \sum_{L_k} p_k`, and the plan succeeds by step ``K`` with
probability :math:`1 - \prod_{k \le K} (1 - q_k)`. The planner plans on the diffusion; the
success reported for a plan from a sighting is that of the whole target, from walkers of the
mission's own motion model, the mass beyond the map kept as a rest-of-world share
(:mod:`hmapsearch.field.reach`); a re-plan's, from those walkers that the flown tracks did
not find.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hmapsearch.common.guards import check_work, format_duration
from hmapsearch.config.assemble import build_setup
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.budget import (
    Sortie,
    budget_lines,
    cell_xy,
    flown_of,
    geometry,
    overshoots,
    search_start,
    separated_sorties,
)
from hmapsearch.field.flight import Flight
from hmapsearch.field.geomap import FieldMap, field_map
from hmapsearch.field.looks import sighting_density, spread, success_curve
from hmapsearch.field.mission import Mission, iso
from hmapsearch.field.segments import check_split
from hmapsearch.field.sortie import Sortie as FlownSortie
from hmapsearch.field.sortie import fly, look_paths, team_notes
from hmapsearch.field.timing import Timing, since_sighting, snapshot_steps, timing
from hmapsearch.sim import TrialSetup
from hmapsearch.vehicle import heading_towards

if TYPE_CHECKING:
    from hmapsearch.field.reach import LaunchWalkers

#: The most density the recording of one plan may hold (bytes).
MAX_RECORD_BYTES = 2 * 1024**3
#: Plans made at most to fit the search leg to the endurance.
CUT_ROUNDS = 10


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
        densities: The density at chosen steps (0: at launch), given no find before: the
            forecast's walkers on the map, binned (the planner's diffusion without a
            forecast).
        p_launch: The density at launch.
        seconds: Planning time.
        rest_launch: The rest-of-world share at launch of a density from distance rings
            (:mod:`hmapsearch.field.rings`).
        notes: Remarks to show the user.
        flown: Flown tracks of the earlier sortie (grid CRS ``(n, 2)`` arrays), for re-plans.
        rest: Rest-of-world share at each step given no detection (``None``: the success is
            conditional on the map).
        walkers: Walkers of the whole-target forecast (0: none).
        q_map: The diffusion's ``q`` (on the map, renormalised): the planner's own figure.
        walk_paths, walk_timing, lead: The walkers' looks (a re-plan's: the ``lead`` flown
            steps first; each step the cells its arrivals look at) and their clock
            (:func:`hmapsearch.field.reach.history_paths`).
        launch_walkers: The forecast's walkers at launch, for the segments' numbers
            (:class:`hmapsearch.field.reach.LaunchWalkers`; ``None`` without a forecast).
        planner_densities: The planner's diffusion at the steps of ``densities``, before
            each step's looks (what a re-plan's replay of the flown tracks continues).
        sorties: Each UAV's sortie from take-off to landing: layer, budget, 3-D track.
        flights: Each UAV's route as flown (:class:`hmapsearch.field.flight.Flight`): its
            cells, headings, flown times (from the search leg's start) and plan steps.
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
    rest_launch: float = 0.0
    notes: tuple[str, ...] = ()
    flown: tuple[np.ndarray, ...] = ()
    rest: np.ndarray | None = None
    walkers: int = 0
    q_map: np.ndarray | None = None
    walk_paths: np.ndarray | None = None
    walk_timing: Timing | None = None
    lead: int = 0
    launch_walkers: LaunchWalkers | None = None
    planner_densities: dict[int, np.ndarray] | None = None
    sorties: tuple[Sortie, ...] = ()
    flights: tuple[Flight, ...] = ()

    def shown_density(self) -> np.ndarray:
        """The density the map and the plan page draw at launch, with its regions: the
        forecast's walkers (:attr:`launch_walkers`), else the planner's ``p_launch``."""
        if self.launch_walkers is None:
            return self.p_launch
        return self.launch_walkers.density(self.p_launch.shape)

    def time_to(self, level: float) -> float | None:
        """Seconds after launch at which the success reaches ``level`` (``None``: never)."""
        hit = np.flatnonzero(self.success >= level)
        t = self.timing
        return float(t.takeoff_s + hit[0] * t.step_s) if hit.size else None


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
    from hmapsearch.config.scenario import (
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
    return setup.replace(p0=np.ascontiguousarray(p0), target_present=False)


def plan_mission(mission: Mission, *, fmap: FieldMap | None = None,
                 p_launch: np.ndarray | None = None, notes: tuple[str, ...] = (),
                 flown: tuple[np.ndarray, ...] = (), history=None) -> Plan:
    """Plan a sortie.

    Args:
        mission: The mission.
        fmap: Its map, when already built (:func:`field_map`).
        p_launch: The density at launch; default the sighting's, propagated over the time
            since (a re-plan gives the density updated by the flown tracks).
        notes: Remarks carried into the plan.
        flown: Tracks flown before (for the figure of a re-plan).
        history: A re-plan's flown tracks with their times (``(times, xy)`` pairs): the
            whole target's figures are those of walkers from the sighting that these tracks
            did not find.

    Raises:
        HmapsearchError: a launch point or the sighting outside the map, and the errors of
            :func:`field_map` and :func:`timing`.
    """
    t0 = time.perf_counter()
    _, launch = mission.times()
    mission = mission.with_launch(launch)  # pin "now"
    fm = fmap if fmap is not None else field_map(mission)
    timing(mission, fm)  # the checks first: endurance, launch points, segments, sighting
    _starts(mission, fm)
    check_split(mission, fm)
    if p_launch is None and mission.target.distance_rings_km is not None:
        from hmapsearch.field.rings import ring_plan

        sighting_density(mission, fm)  # its checks: the sighting on the map, near H > 0
        return ring_plan(mission, fm, notes, flown, plan_mission)
    seen = sighting_density(mission, fm) if p_launch is None else None
    g = geometry(mission, fm)
    r = _fit(mission, fm, g, seen, p_launch)
    t, paths, fl, p0 = r.t, r.sortie.paths, r.sortie, r.p0
    xys, secs = r.xys, r.secs
    sorties = separated_sorties(g, xys, secs, t.takeoff_s, mission.uavs.min_separation_m,
                                lambda x, y: _place(fm, x, y), r.flown)
    # the whole target: from the sighting, a re-plan's flown tracks, or the rings
    whole = (p_launch is None or history is not None
             or mission.target.distance_rings_km is not None)
    from hmapsearch.field.reach import reach_note

    note = reach_note(mission, fm, t, whole)
    looks = look_paths(fl.flights, [a.cells(fm.cell) for a in mission.uavs.fleet()], t.steps)
    q, rest, walkers, walk, at_launch = fl.q, None, 0, (looks, t, 0), None
    densities = dict(fl.kept)
    if whole:  # the whole target's forecast
        from hmapsearch.field.reach import whole_target

        fc, w, flown_note = whole_target(mission, fm, t, looks, history, snaps=sorted(fl.kept))
        q, rest, walkers, at_launch = fc.q, fc.rest, fc.walkers, fc.launch
        densities = {k: fc.densities[k] for k in fl.kept}
        notes = (*notes, *flown_note)
        walk = w if w[0] is not None else walk
    return Plan(mission=mission, fmap=fm, timing=t, paths=paths, q=q,
                success=success_curve(q), densities=densities,
                p_launch=p0, seconds=time.perf_counter() - t0,
                notes=tuple(notes) + team_notes(mission, fm) + ((note,) if note else ()),
                flown=flown, sorties=tuple(sorties), rest=rest, walkers=walkers, q_map=fl.q,
                walk_paths=walk[0], walk_timing=walk[1], lead=walk[2],
                launch_walkers=at_launch, planner_densities=dict(fl.kept),
                flights=fl.flights)


def _place(fm: FieldMap, x: float, y: float) -> str:
    lon, lat = fm.tm.cell_to_lonlat(np.array([x / fm.cell]), np.array([y / fm.cell]))
    return f"[{float(lon[0]):.5f}, {float(lat[0]):.5f}]"


@dataclass(frozen=True)
class _Round:
    """One plan of the search leg's fitting: its timing and flown sortie, each UAV's search
    cells' centres and flown times, each UAV's overshoot of its endurance and its search leg
    as flown (a fixed-wing's curves)."""

    t: Timing
    sortie: FlownSortie
    p0: np.ndarray
    xys: list
    secs: list
    over: np.ndarray
    flown: list


def _round(mission: Mission, fm: FieldMap, g, limits: np.ndarray, seen: np.ndarray | None,
           p_launch: np.ndarray | None) -> _Round:
    t = timing(mission, fm, 1.0, float(limits.max()))
    if seen is not None:
        p0 = spread(seen, fm, mission, t.tau(0.0, t.elapsed_steps), t.elapsed_steps,
                    since_sighting(t))
    else:  # a re-plan: the density at the launch, spread over the take-off
        k0 = t.takeoff_s / t.step_s
        p0 = spread(p_launch, fm, mission, t.tau(t.elapsed_steps - k0, t.elapsed_steps), k0,
                    "the take-off")
    fl = _sortie(mission, fm, t, p0, limits)
    xys = [cell_xy(f.cells, fm.cell) for f in fl.flights]
    secs = [np.asarray(f.seconds, dtype=np.float64) for f in fl.flights]
    flown = [flown_of(f) for f in fl.flights]
    return _Round(t, fl, p0, xys, secs, overshoots(g, xys, secs, t.takeoff_s, flown), flown)


def _fit(mission: Mission, fm: FieldMap, g, seen, p_launch) -> _Round:
    """The longest search legs (of the plans tried) that fit each UAV's endurance with the
    take-off, its way home and the reserve (see the module docstring): each UAV's cut by twice its
    overshoot, lengthened by half its slack, until every one is within 3 steps."""
    t0 = search_start(g)
    limits = np.array([e - r - t0 for e, r in zip(g.endurances, g.reserves, strict=True)])
    step = fm.cell / max(g.speeds)
    best = r = None
    for _ in range(CUT_ROUNDS):
        if limits.max() < step:  # less than one step
            break
        r = _round(mission, fm, g, limits, seen, p_launch)
        fits = bool((r.over <= 1e-6).all())
        flown = sum(float(x[-1]) for x in r.secs)
        if fits and (best is None or flown >= sum(float(x[-1]) for x in best.secs)):
            best = r
        if fits and (-r.over < 3.0 * step).all():
            break
        # cut each UAV over by twice its overshoot (at most by half: a shorter leg can end
        # farther from home); only when all fit, lengthen each by half its slack
        limits = (limits - r.over / 2.0 if fits else
                  np.where(r.over > 1e-6, np.maximum(limits - 2.0 * r.over - step, limits / 2.0),
                           limits))
    if best is None:
        over = "" if r is None else f" ({float(r.over.max()):.0f} s over after {CUT_ROUNDS} plans)"
        raise HmapsearchError(
            f"uavs.endurance_min = {mission.uavs.endurance_min:g}: no search leg was found "
            f"that fits the take-off, the way home and the reserve{over}; give a longer "
            "endurance or a smaller reserve")
    return best


def _sortie(mission: Mission, fm: FieldMap, t: Timing, p0: np.ndarray,
            limits: np.ndarray | None = None) -> FlownSortie:
    """Run the plan's trial on the flown clock (:mod:`hmapsearch.field.sortie`), each UAV's
    flight to its own limit of seconds (``limits``; default: its endurance)."""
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
               snapshot_steps(mission, t), limits)


def _minutes(s: float | None) -> str:
    return "not reached" if s is None else f"{s / 60:.1f} min after launch"


def _rest_line(plan: Plan) -> str:
    if plan.rest is None:
        return ("whole target: not forecast (a re-plan: the success is conditional on the "
                "target being on the map)")
    return (f"whole target: success from {plan.walkers} walkers of the mission's motion model; "
            f"rest of world (off the map) {100 * plan.rest[0]:.1f} % at launch, "
            f"{100 * plan.rest[-1]:.1f} % at the end of the sortie given no find")


def summary(plan: Plan) -> str:
    """What the plan derived and what it is worth, a few lines."""
    from hmapsearch.field.sortie import flight_lines

    m, t, fm = plan.mission, plan.timing, plan.fmap
    u = m.uavs
    fleet = u.fleet()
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
        f"the search leg: {t.steps} steps",
        f"target: {lo:g}-{hi:g} km/h = {t.v_cells[0]:.3g}-{t.v_cells[1]:.3g} cells/step, "
        f"{m.target.motion}; seen {elapsed / 60:.1f} min before launch "
        f"({t.elapsed_steps:.0f} steps)",
        f"density: sigma = {t.sigma:.3g} cells/sqrt(step) over the sortie (straight-line "
        f"spread at the rms speed {m.target.rms_ms * 3.6:.2f} km/h); sighting sigma "
        f"{m.sighting.sigma_m:g} m",
        f"success: 50 % {_minutes(plan.time_to(0.5))}, 90 % {_minutes(plan.time_to(0.9))}; "
        f"{100 * plan.success[-1]:.1f} % at the end",
        _rest_line(plan),
        f"planned in {plan.seconds:.2f} s",
        *budget_lines(plan.sorties, u.min_separation_m),
    ]
    return "\n".join([*lines, *plan.notes])
