"""Everything a plan writes: for the ground station, the GIS and the next re-plan.

``tracks.geojson`` (WGS 84, a time per vertex), ``tracks.kml``, ``uav<i>.plan``
(QGroundControl), ``success.csv`` and ``success.png``, ``density.tif`` (bands) and
``density.nc`` (the density at launch and later), ``segments.csv``, ``map.png`` and
``plan.html``, and for ``plan --from``:
``plan.json`` (the mission and what was derived) and ``state.npz`` (the density at launch and
the map).

The plan is written as a whole: every file into a temporary folder beside ``out``, then moved
in (:func:`hmapsearch.common.outputs.atomic_folder`), so a plan that cannot be written (a full disk,
a file-size limit, an interruption) leaves an earlier plan there as it was, and no half plan.
``plan.json`` names its files (the mission's layers, scenario, planner module, the plan it was
re-planned from) relative to the plan folder: a folder moved or copied with them re-plans.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
from dataclasses import dataclass
from datetime import timedelta
from pathlib import Path

import numpy as np

from hmapsearch.common.outputs import atomic_folder, atomic_path, write_text
from hmapsearch.field.mission import iso
from hmapsearch.field.plan import Plan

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
    launch = plan.timing.start  # the flown times count from the search leg's start
    steps = np.array([arrival_step(s, plan.timing.step_s) for s in w[:, 2]], dtype=np.int64)
    return Waypoints(steps=steps, lonlat=np.c_[lon, lat],
                     times=[iso(launch + timedelta(seconds=round(float(s), 3)))
                            for s in w[:, 2]])


def step_seconds(plan: Plan) -> np.ndarray:
    """``(steps, m)`` each UAV's flown time (after the search leg's start) of the cell it holds
    at each plan step: that of its last arrival by then."""
    out = np.zeros(plan.paths.shape[:2])
    for v, f in enumerate(plan.flights):
        i = np.searchsorted(f.steps, np.arange(plan.paths.shape[0]), side="right") - 1
        out[:, v] = f.seconds[np.maximum(i, 0)]
    return out


def altitudes(plan: Plan) -> list[float]:
    """Each UAV's altitude above its launch point (its layer)."""
    if plan.sorties:
        return [s.altitude for s in plan.sorties]
    return [a.altitude_m for a in plan.mission.uavs.fleet()]


def homes(plan: Plan) -> list[float | None]:
    """Each launch point's elevation AMSL from the DEM (``None``: no DEM there)."""
    return [plan.fmap.elevation(ll) for ll in plan.mission.uavs.launches]


def altitude_reference(plan: Plan) -> dict:
    """The one altitude reference of the GeoJSON, KML and ``.plan`` files (see the README)."""
    h = homes(plan)
    amsl = all(x is not None for x in h)
    return {"reference": "AMSL" if amsl else "launch point",
            "home_amsl_m": h, "altitude_above_home_m": altitudes(plan),
            "note": ("coordinates' heights are metres above mean sea level: the launch "
                     "point's DEM elevation plus the altitude above home (.plan: relative to "
                     "home, plannedHomePosition AMSL); the DEM's vertical datum, not the "
                     "WGS 84 ellipsoid") if amsl else (
                     "no DEM under every launch point, so no home elevation: heights are "
                     "metres above the launch point in every file (.plan: relative to home, "
                     "plannedHomePosition 0; KML: relative to the ground)")}


def write_tracks_geojson(path: Path, plan: Plan, wps: list[Waypoints]) -> Path:
    """Planned routes (LineStrings with ``times`` per vertex: when the UAV, flying its route
    at its speed, gets there; ``steps``: the plan's step of that time), the sighting, the
    launches; heights as :func:`altitude_reference`."""
    m = plan.mission
    ref = altitude_reference(plan)
    feats = []
    for v, (a, w) in enumerate(zip(m.uavs.fleet(), wps, strict=False)):  # some UAVs only
        alt = ref["altitude_above_home_m"][v]
        z = alt + (ref["home_amsl_m"][v] if ref["reference"] == "AMSL" else 0.0)
        coords = [[round(float(lo), 8), round(float(la), 8), round(z, 3)] for lo, la in w.lonlat]
        props = {"kind": "uav", "uav": v + 1, "times": w.times, "steps": w.steps.tolist(),
                 "altitude_m": alt, "altitude_reference": ref["reference"],
                 "speed_ms": a.speed_ms, "vehicle": a.vehicle, "footprint_m": a.footprint_m,
                 "turn_radius_m": round(a.turn_radius, 3)}
        if plan.sorties:
            props["budget"] = plan.sorties[v].as_dict()
        feats.append({"type": "Feature", "properties": props,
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


def mission_documents(plan: Plan, wps: list[Waypoints]) -> list[dict]:
    """Each UAV's ``.plan`` document: take-off, its search leg, the finish (its sortie's)."""
    from hmapsearch.export.qgc import plan_document

    m, fm = plan.mission, plan.fmap
    u = m.uavs

    def lonlat(xy):
        lon, lat = fm.tm.cell_to_lonlat(np.array([xy[0] / fm.cell]), np.array([xy[1] / fm.cell]))
        return float(lon[0]), float(lat[0])

    docs = []
    for v, (w, a, h) in enumerate(zip(wps, u.fleet(), homes(plan), strict=True)):
        ll = a.launch
        s = plan.sorties[v] if plan.sorties else None
        approach = None
        if s is not None and s.approach_xy is not None:
            from hmapsearch.field.budget import APPROACH_ALT_M, LOITER_BANK_DEG, G

            radius = a.speed_ms**2 / (G * math.tan(math.radians(LOITER_BANK_DEG)))
            approach = (*lonlat(s.approach_xy), min(APPROACH_ALT_M, s.altitude), radius)
        docs.append(plan_document(
            [tuple(x) for x in w.lonlat], a.altitude_m if s is None else s.altitude,
            (ll[0], ll[1], 0.0 if h is None else h), speed=a.speed_ms, firmware=a.firmware,
            vehicle=a.vehicle, acceptance=round(fm.cell / 2, 2),
            hold=0.0 if s is None else s.hold_s,
            takeoff=None if s is None or a.vehicle != "fixedwing" else lonlat(s.takeoff_xy),
            finish=u.finish, approach=approach,
            land_hold=0.0 if s is None else s.land_hold_s))
    return docs


def write_missions(plan: Plan, folder: Path, wps: list[Waypoints]) -> list[Path]:
    """Write ``uav<i>.plan``, each checked first (:mod:`hmapsearch.export.plancheck`).

    Raises:
        HmapsearchError: a document fails the check (a defect of this package: said so).
    """
    from hmapsearch.errors import HmapsearchError
    from hmapsearch.export.plancheck import check_document
    from hmapsearch.export.qgc import write_plan_file

    out = []
    for v, doc in enumerate(mission_documents(plan, wps)):
        bad = check_document(doc)
        if bad:
            raise HmapsearchError(f"uav{v + 1}.plan fails the plan check (a defect of "
                                  f"hmapsearch, please report it): {bad[0]}")
        out.append(write_plan_file(folder / f"uav{v + 1}.plan", doc))
    return out


def budget_text(plan: Plan, folder: Path | None = None) -> str:
    """Each UAV's budget and, for a written plan in ``folder``, the check of its ``.plan``
    files (:mod:`hmapsearch.export.plancheck`), a line each."""
    from hmapsearch.export.plancheck import check_file, describe
    from hmapsearch.field.budget import budget_lines

    lines = budget_lines(plan.sorties, plan.mission.uavs.min_separation_m)
    for v in range(plan.paths.shape[1] if folder is not None else 0):
        bad, doc = check_file(folder / f"uav{v + 1}.plan")
        lines.append(f"plan check uav{v + 1}.plan: " + (
            f"FAIL: {bad[0]}" if bad else f"passes ({describe(doc)})"))
    return "\n".join(lines)


def write_success_csv(path: Path, plan: Plan) -> Path:
    t = plan.timing
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "seconds", "time", "p_detect_step", "success", "rest_of_world"])
        rest = plan.rest if plan.rest is not None else [None] * len(plan.q)
        for k, (q, s, r) in enumerate(zip(plan.q, plan.success, rest, strict=True)):
            w.writerow([k, f"{t.takeoff_s + k * t.step_s:.3f}", iso(t.at(k)), f"{q:.6g}",
                        f"{s:.6f}", "" if r is None else f"{r:.6f}"])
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
                    "final": float(plan.success[-1]),
                    "whole_target": plan.rest is not None, "walkers": plan.walkers},
        "rest_of_world": None if plan.rest is None else {
            "launch": float(plan.rest[0]), "end": float(plan.rest[-1])},
        "plan_seconds": round(plan.seconds, 3),
        "search_start_s": round(t.takeoff_s, 3),
        "budget": [s.as_dict() for s in plan.sorties],
        "altitude": altitude_reference(plan),
        "replanned_from": None if replanned_from is None else relative(replanned_from, folder),
        "notes": list(plan.notes), "files": files,
    }


#: The names a plan writes besides its ``uav<N>.plan`` files: the only ones an earlier plan's
#: list may remove (see :func:`previous_files`).
PLAN_FILES = frozenset({"tracks.geojson", "tracks.kml", "success.csv", "success.png",
                        "density.tif", "density.nc", "segments.csv", "map.png", "plan.html",
                        STATE, META})
_UAV_PLAN = re.compile(r"uav[1-9][0-9]{0,3}\.plan")


def previous_files(out: Path) -> list[str]:
    """The files an earlier plan in ``out`` wrote (its ``plan.json``'s list; none when there
    is no readable one), kept to the names a plan writes (:data:`PLAN_FILES`,
    ``uav<N>.plan``): a list that names another file (the user's own) removes nothing."""
    try:
        files = json.loads((out / META).read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError, RecursionError):
        return []
    if not isinstance(files, list):
        return []
    return [f for f in files if isinstance(f, str)
            and (f in PLAN_FILES or _UAV_PLAN.fullmatch(f))]


def write_outputs(plan: Plan, out: Path, *, replanned_from: str | None = None) -> list[Path]:
    """Write every output of a plan into folder ``out``, as a whole (see the module
    docstring); returns the paths written. The files of an earlier plan there that this one
    does not write (``uav3.plan`` after a plan for two) are removed."""
    out = Path(out)
    with atomic_folder(out, stale=previous_files(out)) as tmp:
        names = _write_all(plan, tmp, out, replanned_from)
    return [out / n for n in names]


def _segments(plan: Plan, replanned_from: str | None):
    """The plan's segments and their table (``segments.csv``)."""
    from hmapsearch.field.segments import segment_table, segments_of

    seg = segments_of(plan.mission, plan.fmap)
    return seg, segment_table(plan, seg, replanned_from)


def _write_all(plan: Plan, tmp: Path, out: Path, replanned_from: str | None) -> list[str]:
    """Write the plan's files into ``tmp`` (to be moved to ``out``); their names in order."""
    from hmapsearch.export.kml import Route, write_kml
    from hmapsearch.field.figures import success_figure
    from hmapsearch.field.mapfig import map_figure
    from hmapsearch.field.planpage import write_plan_page
    from hmapsearch.field.segments import write_segments_csv
    from hmapsearch.terrain.io import write_geotiff, write_netcdf

    m, t, fm = plan.mission, plan.timing, plan.fmap
    fleet = m.uavs.fleet()
    wps = [waypoints(plan, v) for v in range(len(fleet))]
    written = [write_tracks_geojson(tmp / "tracks.geojson", plan, wps)]
    ref = altitude_reference(plan)
    amsl = ref["reference"] == "AMSL"
    routes = [Route(name=f"UAV {v + 1}", lonlat=[tuple(x) for x in w.lonlat], times=w.times,
                    altitude=alt + (ref["home_amsl_m"][v] if amsl else 0.0))
              for v, (w, alt) in enumerate(zip(wps, ref["altitude_above_home_m"], strict=True))]
    written.append(write_kml(tmp / "tracks.kml", m.name, routes, m.sighting.lonlat,
                             iso(t.sighting), m.uavs.launches,
                             altitude_mode="absolute" if amsl else "relativeToGround"))
    written += write_missions(plan, tmp, wps)
    written.append(write_success_csv(tmp / "success.csv", plan))
    minutes = (t.takeoff_s + np.arange(t.steps) * t.step_s) / 60.0  # after the launch
    written.append(success_figure([(f"{len(wps)} UAV(s)", minutes, plan.success)],
                                  tmp / "success.png"))
    ks = sorted(plan.densities)
    desc = [f"{iso(t.at(k))} (+{(t.takeoff_s + k * t.step_s) / 60:.1f} min)" for k in ks]
    written.append(write_geotiff(tmp / "density.tif", [plan.densities[k] for k in ks], fm.tm,
                                 desc))
    written.append(write_netcdf(tmp / "density.nc", plan.densities, fm.tm,
                                start_time=iso(t.start), step_seconds=t.step_s))
    seg, table = _segments(plan, replanned_from)
    written.append(write_segments_csv(tmp / "segments.csv", table))
    written.append(map_figure(plan, tmp / "map.png", segments=seg, table=table))
    written.append(write_plan_page(tmp / "plan.html", plan, step_seconds(plan), seg, table))
    with atomic_path(tmp / STATE) as st, st.open("wb") as fh:
        np.savez_compressed(fh, p_launch=plan.p_launch, hmap=fm.tm.hmap.values)
    written.append(tmp / STATE)
    meta = _meta(plan, sorted(p.name for p in written), replanned_from, out)
    written.append(write_text(tmp / META, json.dumps(meta, indent=1) + "\n"))
    return [p.name for p in written]
