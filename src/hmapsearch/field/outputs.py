"""Everything a plan writes: for the ground station, the GIS and the next re-plan.

``tracks.geojson`` (WGS 84, a time per vertex), ``tracks.kml``, ``uav<i>.plan``
(QGroundControl), ``success.csv`` and ``success.png``, ``density.tif`` (bands) and
``density.nc`` (the density at launch and later), ``map.png``, and for ``plan --from``:
``plan.json`` (the mission and what was derived) and ``state.npz`` (the density at launch and
the map).

The plan is written as a whole: every file into a temporary folder beside ``out``, then moved
in (:func:`hmapsearch.outputs.atomic_folder`), so a plan that cannot be written (a full disk,
a file-size limit, an interruption) leaves an earlier plan there as it was, and no half plan.
``plan.json`` names its files (the mission's layers, scenario, planner module, the plan it was
re-planned from) relative to the plan folder: a folder moved or copied with them re-plans.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import numpy as np

from hmapsearch.field.mission import iso
from hmapsearch.field.plan import Plan
from hmapsearch.outputs import atomic_folder, atomic_path, write_text

STATE = "state.npz"
META = "plan.json"


@dataclass(frozen=True, kw_only=True)
class Waypoints:
    """One UAV's route reduced to the vertices where it turns.

    Attributes:
        steps: The plan steps of the vertices.
        lonlat: ``(n, 2)`` longitudes and latitudes of the cell centres.
        times: ISO times of the vertices.
    """

    steps: np.ndarray
    lonlat: np.ndarray
    times: list[str]


def turn_steps(cells: np.ndarray) -> np.ndarray:
    """The steps of a ``(steps, 2)`` cell path at which it starts, turns or ends."""
    n = cells.shape[0]
    if n <= 2:
        return np.arange(n)
    d = np.diff(cells, axis=0)
    turn = np.flatnonzero((d[1:] != d[:-1]).any(axis=1)) + 1
    return np.unique(np.r_[0, turn, n - 1])


def waypoints(plan: Plan, v: int) -> Waypoints:
    """UAV ``v``'s waypoints (:func:`hmapsearch.field.flight.waypoints_xy`: a multirotor's
    turn points, a fixed-wing's flyable polygon of its curves), with their flown times."""
    from hmapsearch.field.flight import waypoints_xy
    from hmapsearch.field.sortie import arrival_step

    w = waypoints_xy(plan.flights[v])
    cell = plan.fmap.cell
    lon, lat = plan.fmap.tm.cell_to_lonlat(w[:, 0] / cell, w[:, 1] / cell)
    launch = plan.timing.launch
    steps = np.array([arrival_step(s, plan.timing.step_s) for s in w[:, 2]], dtype=np.int64)
    return Waypoints(steps=steps, lonlat=np.c_[lon, lat],
                     times=[iso(launch + timedelta(seconds=round(float(s), 3)))
                            for s in w[:, 2]])


def write_tracks_geojson(path: Path, plan: Plan, wps: list[Waypoints]) -> Path:
    """Planned routes (LineStrings with ``times`` per vertex: when the UAV, flying its route
    at its speed, gets there; ``steps``: the plan's step of that time), the sighting, the
    launches."""
    m = plan.mission
    feats = []
    for a, w in zip(m.uavs.fleet(), wps, strict=False):  # a writer of some UAVs only
        alt = a.altitude_m
        coords = [[round(float(lo), 8), round(float(la), 8), alt] for lo, la in w.lonlat]
        feats.append({"type": "Feature",
                      "properties": {"kind": "uav", "uav": a.index + 1, "times": w.times,
                                     "steps": w.steps.tolist(), "altitude_m": alt,
                                     "speed_ms": a.speed_ms, "vehicle": a.vehicle,
                                     "footprint_m": a.footprint_m,
                                     "turn_radius_m": round(a.turn_radius, 3)},
                      "geometry": {"type": "LineString", "coordinates": coords}})
    s = m.sighting
    feats.append({"type": "Feature",
                  "properties": {"kind": "sighting", "time": iso(plan.timing.sighting),
                                 "sigma_m": s.sigma_m},
                  "geometry": {"type": "Point", "coordinates": list(s.lonlat)}})
    for v, ll in enumerate(m.uavs.launches):
        feats.append({"type": "Feature", "properties": {"kind": "launch", "uav": v + 1},
                      "geometry": {"type": "Point", "coordinates": list(ll)}})
    return write_text(path, json.dumps({"type": "FeatureCollection", "features": feats}) + "\n")


def write_success_csv(path: Path, plan: Plan) -> Path:
    t = plan.timing
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "seconds", "time", "p_detect_step", "success"])
        for k, (q, s) in enumerate(zip(plan.q, plan.success, strict=True)):
            w.writerow([k, f"{k * t.step_s:.3f}", iso(t.at(k)), f"{q:.6g}", f"{s:.6f}"])
    return path


def relative(path: str | Path, folder: str | Path) -> str:
    """``path`` relative to ``folder`` (with ``/``), or absolute where it cannot be (another
    drive)."""
    target = Path(path).resolve()
    try:
        return Path(os.path.relpath(target, Path(folder).resolve())).as_posix()
    except ValueError:
        return str(target)


def _meta(plan: Plan, files: list[str], replanned_from: str | None, folder: Path) -> dict:
    t, fm = plan.timing, plan.fmap
    return {
        "mission": plan.mission.to_dict(relative_to=folder),
        "sighting_time": iso(t.sighting), "launch_time": iso(t.launch),
        "cell_m": t.cell_m, "step_s": t.step_s, "steps": t.steps, "pace": t.pace,
        "target_cells_per_step": list(t.v_cells), "sigma_cells_per_sqrt_step": t.sigma,
        "grid": {"shape": list(fm.shape), "extent": list(fm.tm.extent), "crs": fm.tm.crs},
        "success": {"t50_s": plan.time_to(0.5), "t90_s": plan.time_to(0.9),
                    "final": float(plan.success[-1])},
        "plan_seconds": round(plan.seconds, 3),
        "replanned_from": None if replanned_from is None else relative(replanned_from, folder),
        "notes": list(plan.notes), "files": files,
    }


def previous_files(out: Path) -> list[str]:
    """The files an earlier plan in ``out`` wrote (its ``plan.json``'s list; none when there
    is no readable one). Only plain names are ever used (see ``atomic_folder``)."""
    try:
        files = json.loads((out / META).read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [f for f in files if isinstance(f, str)] if isinstance(files, list) else []


def write_outputs(plan: Plan, out: Path, *, replanned_from: str | None = None) -> list[Path]:
    """Write every output of a plan into folder ``out``, as a whole (see the module
    docstring); returns the paths written. The files of an earlier plan there that this one
    does not write (``uav3.plan`` after a plan for two) are removed."""
    out = Path(out)
    with atomic_folder(out, stale=previous_files(out)) as tmp:
        names = _write_all(plan, tmp, out, replanned_from)
    return [out / n for n in names]


def _write_all(plan: Plan, tmp: Path, out: Path, replanned_from: str | None) -> list[str]:
    """Write the plan's files into ``tmp`` (to be moved to ``out``); their names in order."""
    from hmapsearch.export.kml import Route, write_kml
    from hmapsearch.export.qgc import plan_document, write_plan_file
    from hmapsearch.field.figures import map_figure, success_figure
    from hmapsearch.terrain.io import write_geotiff, write_netcdf

    m, t, fm = plan.mission, plan.timing, plan.fmap
    fleet = m.uavs.fleet()
    wps = [waypoints(plan, v) for v in range(len(fleet))]
    written = [write_tracks_geojson(tmp / "tracks.geojson", plan, wps)]
    routes = [Route(name=f"UAV {v + 1}", lonlat=[tuple(x) for x in w.lonlat], times=w.times,
                    altitude=a.altitude_m) for v, (a, w) in enumerate(zip(fleet, wps,
                                                                           strict=True))]
    written.append(write_kml(tmp / "tracks.kml", m.name, routes, m.sighting.lonlat,
                             iso(t.sighting), m.uavs.launches))
    for v, (w, a) in enumerate(zip(wps, fleet, strict=True)):
        ll = a.launch
        home = fm.elevation(ll)
        doc = plan_document([tuple(x) for x in w.lonlat], a.altitude_m,
                            (ll[0], ll[1], 0.0 if home is None else home),
                            speed=a.speed_ms, firmware=a.firmware, vehicle=a.vehicle,
                            acceptance=round(fm.cell / 2, 2))
        written.append(write_plan_file(tmp / f"uav{v + 1}.plan", doc))
    written.append(write_success_csv(tmp / "success.csv", plan))
    minutes = np.arange(t.steps) * t.step_s / 60.0
    written.append(success_figure([(f"{len(wps)} UAV(s)", minutes, plan.success)],
                                  tmp / "success.png"))
    ks = sorted(plan.densities)
    desc = [f"{iso(t.at(k))} (+{k * t.step_s / 60:.1f} min)" for k in ks]
    written.append(write_geotiff(tmp / "density.tif", [plan.densities[k] for k in ks], fm.tm,
                                 desc))
    written.append(write_netcdf(tmp / "density.nc", plan.densities, fm.tm,
                                start_time=iso(t.launch), step_seconds=t.step_s))
    written.append(map_figure(plan, tmp / "map.png"))
    with atomic_path(tmp / STATE) as st, st.open("wb") as fh:
        np.savez_compressed(fh, p_launch=plan.p_launch, hmap=fm.tm.hmap.values)
    written.append(tmp / STATE)
    meta = _meta(plan, sorted(p.name for p in written), replanned_from, out)
    written.append(write_text(tmp / META, json.dumps(meta, indent=1) + "\n"))
    return [p.name for p in written]
