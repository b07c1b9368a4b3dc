"""``hmapsearch run``: one trial of a scenario, its figures and its JSON record."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hmapsearch.common.outputs import atomic_folder, write_text
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.mapkinds import map_kind
from hmapsearch.config.scenario import Scenario, load_scenario
from hmapsearch.sim import DensityTracker, TrialResult, TrialSetup, run_trial, trial_seed

GIF_FRAMES = 120


def prepare(path: str | Path | Scenario, *, variant: str | None = None,
            planner: str | None = None, converging: int | None = None,
            seed: int | None = None) -> Scenario:
    """Load a scenario, pick its variant and apply the command-line overrides."""
    sc = path if isinstance(path, Scenario) else load_scenario(path)
    sc = sc.resolve(variant)
    sets: dict[str, object] = {}
    if planner is not None:
        sets["planner.name"] = planner
    if converging is not None:
        sets["vehicles.converging"] = converging
    if seed is not None:
        sets["run.seed"] = seed
    return sc.override(sets) if sets else sc


def overrides_name(planner: str | None = None, converging: int | None = None,
                   seed: int | None = None, trial: int = 0) -> str:
    """The part of ``run``'s default folder that names what the command line changed
    (``planner-beam_converging-2_seed-5_trial-3``; empty when nothing is), so that a run with
    another planner, count, seed or trial does not write over the variant's own run."""
    return "_".join(f"{key}-{value}" for key, value in (
        ("planner", planner), ("converging", converging), ("seed", seed),
        ("trial", trial or None)) if value is not None)


def run_one(sc: Scenario, out: Path, *, gif: bool = True, index: int = 0
            ) -> tuple[TrialSetup, TrialResult, list[Path]]:
    """Run trial ``index`` of a resolved scenario with recording; write figures and JSON
    into ``out``, as a whole: a run that fails or is stopped while writing leaves ``out`` as
    it was."""
    setup = build_setup(sc)
    frames = DensityTracker(range(0, setup.cap + 1, max(1, setup.cap // GIF_FRAMES))
                            if gif else ())
    result = run_trial(setup, trial_seed(sc.run.seed, index), record=True, trackers=[frames])
    with atomic_folder(out, stale=RUN_FILES) as tmp:  # all files of this run, or none
        written = _write_run(sc, setup, result, tmp, gif=gif, index=index, frames=frames)
    return setup, result, [out / Path(p).name for p in written]


#: The files a run writes into its folder (:func:`run_one`): a run that succeeds replaces an
#: earlier run's set there, so that no file of another run is left among them.
RUN_FILES = ("record.json", "fig1_hmap.png", "fig2_maps.png", "fig3_density.png",
             "fig4_paths.png", "search.gif", "hmap.tif", "density.tif", "density.nc",
             "paths.geojson")


def _write_run(sc: Scenario, setup: TrialSetup, result: TrialResult, out: Path, *, gif: bool,
               index: int, frames: DensityTracker) -> list[Path]:
    from hmapsearch.viz import plot

    written = [write_record(sc, setup, result, out / "record.json", index)]
    h = setup.hmap_obj
    written.append(plot.fig1_hmaps([h], out / "fig1_hmap.png", titles=(f"{sc.map.kind}, width "
                                                                      f"{sc.map.width:g}",)))
    written.append(plot.fig2_maps(setup.prior, setup.static_mt, out / "fig2_maps.png"))
    snaps = [(s, result.snapshots[s]) for s in sc.run.snapshots if s in result.snapshots]
    if snaps:
        veh = [result.paths[s] for s, _ in snaps]
        written.append(plot.fig3_density([d for _, d in snaps], [s for s, _ in snaps], h,
                                         out / "fig3_density.png", vehicles=veh,
                                         modes=setup.modes,
                                         looked=[looked_cells(setup, result.paths, s)
                                                 for s, _ in snaps]))
    found_at = result.k_detect if result.found else None
    written.append(plot.fig4_paths(h, result.paths, setup.modes, out / "fig4_paths.png",
                                   last_known=setup.last_known, target_path=result.target_path,
                                   found_at=found_at, static=sc.target.static))
    if map_kind(sc.map.kind).georeference(sc.map, sc.base_dir) is not None:
        written += write_geo_outputs(sc, setup, result, out)
    if gif:
        ks = sorted(frames.snapshots)
        detection = (None if found_at is None
                     else (found_at, tuple(float(c) for c in result.target_path[found_at])))
        written.append(plot.animate_search(h, [frames.snapshots[k] for k in ks],
                                           result.paths[ks], result.target_path[ks],
                                           out / "search.gif", steps=ks, modes=setup.modes,
                                           detection=detection))
    return written


def looked_cells(setup: TrialSetup, paths: np.ndarray, step: int) -> np.ndarray:
    """The cells looked at before ``step`` by the vehicles whose looks lower the density
    (eq. 13: the converging ones, and the drive-search ones when they detect the mobile
    target), as a boolean map: what the density at ``step`` has been lowered by."""
    ny, nx = setup.hmap.shape
    mask = np.zeros((ny, nx), dtype=bool)
    lower = setup.converging | setup.drive_detects
    half = setup.footprint // 2
    for row, col in paths[:step, lower].reshape(-1, 2):
        mask[max(row - half, 0):row + half + 1, max(col - half, 0):col + half + 1] = True
    return mask


def write_geo_outputs(sc: Scenario, setup: TrialSetup, result: TrialResult, out: Path
                      ) -> list[Path]:
    """GeoTIFF (map, density snapshots), NetCDF (density over time), GeoJSON (tracks)."""
    from hmapsearch.config.assemble import build_terrain_map
    from hmapsearch.terrain.io import write_geojson, write_geotiff, write_netcdf

    tm = build_terrain_map(sc)
    if tm is None:
        return []
    snaps = {s: result.snapshots[s] for s in sc.run.snapshots if s in result.snapshots}
    files = [write_geotiff(out / "hmap.tif", tm.hmap.values, tm, ["hospitability"])]
    if snaps:
        files.append(write_geotiff(out / "density.tif", [snaps[s] for s in sorted(snaps)], tm,
                                   [f"step {s}" for s in sorted(snaps)]))
        files.append(write_netcdf(out / "density.nc", snaps, tm, start_time=sc.map.start_time,
                                  step_seconds=sc.map.step_seconds))
    files.append(write_geojson(out / "paths.geojson", tm, result.paths, setup.modes,
                               result.target_path, result.k_detect,
                               start_time=sc.map.start_time, step_seconds=sc.map.step_seconds))
    return files


def write_record(sc: Scenario, setup: TrialSetup, result: TrialResult, path: Path,
                 index: int = 0) -> Path:
    """The JSON record of a trial: parameters, result, paths. No times or dates: two runs with
    one seed write identical files."""
    data = {
        "scenario": sc.name,
        "digest": sc.digest(),
        "variant": sc.variant_name,
        "planner": sc.planner.name,
        "converging": int(np.count_nonzero(setup.converging)),
        "seed": sc.run.seed,
        "trial": index,
        "clock": sc.run.clock,
        "density_substeps": setup.nsub,
        "result": result.record(),
        "modes": setup.modes,
        "paths": result.paths.tolist() if result.paths is not None else None,
        "target_path": (np.round(result.target_path, 9).tolist()
                        if result.target_path is not None else None),
        "parameters": sc.to_dict(),
    }
    if result.weights is not None:  # a mixture: its component weights at every step
        data["component_weights"] = {
            "components": list(setup.model.labels()),
            "weights": np.round(result.weights, 9).tolist()}
    return write_text(path, json.dumps(data, sort_keys=True, indent=1) + "\n")


def summary(sc: Scenario, setup: TrialSetup, result: TrialResult, index: int = 0) -> str:
    """A one-paragraph summary of trial ``index``."""
    g = setup.grid
    conv = int(np.count_nonzero(setup.converging))
    head = (f"{sc.name}{f' [{sc.variant_name}]' if sc.variant_name else ''}: "
            f"{g.nx}x{g.ny} {sc.map.kind} map (roads {sc.map.width:g} wide), "
            f"{setup.n_vehicles} vehicles, {conv} converging with planner {sc.planner.name!r}, "
            f"target at {sc.target.speed:g} cells/step, seed {sc.run.seed}, trial {index}.")
    arr = (f"A converging vehicle reached the last-known position at step {result.k_arrival}."
           if result.k_arrival is not None else "No converging vehicle reached the last-known "
           "position.")
    if result.found:
        res = (f"The target was found at step {result.k_detect}: T = {result.T} on the "
               f"{sc.run.clock} clock.")
    else:
        res = f"The target was not found within the horizon ({result.steps} steps simulated)."
    extra = []
    if result.static_found:
        extra.append(f"{result.static_found} static target(s) found")
    if result.false_alarms:
        extra.append(f"{result.false_alarms} false alarm(s)")
    tail = (" " + "; ".join(extra) + ".") if extra else ""
    return f"{head} {arr} {res}{tail}"
