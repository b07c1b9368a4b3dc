"""Everything a plan writes: for the ground station, the GIS and the next re-plan.

``tracks.geojson`` (WGS 84, a time per vertex), ``tracks.kml``, ``uav<i>.plan``
(QGroundControl), ``success.csv`` and ``success.png``, ``density.tif`` (bands) and
``density.nc`` (the density at launch and later), ``map.png``, and for ``plan --from``:
``plan.json`` (the mission and what was derived) and ``state.npz`` (the density at launch and
the map).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import numpy as np

from hmapsearch.field.mission import iso
from hmapsearch.field.plan import Plan, move_lengths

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


def flight_seconds(plan: Plan) -> np.ndarray:
    """``(steps, m)`` seconds after launch at which each UAV, flying its route at the
    mission's speed, reaches the cell of each step (a diagonal move is √2 footprints)."""
    lengths = move_lengths(plan.paths) * plan.fmap.cell / plan.mission.uavs.speed_ms
    return np.vstack([np.zeros((1, plan.paths.shape[1])), np.cumsum(lengths, axis=0)])


def waypoints(plan: Plan, v: int, seconds: np.ndarray | None = None) -> Waypoints:
    """UAV ``v``'s turn points, with their times at the mission's speed."""
    cells = plan.paths[:, v]
    ks = turn_steps(cells)
    lon, lat = plan.fmap.tm.cell_to_lonlat(cells[ks, 1] + 0.5, cells[ks, 0] + 0.5)
    secs = flight_seconds(plan)[:, v] if seconds is None else seconds[:, v]
    launch = plan.timing.launch
    return Waypoints(steps=ks, lonlat=np.c_[lon, lat],
                     times=[iso(launch + timedelta(seconds=round(float(secs[k]), 3)))
                            for k in ks])


def write_tracks_geojson(path: Path, plan: Plan, wps: list[Waypoints]) -> Path:
    """Planned routes (LineStrings with ``times`` per vertex: when the UAV, at the mission's
    speed, gets there), the sighting, the launches."""
    m = plan.mission
    alt = m.uavs.altitude_m
    feats = []
    for v, w in enumerate(wps):
        coords = [[round(float(lo), 8), round(float(la), 8), alt] for lo, la in w.lonlat]
        feats.append({"type": "Feature",
                      "properties": {"kind": "uav", "uav": v + 1, "times": w.times,
                                     "steps": w.steps.tolist(), "altitude_m": alt,
                                     "speed_ms": m.uavs.speed_ms},
                      "geometry": {"type": "LineString", "coordinates": coords}})
    s = m.sighting
    feats.append({"type": "Feature",
                  "properties": {"kind": "sighting", "time": iso(plan.timing.sighting),
                                 "sigma_m": s.sigma_m},
                  "geometry": {"type": "Point", "coordinates": list(s.lonlat)}})
    for v, ll in enumerate(m.uavs.launch):
        feats.append({"type": "Feature", "properties": {"kind": "launch", "uav": v + 1},
                      "geometry": {"type": "Point", "coordinates": list(ll)}})
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}) + "\n",
                    encoding="utf-8")
    return path


def write_success_csv(path: Path, plan: Plan) -> Path:
    t = plan.timing
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "seconds", "time", "p_detect_step", "success", "rest_of_world"])
        rest = plan.rest if plan.rest is not None else [None] * len(plan.q)
        for k, (q, s, r) in enumerate(zip(plan.q, plan.success, rest, strict=True)):
            w.writerow([k, f"{k * t.step_s:.3f}", iso(t.at(k)), f"{q:.6g}", f"{s:.6f}",
                        "" if r is None else f"{r:.6f}"])
    return path


def _meta(plan: Plan, files: list[str], replanned_from: str | None) -> dict:
    t, fm = plan.timing, plan.fmap
    return {
        "mission": plan.mission.to_dict(),
        "sighting_time": iso(t.sighting), "launch_time": iso(t.launch),
        "cell_m": t.cell_m, "step_s": t.step_s, "steps": t.steps, "pace": t.pace,
        "target_cells_per_step": list(t.v_cells), "sigma_cells_per_sqrt_step": t.sigma,
        "grid": {"shape": list(fm.shape), "extent": list(fm.tm.extent), "crs": fm.tm.crs},
        "success": {"t50_s": plan.time_to(0.5), "t90_s": plan.time_to(0.9),
                    "final": float(plan.success[-1]),
                    "whole_target": plan.rest is not None, "walkers": plan.walkers},
        "rest_of_world": None if plan.rest is None else {
            "launch": float(plan.rest[0]), "end": float(plan.rest[-1])},
        "plan_seconds": round(plan.seconds, 3), "replanned_from": replanned_from,
        "notes": list(plan.notes), "files": files,
    }


def write_outputs(plan: Plan, out: Path, *, replanned_from: str | None = None) -> list[Path]:
    """Write every output of a plan into folder ``out``; returns the paths written."""
    from hmapsearch.export.kml import Route, write_kml
    from hmapsearch.export.qgc import plan_document, write_plan_file
    from hmapsearch.field.figures import map_figure, success_figure
    from hmapsearch.terrain.io import write_geotiff, write_netcdf

    out.mkdir(parents=True, exist_ok=True)
    m, t, fm = plan.mission, plan.timing, plan.fmap
    secs = flight_seconds(plan)
    wps = [waypoints(plan, v, secs) for v in range(plan.paths.shape[1])]
    written = [write_tracks_geojson(out / "tracks.geojson", plan, wps)]
    routes = [Route(name=f"UAV {v + 1}", lonlat=[tuple(x) for x in w.lonlat], times=w.times,
                    altitude=m.uavs.altitude_m) for v, w in enumerate(wps)]
    written.append(write_kml(out / "tracks.kml", m.name, routes, m.sighting.lonlat,
                             iso(t.sighting), m.uavs.launch))
    for v, (w, ll) in enumerate(zip(wps, m.uavs.launch, strict=True)):
        home = fm.elevation(ll)
        doc = plan_document([tuple(x) for x in w.lonlat], m.uavs.altitude_m,
                            (ll[0], ll[1], 0.0 if home is None else home),
                            speed=m.uavs.speed_ms, firmware=m.uavs.firmware,
                            vehicle=m.uavs.vehicle, acceptance=round(fm.cell / 2, 2))
        written.append(write_plan_file(out / f"uav{v + 1}.plan", doc))
    written.append(write_success_csv(out / "success.csv", plan))
    minutes = np.arange(t.steps) * t.step_s / 60.0
    written.append(success_figure([(f"{len(wps)} UAV(s)", minutes, plan.success)],
                                  out / "success.png"))
    ks = sorted(plan.densities)
    desc = [f"{iso(t.at(k))} (+{k * t.step_s / 60:.1f} min)" for k in ks]
    written.append(write_geotiff(out / "density.tif", [plan.densities[k] for k in ks], fm.tm,
                                 desc))
    written.append(write_netcdf(out / "density.nc", plan.densities, fm.tm,
                                start_time=iso(t.launch), step_seconds=t.step_s))
    written.append(map_figure(plan, out / "map.png"))
    np.savez_compressed(out / STATE, p_launch=plan.p_launch, hmap=fm.tm.hmap.values)
    written.append(out / STATE)
    meta = _meta(plan, sorted(p.name for p in written), replanned_from)
    (out / META).write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    written.append(out / META)
    return written
