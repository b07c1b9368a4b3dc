"""From a resolved :class:`~hmapsearch.config.scenario.Scenario` to a trial's
:class:`~hmapsearch.sim.TrialSetup`: the map, the last sighting, the density model, the
vehicles, the target, the clock and the planner.

This is the one module that knows both the scenario layer and the model's parts (planners,
terrain, density); the engine (:mod:`hmapsearch.sim`) knows no scenario.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from hmapsearch import target as tgt
from hmapsearch.common import guards
from hmapsearch.comms.engine import comms_setup
from hmapsearch.config.mapkinds import check_map_memory, map_kind
from hmapsearch.config.scenario import Scenario
from hmapsearch.density import gaussian_initial, plan_step
from hmapsearch.density.diffusion import density_model
from hmapsearch.density.model import DensityModel, registered_models
from hmapsearch.density.particle_model import ParticleCloud
from hmapsearch.errors import HmapsearchError
from hmapsearch.grid import Grid
from hmapsearch.hmap import HospitabilityMap
from hmapsearch.planners.base import Planner
from hmapsearch.searchmap import static_prior, target_map
from hmapsearch.sim.setup import (
    CLOCKS,
    ClockParams,
    DensityStep,
    PlannerFactory,
    PlannerParams,
    SensingParams,
    StartParams,
    TargetParams,
    TrialParams,
    TrialSetup,
    given_planner,
)
from hmapsearch.vehicle import VehicleStart, corner_starts


def build_map(scenario: Scenario) -> HospitabilityMap:
    """The scenario's hospitability map (refused first if one trial could not hold it)."""
    m = scenario.map
    v = scenario.vehicles
    check_map_memory(m, scenario.base_dir, v.count,  # before any allocation
                     scenario.comms.belief_cell_bytes(v.count, v.converging))
    return map_kind(m.kind).build(m, scenario.base_dir)


def build_terrain_map(scenario: Scenario):
    """The :class:`hmapsearch.terrain.build.TerrainMap` that places the scenario's map on the
    Earth (cached), or ``None`` for a map kind without one."""
    return map_kind(scenario.map.kind).georeference(scenario.map, scenario.base_dir)


def terrain_last_known(scenario: Scenario, grid: Grid) -> tuple[float, float] | None:
    """The last sighting given in the map section (lon/lat or the grid CRS on a terrain map),
    in world units; ``None`` when it is not given there."""
    return map_kind(scenario.map.kind).last_known(scenario.map, scenario.base_dir, grid)


def _last_known(sc: Scenario, h: HospitabilityMap) -> tuple[float, float]:
    grid = h.grid
    lk = terrain_last_known(sc, grid)
    if lk is not None:
        return lk
    d = sc.density
    if d.last_known is not None:
        lk = (float(d.last_known[0]), float(d.last_known[1]))
        if not grid.contains(*lk):
            raise HmapsearchError(
                f"density.last_known {list(lk)!r} lies off the map (x in [0, "
                f"{grid.extent[1]:g}), y in [0, {grid.extent[3]:g}))"
            )
        return lk
    if h.roads is not None:
        return h.roads.junction
    return (grid.extent[1] / 2, grid.extent[3] / 2)


def _vehicles(sc: Scenario, grid: Grid, lk_cell: tuple[int, int]):
    """The vehicles' starts and the converging mask (the ones nearest the last sighting,
    ties to the lower index)."""
    v = sc.vehicles
    if v.starts is None:
        starts = tuple(corner_starts(grid, v.count))
    else:
        starts = tuple(VehicleStart(row=s[0], col=s[1], heading=s[2]) for s in v.starts)
    for i, s in enumerate(starts):
        s.check(grid, f"vehicles.starts[{i}]")
    dist = [max(abs(s.row - lk_cell[0]), abs(s.col - lk_cell[1])) for s in starts]
    order = sorted(range(len(starts)), key=lambda i: (dist[i], i))
    conv = np.zeros(len(starts), dtype=np.bool_)
    conv[order[: v.converging]] = True
    return starts, conv


def _target_start(sc: Scenario, h: HospitabilityMap, lk: tuple[float, float]):
    """``(half, roads, angles, jrad)`` of the true target's start area and motion."""
    grid = h.grid
    if h.roads is not None:
        half = max(h.roads.width, 1.0) / 2
        return half, True, h.roads.angles, half + 0.5
    half = sc.target.start_radius
    x, y = grid.centres()
    near = np.hypot(x / grid.dx - lk[0] / grid.dx, y / grid.dy - lk[1] / grid.dy) <= half + 0.5
    if not (h.values[near] > 0).any():
        raise HmapsearchError(
            f"target.start_radius = {half:g}: no hospitable cell lies within it of the last "
            f"sighting {[round(v, 2) for v in lk]}; the target could not start there"
        )
    return half, False, None, 0.0


def reach_step(starts, conv, lk_cell: tuple[int, int], footprint: int, arad: int) -> int:
    """The first step at which a converging vehicle could cover the last-known cell within the
    arrival radius: one cell a step, diagonals counted as one (the ``reach`` clock's start)."""
    d = [max(abs(s.row - lk_cell[0]), abs(s.col - lk_cell[1])) for s, c in
         zip(starts, conv, strict=True) if c]
    return max(min(d) - footprint // 2 - arad, 0) if d else 0


def _cap(sc: Scenario, grid: Grid, starts, conv, lk_cell) -> int:
    """The last step any trial may run to: the horizon on the clock, plus, for ``arrival``,
    time to arrive (vehicles that never arrive stop there)."""
    if sc.run.clock == "launch":
        return sc.run.max_steps
    if sc.run.clock == "reach":
        return reach_step(starts, conv, lk_cell, sc.vehicles.footprint,
                          sc.run.arrival_radius) + sc.run.max_steps
    return sc.run.max_steps + grid.nx + grid.ny


def _density_model(sc: Scenario, dirs: np.ndarray, junction: tuple[float, float], jrad: float,
                   roads: bool) -> DensityModel:
    """The scenario's density model: the diffusion of ``density.hmap_mode``, or a particle
    cloud whose road drivers see the road network as the true target does."""
    return _model_of(sc.density, dirs, junction, jrad, roads, sc.base_dir)


def _model_of(d, dirs, junction, jrad, roads, base_dir: str = ".") -> DensityModel:
    if d.model == "mixture":
        from hmapsearch.density.mixture import Mixture

        parts = d.component_configs()
        return Mixture([_model_of(c, dirs, junction, jrad, roads, base_dir) for _, c in parts],
                       [w for w, _ in parts], smooth=d.smooth,
                       bandwidth=d.bandwidth)
    if d.model == "particles":
        return ParticleCloud(d.particle_model(), dirs=dirs, junction=junction, jrad=jrad,
                             roads=roads)
    if d.model == "diffusion":
        return density_model(d.hmap_mode)
    return own_model_class(d, base_dir)()  # one of your own


def own_model_class(d, base_dir: str) -> type[DensityModel]:
    """The class of a density model of your own, by ``density.model``: its ``density.module``
    imported first (with your consent), the name then checked against the registered models."""
    from hmapsearch.common.validate import choice
    from hmapsearch.config.sections import DENSITY_MODELS
    from hmapsearch.planners.registry import import_planners

    if d.module is not None:
        import_planners(d.module, base_dir, key="density.module")
    models = registered_models()
    return models[choice(d.model, "density.model", (*DENSITY_MODELS, *models))]


def _planner_factory(sc: Scenario, planner: Planner | None) -> PlannerFactory:
    """``planner`` itself for every trial set, or the scenario's planner configuration built
    afresh for each (its class found now, a module imported as
    :meth:`~hmapsearch.config.sections.PlannerConfig.make` does; no planner built)."""
    if planner is not None:
        return given_planner(planner)
    cls = sc.planner.planner_class(sc.base_dir)
    return PlannerFactory(partial(sc.planner.make, sc.base_dir), cls, cls.name)


def build_setup(scenario: Scenario, planner: Planner | None = None, *,
                max_substeps: int | None = None) -> TrialSetup:
    """Derive a :class:`TrialSetup` from a scenario with its variant resolved (``max_substeps``
    as for :func:`hmapsearch.density.plan_step`); ``planner``: the planner every trial set
    runs (default: one built from the scenario's for each). Builds no planner.

    Raises:
        HmapsearchError: a value that only the assembled model can check (a start off the map,
            a last sighting off the map or far from any hospitable cell, an unknown planner).
    """
    sc = scenario
    h = build_map(sc)
    grid = h.grid
    d = sc.density
    step = plan_step(d.dt, d.sigma, grid.spacing, strict=d.strict, warn=False,
                     max_substeps=max_substeps)
    lk = _last_known(sc, h)
    lk_cell = grid.cell_of(*lk)
    if h.roads is not None and d.last_known is not None:
        guards.check_last_known(h.values, lk_cell, lk, "density.last_known")
    starts, conv = _vehicles(sc, grid, lk_cell)
    half, roads, angles, jrad = _target_start(sc, h, lk)
    factory = _planner_factory(sc, planner)
    v, t, r = sc.vehicles, sc.target, sc.run
    dirs = tgt.direction_table(tgt.directions(angles))
    junction = (lk[0] / grid.dx, lk[1] / grid.dy)
    model = _density_model(sc, dirs, junction, jrad, roads)
    pos = np.array([(s.row, s.col) for s in starts], dtype=np.int64).reshape(-1, 2)
    head = np.array([s.heading for s in starts], dtype=np.int64)
    params = TrialParams(
        density=None,  # the model's own, built by the setup
        sensing=SensingParams(v.footprint, v.pd, v.pfa, v.drive_detects_mobile, conv),
        target=TargetParams(h.values, dirs, *junction, half, jrad, roads, t.speed, True,
                            tgt.motion_code(t.motion)),
        clock=ClockParams(*lk_cell, r.arrival_radius, CLOCKS.index(r.clock),
                          reach_step(starts, conv, lk_cell, v.footprint, r.arrival_radius),
                          r.stop_on_detection, r.max_steps, _cap(sc, grid, starts, conv, lk_cell)),
        planner=PlannerParams(None, v.drive_lookahead, 0.0, np.flatnonzero(conv),
                              np.flatnonzero(~conv), 0),  # the converging part: params_for
        start=StartParams(pos, head, static_prior(grid, list(t.prior)),
                          target_map(grid, list(t.static)), None,
                          gaussian_initial(grid, lk, d.sigma0 * grid.dx, h)),
    )
    return TrialSetup(
        scenario=sc, hmap_obj=h, model=model, planner_factory=factory,
        step=DensityStep(step.nsub, step.cx, step.cy, d.boundary == "absorb", d.eps_rel * h.c),
        params=params, last_known=lk, road_angles=angles, snapshots=r.snapshots,
        comms=comms_setup(sc.comms, factory.cls, model) if sc.comms.enabled else None,
    )
