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

import numpy as np

from hmapsearch.common.guards import check_work, format_duration
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.geomap import FieldMap, field_map
from hmapsearch.field.mission import Mission, iso, mission_from_dict, parse_time
from hmapsearch.field.outputs import META, STATE
from hmapsearch.field.plan import Plan, plan_mission, spread, timing
from hmapsearch.field.reach import looks_per_step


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


def load_previous(prev: str | Path) -> tuple[Mission, dict, np.ndarray, np.ndarray]:
    """``(mission, plan.json, density at launch, map)`` of a previous plan's output folder.

    Raises:
        HmapsearchError: the folder does not hold a plan's output.
    """
    prev = Path(prev)
    meta_path, state_path = prev / META, prev / STATE
    for p in (meta_path, state_path):
        if not p.is_file():
            raise HmapsearchError(f"--from {str(prev)!r}: not a plan's output folder ({p.name} "
                                  "is missing)")
    p_launch, hmap = _state(state_path, prev)
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (ValueError, KeyError, OSError) as exc:
        raise HmapsearchError(f"--from {str(prev)!r}: unreadable plan output: {exc}") from None
    return mission_from_dict(meta["mission"], base_dir=str(prev)), meta, p_launch, hmap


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


def _track_times(props: dict, n: int, i: int) -> np.ndarray:
    times = props.get("times")
    if not isinstance(times, list) or len(times) != n:
        raise HmapsearchError(f"--flown: track {i + 1} needs properties.times, one ISO time per "
                              f"vertex ({n} vertices), got {times!r:.80}")
    return np.array([parse_time(s, f"--flown track {i + 1} times[{j}]").timestamp()
                     for j, s in enumerate(times)])


def read_flown(path: str | Path, fm: FieldMap) -> list[tuple[np.ndarray, np.ndarray]]:
    """The flown tracks: ``(unix times, (n, 2) grid-CRS x, y)`` per LineString feature.

    Raises:
        HmapsearchError: not GeoJSON, no LineString, or a track without a time per vertex.
    """
    from pyproj import Transformer

    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise HmapsearchError(f"--flown {str(path)!r}: not a readable GeoJSON file: "
                              f"{exc}") from None
    feats = data.get("features", []) if isinstance(data, dict) else []
    to_grid = Transformer.from_crs("EPSG:4326", fm.tm.crs, always_xy=True)
    out = []
    for f in feats:
        geom = (f or {}).get("geometry") or {}
        if geom.get("type") != "LineString":
            continue
        coords = np.asarray([c[:2] for c in geom.get("coordinates", [])], dtype=np.float64)
        if coords.shape[0] < 1:
            continue
        t = _track_times(f.get("properties") or {}, coords.shape[0], len(out))
        if np.any(np.diff(t) < 0):
            raise HmapsearchError(f"--flown: track {len(out) + 1}: the times go backwards")
        x, y = to_grid.transform(coords[:, 0], coords[:, 1])
        uav = (f.get("properties") or {}).get("uav")
        uav = uav if isinstance(uav, int) and not isinstance(uav, bool) else None
        out.append((t, np.c_[x, y], uav))
    if not out:
        raise HmapsearchError(f"--flown {str(path)!r}: no LineString track in the file")
    return out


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
    nsub = max(1, math.ceil(2.0 * sigma**2 - 1e-12))  # FTCS sub-steps per step (plan_step)
    check_work(len(looks) * nsub * h.size,
               f"--flown: replaying {len(looks)} steps of the flown sortie, {nsub} FTCS sub-steps "
               f"each on {h.shape[1]} x {h.shape[0]} cells", "give a shorter --flown track file")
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
    if fm.shape != hmap.shape or not np.array_equal(fm.tm.hmap.values, hmap):
        same = " has the same size but other values than" if fm.shape == hmap.shape else (
            " differs from")
        raise HmapsearchError(f"--from {str(prev)!r}: the mission's map ({fm.shape[1]} x "
                              f"{fm.shape[0]} cells of {fm.cell:g} m){same} the previous "
                              f"plan's ({hmap.shape[1]} x {hmap.shape[0]} cells of "
                              f"{meta['cell_m']:g} m); keep its map, footprint and target")
    t = timing(old, fm, float(meta.get("pace", 1.0)))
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
    fleet = old.uavs.fleet()
    sides = [fleet[u - 1].cells(fm.cell) if u is not None and 1 <= u <= len(fleet) else 1
             for _, _, u in tracks]  # each track's footprint, by its "uav" number
    looks = looks_per_step(tracks, fm, t, n, sides)
    te = t.elapsed_steps
    sigma = math.sqrt(t.tau(te, te + n) / n) if n else 0.0
    d = mission.density
    eps_rel = d.eps_rel if d.eps_rel is not None else (
        1.0 - mission.uavs.pd if mission.uavs.pd < 1.0 else 1e-3)
    p, q = replay(p_launch, looks, fm, mission, max(sigma, 1e-6), eps_rel * fm.tm.hmap.c)
    gap = (since - n) * t.step_s
    p = spread(p, fm, mission, t.tau(te + n, te + since), since - n,
               f"--not-found-at {iso(nf)}: the {format_duration(gap)} from the end of the flown "
               f"sortie to it, spreading the density over that time")
    flown_p = 1.0 - float(np.prod(1.0 - q))
    note = (f"re-plan: {len(tracks)} flown track(s) over {n} steps ({n * t.step_s / 60:.1f} "
            f"min) would have found the target with probability {100 * flown_p:.1f} % under "
            f"the model; not found by {iso(nf)}")
    return plan_mission(mission.with_launch(nf), fmap=fm, p_launch=p, notes=(note,),
                        flown=tuple(xy for _, xy, _ in tracks), history=tracks)
