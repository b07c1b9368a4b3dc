"""Re-plan with new information: the tracks actually flown, and a new "not found" time.

The previous plan's output holds its mission and the density at its launch. The flown tracks
(GeoJSON LineStrings in WGS 84 with a ``times`` list per vertex, as ``tracks.geojson`` writes
them, or converted from a flight log) are sampled at the plan's steps; each step the density
advances and the cells looked at are lowered to ``ε`` (eq. 13), in the trial's order (look,
propagate, lower, normalise), every look negative. From the end of the tracks to the new
not-found time the density spreads with no looks; the next sortie is planned from there.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from hmapsearch.common.guards import check_json_memory, check_work, format_duration
from hmapsearch.common.validate import number
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.geomap import FieldMap, field_map
from hmapsearch.field.mission import Mission, iso, mission_from_dict, parse_time
from hmapsearch.field.outputs import META, STATE
from hmapsearch.field.plan import Plan, plan_mission, spread, timing
from hmapsearch.field.reach import looks_per_step, track_sides

#: The pace a plan writes (``Timing.pace``, footprints of flight per step): 1, and up to sqrt 2
#: in a plan of an earlier version (a diagonal move is sqrt 2 footprints of flight).
PACE_RANGE = (1.0, math.sqrt(2.0))


def _state(path: Path, prev: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(density at launch, map)`` of a plan's ``state.npz``: two finite 2-D arrays of one
    shape, the map ``>= 0`` and the density ``>= 0`` with mass; else one line saying which."""
    import zipfile

    where = f"--from {str(prev)!r}: {path.name}"
    if not zipfile.is_zipfile(path):  # np.load would read it as a pickle, and refuse that
        raise HmapsearchError(f"{where} is not a NumPy .npz archive, as plan writes it")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("p_launch", "hmap") if k not in z.files]
            if missing:
                raise HmapsearchError(f"{where} holds no array {missing[0]!r} (it holds "
                                      f"{z.files!r})")
            arrays = {k: np.asarray(z[k]) for k in ("p_launch", "hmap")}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise HmapsearchError(f"{where} is damaged: {exc}") from None
    for k, a in arrays.items():
        if a.ndim != 2 or a.dtype.kind not in "fiu" or not np.isfinite(a).all() or (a < 0).any():
            what = (f"shape {a.shape}" if a.ndim != 2 else f"dtype {a.dtype}"
                    if a.dtype.kind not in "fiu" else "values that are not finite numbers >= 0")
            raise HmapsearchError(f"{where}: {k} must be a 2-D array of finite numbers >= 0, "
                                  f"it has {what}")
    p, h = arrays["p_launch"].astype(np.float64), arrays["hmap"].astype(np.float64)
    if p.shape != h.shape:
        raise HmapsearchError(f"{where}: p_launch has shape {p.shape}, hmap {h.shape}")
    if not p.sum() > 0:
        raise HmapsearchError(f"{where}: p_launch holds no density (its sum is 0)")
    return p, h


def _read_json(path: Path, where: str, what: str) -> Any:
    """The parsed JSON of ``path``; one line beginning with ``where`` when it cannot be read
    or parsed as ``what``, or would need more memory than is free (refused before it is
    read)."""
    try:
        check_json_memory(path, where, f"check that it is the {what} you meant")
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise HmapsearchError(f"{where}: not a readable {what}: {exc}") from None
    except RecursionError:
        raise HmapsearchError(f"{where}: not a readable {what}: arrays or objects nested too "
                              "deeply to read") from None


def _json_kind(value: Any) -> str:
    """The JSON name of a parsed value's type, with its article (``an array``)."""
    kinds = ((bool, "a boolean"), (dict, "an object"), (list, "an array"), (str, "a string"),
             ((int, float), "a number"))
    return next((k for t, k in kinds if isinstance(value, t)), "null")


def _meta(meta: Any, where: str) -> dict:
    """``plan.json`` checked where the re-plan reads it: an object with the mission (an
    object), the launch time, the cell (a finite size > 0) and the pace (in
    :data:`PACE_RANGE`, 1 when absent: a plan of an earlier version)."""
    if not isinstance(meta, dict):
        raise HmapsearchError(f"{where} must be a JSON object, as plan writes it, got "
                              f"{_json_kind(meta)}")
    for key in ("mission", "launch_time", "cell_m"):
        if key not in meta:
            raise HmapsearchError(f"{where} has no {key!r}, which plan writes: not a plan's "
                                  "output, or an edited one")
    if not isinstance(meta["mission"], dict):
        raise HmapsearchError(f"{where} mission must be an object (the mission's tables), got "
                              f"{meta['mission']!r:.80}")
    parse_time(meta["launch_time"], f"{where} launch_time")
    number(meta["cell_m"], f"{where} cell_m", lo=0, lo_open=True)
    lo, hi = PACE_RANGE
    pace = number(meta.get("pace", 1.0), f"{where} pace", lo=lo)
    if pace > hi * (1 + 1e-9):
        raise HmapsearchError(f"{where} pace must be <= {hi:.6g} (sqrt 2: every move a "
                              f"diagonal one), got {meta['pace']!r}")
    return meta


def load_previous(prev: str | Path) -> tuple[Mission, dict, np.ndarray, np.ndarray]:
    """``(mission, plan.json, density at launch, map)`` of a previous plan's output folder;
    ``plan.json``'s fields as :func:`_meta` checks them.

    Raises:
        HmapsearchError: the folder does not hold a plan's output, or one that is damaged
            (naming the file and the field).
    """
    prev = Path(prev)
    meta_path, state_path = prev / META, prev / STATE
    for p in (meta_path, state_path):
        if not p.is_file():
            raise HmapsearchError(f"--from {str(prev)!r}: not a plan's output folder ({p.name} "
                                  "is missing)")
    p_launch, hmap = _state(state_path, prev)
    where = f"--from {str(prev)!r}: {META}"
    meta = _meta(_read_json(meta_path, where, "plan output"), where)
    try:
        mission = mission_from_dict(meta["mission"], base_dir=str(prev))
    except HmapsearchError as exc:
        raise HmapsearchError(f"{where}: {exc}") from None
    except RecursionError:
        raise HmapsearchError(f"{where}: mission: a value nested too deeply (no mission nests "
                              "more than a few levels)") from None
    return mission, meta, p_launch, hmap


def check_files(mission: Mission, prev: str | Path) -> None:
    """The files a previous plan's mission names (relative to its folder) are there.

    Raises:
        HmapsearchError: naming the key, the file, where it was looked for, and ``--mission``.
    """
    for key, name in mission.files().items():
        path = mission.path(name)
        if not path.is_file():
            raise HmapsearchError(
                f"--from {str(prev)!r}: {META} names {key} = {name!r}, which is missing "
                f"({str(path)!r}); give --mission MISSION.toml, a mission that names it "
                "where it is now")


def _track_times(props: dict, n: int, name: str, k: int) -> np.ndarray:
    """Track ``k``'s unix times: ``properties.times`` of feature ``name``, one per vertex."""
    times = props.get("times")
    if not isinstance(times, list) or len(times) != n:
        raise HmapsearchError(f"{name}: track {k} needs properties.times, one ISO time per "
                              f"vertex ({n} vertices), got {times!r:.80}")
    return np.array([parse_time(s, f"{name}: track {k} properties.times[{j}]").timestamp()
                     for j, s in enumerate(times)])


def _coordinates(coords: Any, where: str) -> np.ndarray:
    """A LineString's ``(n, 2)`` longitudes and latitudes: positions of two or more finite
    numbers (a height after them), longitude within ±180°, latitude within ±90°."""
    if not isinstance(coords, list):
        raise HmapsearchError(f"{where} coordinates must be a list of [lon, lat] positions, "
                              f"got {coords!r:.80}")
    for j, c in enumerate(coords):
        if (not isinstance(c, list) or len(c) < 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in c)):
            raise HmapsearchError(f"{where} coordinates[{j}] must be a position [lon, lat] of "
                                  f"numbers, got {c!r:.80}")
        try:
            lon, lat = float(c[0]), float(c[1])
        except OverflowError:  # an integer too large for a float
            lon = lat = math.inf
        if not (math.isfinite(lon) and math.isfinite(lat) and -180 <= lon <= 180
                and -90 <= lat <= 90):
            raise HmapsearchError(f"{where} coordinates[{j}] must be a longitude within ±180° "
                                  f"and a latitude within ±90°, got {c!r:.80}")
    return np.array([c[:2] for c in coords], dtype=np.float64).reshape(-1, 2)


def _features(data: Any, where: str) -> list[tuple[str, dict, np.ndarray]]:
    """``(name, properties, lon/lat)`` of each LineString feature of a FeatureCollection;
    features with no geometry or another geometry are left out."""
    if not isinstance(data, dict):
        raise HmapsearchError(f"{where}: must be a GeoJSON FeatureCollection (an object), got "
                              f"{_json_kind(data)}")
    feats = data.get("features", [])
    if not isinstance(feats, list):
        raise HmapsearchError(f"{where}: features must be a list of Feature objects, got "
                              f"{feats!r:.80}")
    out = []
    for i, f in enumerate(feats):
        name = f"{where}: feature {i + 1}"
        if not isinstance(f, dict):
            raise HmapsearchError(f"{name} must be a Feature object, got {f!r:.80}")
        geom, props = f.get("geometry"), f.get("properties")
        if not isinstance(geom, dict | None) or not isinstance(props, dict | None):
            bad = "geometry" if not isinstance(geom, dict | None) else "properties"
            raise HmapsearchError(f"{name} {bad} must be an object or null, got "
                                  f"{f[bad]!r:.80}")
        if geom is None or geom.get("type") != "LineString":
            continue
        out.append((name, props or {}, _coordinates(geom.get("coordinates"), name)))
    return out


def read_flown(path: str | Path, fm: FieldMap) -> list[tuple[np.ndarray, np.ndarray]]:
    """The flown tracks: ``(unix times, (n, 2) grid-CRS x, y)`` per LineString feature.

    Raises:
        HmapsearchError: not GeoJSON, no LineString, a feature or its coordinates malformed
            (naming the feature), or a track without a time per vertex.
    """
    from pyproj import Transformer

    path = Path(path)
    where = f"--flown {str(path)!r}"
    feats = _features(_read_json(path, where, "GeoJSON file"), where)
    to_grid = Transformer.from_crs("EPSG:4326", fm.tm.crs, always_xy=True)
    out = []
    for name, props, coords in feats:
        if coords.shape[0] < 1:
            continue
        t = _track_times(props, coords.shape[0], name, len(out) + 1)
        if np.any(np.diff(t) < 0):
            raise HmapsearchError(f"{name}: track {len(out) + 1}: the times go backwards")
        with np.errstate(all="ignore"):
            x, y = to_grid.transform(coords[:, 0], coords[:, 1])
        if not (np.isfinite(x).all() and np.isfinite(y).all()):
            raise HmapsearchError(f"{name}: a position the map's projection ({fm.tm.crs}) "
                                  "cannot place (it maps to infinity)")
        uav = props.get("uav")
        uav = uav if isinstance(uav, int) and not isinstance(uav, bool) else None
        out.append((t, np.c_[x, y], uav))
    if not out:
        raise HmapsearchError(f"{where}: no LineString track in the file")
    return out


def check_replay(steps: int, sigma: float, fm: FieldMap) -> None:
    """Refuse a replay of ``steps`` steps of the flown sortie at ``sigma`` beyond the work
    limit (:func:`hmapsearch.common.guards.check_work`), before its looks are gathered."""
    nsub = max(1, math.ceil(2.0 * sigma**2 - 1e-12))  # FTCS sub-steps per step (plan_step)
    ny, nx = fm.shape
    check_work(steps * nsub * nx * ny,
               f"--flown: replaying {steps} steps of the flown sortie, {nsub} FTCS sub-steps "
               f"each on {nx} x {ny} cells", "give a shorter --flown track file")


def replay(p: np.ndarray, looks: list[np.ndarray], fm: FieldMap, mission: Mission,
           sigma: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``p`` one step per entry of ``looks`` (the trial's order: look at ``p(k)``,
    propagate, lower the looked-at cells to ``ε``, normalise).

    Returns:
        ``(density after the last step, q)`` with ``q[k]`` the chance the look at step ``k``
        would have found the target, given no find before.
    """
    from hmapsearch.density import propagate

    h = fm.tm.hmap.values
    q = np.zeros(len(looks))
    pd = mission.uavs.pd
    check_replay(len(looks), sigma, fm)
    for k, cells in enumerate(looks):
        r, c = cells[:, 0], cells[:, 1]
        q[k] = pd * min(float(p[r, c].sum()), 1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sub-steps are expected
            p = propagate(p, steps=1, dt=1.0, sigma=sigma, hmap=h,
                          hmap_mode=mission.density.hmap_mode,
                          boundary=mission.density.boundary, max_substeps=sys.maxsize)
        hv = h[r, c]
        low = hv > eps
        p[r[low], c[low]] *= eps / hv[low]
        total = p.sum()
        if not total > 0:
            raise HmapsearchError("the flown tracks leave no density on the map: every "
                                  "hospitable cell was looked at")
        p /= total
    return p, q


def replan(prev: str | Path, flown: str | Path, not_found_at: str | datetime,
           mission: Mission | None = None, fmap: FieldMap | None = None) -> Plan:
    """Plan the next sortie from a previous plan's output and the tracks flown since.

    Args:
        prev: The previous plan's output folder.
        flown: GeoJSON of the tracks actually flown (a time per vertex).
        not_found_at: The target was still not found at this time (ISO 8601 or ``now``); the
            next sortie launches then.
        mission: The mission of the next sortie (default the previous one); its map, footprint
            and target must be those of the previous plan.
        fmap: The map, when already built.

    Raises:
        HmapsearchError: a bad folder or track file, a map that differs from the previous
            plan's, or a not-found time before the end of the flown tracks.
    """
    old, meta, p_launch, hmap = load_previous(prev)
    if mission is None:
        check_files(old, prev)
    old = old.with_launch(parse_time(meta["launch_time"], "plan.json launch_time"))
    mission = mission if mission is not None else old
    fm = fmap if fmap is not None else field_map(mission)
    same_map = fm.shape == hmap.shape and np.array_equal(fm.tm.hmap.values, hmap)
    if not same_map or not math.isclose(fm.cell, meta["cell_m"], rel_tol=1e-9):
        same = (" has other cells than" if same_map else " has the same size but other values "
                "than" if fm.shape == hmap.shape else " differs from")
        raise HmapsearchError(f"--from {str(prev)!r}: the mission's map ({fm.shape[1]} x "
                              f"{fm.shape[0]} cells of {fm.cell:g} m){same} the previous "
                              f"plan's ({hmap.shape[1]} x {hmap.shape[0]} cells of "
                              f"{meta['cell_m']:g} m); keep its map, footprint and target")
    t = timing(old, fm, float(meta.get("pace", 1.0)))  # checked by load_previous
    nf = not_found_at if isinstance(not_found_at, datetime) else parse_time(
        not_found_at, "--not-found-at")
    if nf < t.launch:
        raise HmapsearchError(f"--not-found-at {iso(nf)!r} is before the previous launch "
                              f"{iso(t.launch)!r}")
    tracks = read_flown(flown, fm)
    last = max(float(times[-1]) for times, *_ in tracks)
    if last > nf.timestamp() + 1e-6:
        raise HmapsearchError(f"--not-found-at {iso(nf)!r} is before the end of the flown "
                              f"tracks ({iso(datetime.fromtimestamp(last, nf.tzinfo))})")
    since = (nf - t.start).total_seconds() / t.step_s  # steps from the old search's start
    n = min(math.floor((last - t.start.timestamp()) / t.step_s) + 1, math.floor(since))
    n = max(n, 0)
    sides = track_sides(old, fm, tracks)  # each track's footprint, by its "uav" number
    te = t.elapsed_steps
    sigma = max(math.sqrt(t.tau(te, te + n) / n) if n else 0.0, 1e-6)
    check_replay(n, sigma, fm)  # before the looks of every step are gathered
    looks = looks_per_step(tracks, fm, t, n, sides)
    d = mission.density
    eps_rel = d.eps_rel if d.eps_rel is not None else (
        1.0 - mission.uavs.pd if mission.uavs.pd < 1.0 else 1e-3)
    p, q = replay(p_launch, looks, fm, mission, sigma, eps_rel * fm.tm.hmap.c)
    gap = (since - n) * t.step_s
    p = spread(p, fm, mission, t.tau(te + n, te + since), since - n,
               f"--not-found-at {iso(nf)}: the {format_duration(gap)} from the end of the flown "
               f"sortie to it, spreading the density over that time")
    flown_p = 1.0 - float(np.prod(1.0 - q))
    note = (f"re-plan: {len(tracks)} flown track(s) over {n} steps ({n * t.step_s / 60:.1f} "
            f"min) would have found the target with probability {100 * flown_p:.1f} % under "
            f"the diffusion on the map (given the target on it); not found by {iso(nf)}")
    return plan_mission(mission.with_launch(nf), fmap=fm, p_launch=p, notes=(note,),
                        flown=tuple(xy for _, xy, _ in tracks), history=tracks)
