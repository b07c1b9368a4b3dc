r"""Segments and the search manager's numbers: POA, POD, POS per segment, per sortie.

**Segments.** From a polygon file (``segments.file``, one segment per polygon named by
``segments.name_field``; a cell belongs to the first polygon holding its centre) or an
automatic split of the map (``segments.split``: ``grid`` squares, or the areas the ``roads``
bound). Cells in no segment form the row ``(outside the segments)``.

**The numbers [choice].** A segment is credited with the target *where it was at launch*,
counted on the walkers of the plan's whole-target forecast (:mod:`hmapsearch.field.reach`:
the same walkers that give its success curve), walker ``i`` weighted :math:`b_i` by the looks
before the sortie (a re-plan's flown tracks; 1 otherwise) and :math:`a_i` after the sortie's
(:math:`(1 - P_d)^{n_i}`, ``n_i`` the looks that covered it):

- ``poa``: the probability that the target is in the segment at launch,
  :math:`\sum_{i \in s} b_i / \sum_i b_i` (the walkers off the map then form the row
  ``(rest of world)``);
- ``pos``: the probability that the target was in the segment at launch and the sortie finds
  it, wherever it has moved by then: :math:`\sum_{i \in s} (b_i - a_i) / \sum_i b_i`;
- ``pod = pos / poa``: the probability that the sortie finds a target that was in the segment
  at launch, a true conditional probability (at most 1, as :math:`a_i \le b_i`) even for a
  moving target.

The ``pos`` of all rows add up to the plan's success at the end of the sortie, and the
``poa`` to 1. A plan without a whole-target forecast (a re-plan given only a density) counts
on the diffusion instead: each segment's part of the launch density replayed through the
sortie's steps (:func:`split_success`), conditional on the map.

**Sorties.** ``cumulative_pos`` adds each sortie's ``pos`` (a re-plan's figures are given
that the earlier sorties found nothing, so they count with the share :math:`1 - C` not yet
found, ``C`` the total cumulative POS of the plan re-planned from, read from its
``segments.csv``).
"""

from __future__ import annotations

import csv
import math
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.segspec import SegmentsSpec

OUTSIDE = "(outside the segments)"
REST = "(rest of world)"
TOTAL = "(total)"
FILE = "segments.csv"
#: The most segments a plan keeps numbers for.
MAX_SEGMENTS = 500


@dataclass(frozen=True, kw_only=True)
class Segments:
    """Named areas on the plan's grid.

    Attributes:
        names: One name per segment.
        labels: ``(ny, nx)`` the segment index of each cell (``-1``: in none).
        outlines: Per segment, its outline rings in map metres.
        anchors: Per segment, a point inside it (map metres) for its label.
        source: What the segments come from.
    """

    names: list[str]
    labels: np.ndarray
    outlines: list[list[np.ndarray]]
    anchors: list[tuple[float, float]]
    source: str


def _outlines_of(labels: np.ndarray, cell: float) -> tuple[list, list]:
    from hmapsearch.field.basemap import cell_outlines

    outs, anchors = [], []
    for s in range(int(labels.max()) + 1):
        mask = labels == s
        outs.append(cell_outlines(mask, cell))
        rr, cc = np.nonzero(mask)
        k = int(np.argmin(np.hypot(rr - rr.mean(), cc - cc.mean()))) if rr.size else 0
        anchors.append(((cc[k] + 0.5) * cell, (rr[k] + 0.5) * cell) if rr.size else (0, 0))
    return outs, anchors


def _grid_side(shape: tuple[int, int], cell: float, size_m: float | None) -> tuple[int, int,
                                                                                  int]:
    """``(n, rows, cols)`` of a grid split: squares of ``n`` cells (at most the map's longer
    side), ``rows`` x ``cols`` of them.

    Raises:
        HmapsearchError: more than :data:`MAX_SEGMENTS` squares.
    """
    ny, nx = shape
    side = max(nx, ny)
    n = max(1, round(min(size_m / cell, side)) if size_m is not None else math.ceil(side / 4))
    rows, cols = math.ceil(ny / n), math.ceil(nx / n)
    if rows * cols > MAX_SEGMENTS:
        raise HmapsearchError(f"segments.size_m = {size_m!r} makes {rows * cols} segments of "
                              f"the {nx} x {ny} map; at most {MAX_SEGMENTS}")
    return n, rows, cols


def grid_split(shape: tuple[int, int], cell: float, size_m: float | None) -> Segments:
    """Square segments of ``size_m`` (a whole number of cells, at most the map's longer side;
    default a quarter of the longer side, rounded up: 4 x 4 or fewer), named ``A1``
    (south-west) ... by row letter and column number."""
    ny, nx = shape
    n, rows, cols = _grid_side(shape, cell, size_m)
    r, c = np.meshgrid(np.arange(ny) // n, np.arange(nx) // n, indexing="ij")
    labels = (r * cols + c).astype(np.int64)
    names = [f"{_letters(i)}{j + 1}" for i in range(rows) for j in range(cols)]
    outs, anchors = _outlines_of(labels, cell)
    return Segments(names=names, labels=labels, outlines=outs, anchors=anchors,
                    source=f"a grid of {n * cell:g} m squares")


def _letters(i: int) -> str:
    s = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        s = chr(65 + r) + s
    return s


def road_split(roads: np.ndarray, hmap: np.ndarray, cell: float) -> Segments:
    """The areas of the map the roads bound (4-connected non-road cells), small ones (under
    a 50th of the map) and road cells joined to their largest neighbouring area."""
    from scipy import ndimage

    lab, n = ndimage.label(~roads)
    lab = lab - 1  # -1: road
    if n == 0:
        lab = np.zeros(roads.shape, dtype=np.int64)
        n = 1
    sizes = np.bincount(lab[lab >= 0], minlength=n)
    small = sizes < roads.size / 50
    keep = np.flatnonzero(~small) if (~small).any() else np.array([int(np.argmax(sizes))])
    remap = -np.ones(n, dtype=np.int64)
    remap[keep] = np.arange(keep.size)
    lab = np.where(lab >= 0, remap[np.maximum(lab, 0)], -1)
    while (lab < 0).any():  # grow the kept areas over roads and small areas
        grown = ndimage.grey_dilation(lab, size=3)
        fill = (lab < 0) & (grown >= 0)
        if not fill.any():
            break
        lab[fill] = grown[fill]
    lab[lab < 0] = 0
    if keep.size > MAX_SEGMENTS:
        raise HmapsearchError(f"segments.split = 'roads' makes {keep.size} segments; at most "
                              f"{MAX_SEGMENTS}: give split = 'grid'")
    outs, anchors = _outlines_of(lab, cell)
    return Segments(names=[f"R{i + 1}" for i in range(keep.size)], labels=lab, outlines=outs,
                    anchors=anchors, source="the areas the roads bound")


def read_polygons(path: Path, name_field: str):
    """``(polygons, names)`` of a segments file, before the map is known.

    Raises:
        HmapsearchError: an unreadable file, no polygon, a missing field or a repeated name.
    """
    from hmapsearch.common.names import clean_text
    from hmapsearch.terrain.build import read_vector

    with warnings.catch_warnings():  # a mixed-type field is read as text, said below if bad
        warnings.filterwarnings("ignore", message="Could not parse column")
        gdf = read_vector(path, "segments")
    gdf = gdf[gdf.geometry.geom_type.isin(("Polygon", "MultiPolygon"))]
    if gdf.empty:
        raise HmapsearchError(f"segments.file {str(path)!r} holds no polygon")
    if name_field not in gdf.columns:
        fields = ", ".join(str(c) for c in gdf.columns if c != "geometry")
        raise HmapsearchError(f"segments.name_field {name_field!r} is not a field of "
                              f"{path.name} (its fields: {fields or 'none'})")
    if len(gdf) > MAX_SEGMENTS:
        raise HmapsearchError(f"segments.file {path.name} holds {len(gdf)} polygons; at most "
                              f"{MAX_SEGMENTS}")
    names = []
    for i, v in enumerate(gdf[name_field]):
        if v is None or (isinstance(v, float) and math.isnan(v)) or not str(v).strip():
            raise HmapsearchError(f"segments.file {path.name}: polygon {i + 1} has no name in "
                                  f"its field {name_field!r}, got {v!r}")
        names.append(clean_text(str(v)))
    seen = set()
    for v in names:
        if v in seen:
            raise HmapsearchError(f"segments.file {path.name}: the name {v!r} "
                                  f"({name_field}) is given to two polygons")
        seen.add(v)
    return gdf, names


def check_segments(mission) -> None:
    """The mission's segments file, read before any planning (see :func:`read_polygons`)."""
    spec = mission.segments
    if spec.file is not None:
        read_polygons(mission.path(spec.file), spec.name_field)


def check_split(mission, fm) -> None:
    """The number of squares of the mission's grid split on its map ``fm``, checked before
    any planning (see :func:`grid_split`)."""
    spec = mission.segments
    if spec.file is None and spec.split == "grid":
        _grid_side(fm.shape, fm.cell, spec.size_m)


def from_file(path: Path, name_field: str, fm) -> Segments:
    """One segment per polygon of a vector file, named by ``name_field``.

    Raises:
        HmapsearchError: the errors of :func:`read_polygons`, or a polygon that covers no cell
            centre of the map.
    """
    from rasterio.features import rasterize
    from shapely import clip_by_rect

    from hmapsearch.field.basemap import geometry_lines

    gdf, names = read_polygons(path, name_field)
    tm = fm.tm
    ny, nx = tm.shape
    gdf = gdf.to_crs(tm.crs)
    shapes = [(g, i + 1) for i, g in enumerate(gdf.geometry)][::-1]  # the first one on top
    north_up = rasterize(shapes, out_shape=(ny, nx), transform=tm.transform, fill=0,
                         dtype="int32")
    labels = north_up[::-1].astype(np.int64) - 1
    x0, y0, x1, y1 = tm.extent
    outs, anchors = [], []
    for i, (name, g) in enumerate(zip(names, gdf.geometry, strict=True)):
        if not (labels == i).any():
            raise HmapsearchError(f"segments.file {path.name}: segment {name!r} covers no cell "
                                  "centre of the map (outside it, or smaller than a cell)")
        clipped = clip_by_rect(g, x0, y0, x1, y1)
        outs.append([a - (x0, y0) for a in geometry_lines(clipped)])
        pt = clipped.representative_point()
        anchors.append((pt.x - x0, pt.y - y0))
    return Segments(names=names, labels=labels, outlines=outs, anchors=anchors,
                    source=f"{path.name} ({name_field})")


def segments_of(mission, fm) -> Segments:
    """The segments of a mission on its map (its ``[segments]`` table, or a 4 x 4 grid)."""
    spec = getattr(mission, "segments", None) or SegmentsSpec()
    if spec.file is not None:
        return from_file(mission.path(spec.file), spec.name_field, fm)
    if spec.split == "roads":
        return road_split(fm.roads, fm.tm.hmap.values, fm.cell)
    return grid_split(fm.shape, fm.cell, spec.size_m)


@dataclass(frozen=True, kw_only=True)
class Row:
    """One row of ``segments.csv``."""

    name: str
    area_km2: float
    poa: float
    pod: float
    pos: float
    cumulative: float


@dataclass(frozen=True, kw_only=True)
class SegmentTable:
    """A sortie's numbers: the segment rows, then outside, rest of world and total."""

    sortie: int
    rows: list[Row]

    def row(self, name: str) -> Row:
        return next(r for r in self.rows if r.name == name)


def split_success(plan, labels: np.ndarray, parts: int) -> tuple[np.ndarray, np.ndarray]:
    """``(poa, pos)`` on the map per launch part (``labels`` ``0..parts-1``), from the
    sortie's steps replayed on each part (see the module docstring); ``pos`` sums to the
    diffusion's success at the end of the sortie."""
    from hmapsearch.common.guards import check_work
    from hmapsearch.density import propagate

    fm, t, m = plan.fmap, plan.timing, plan.mission
    h = fm.tm.hmap.values
    p0 = plan.p_launch / plan.p_launch.sum()
    u = np.stack([np.where(labels == s, p0, 0.0) for s in range(parts)])
    poa = u.sum(axis=(1, 2))
    d = m.density
    eps = (d.eps_rel if d.eps_rel is not None else (
        1.0 - m.uavs.pd if m.uavs.pd < 1.0 else 1e-3)) * fm.tm.hmap.c
    pd = m.uavs.pd
    nsub = max(1, math.ceil(2.0 * t.sigma**2 - 1e-12))
    check_work(plan.paths.shape[0] * nsub * h.size * parts,
               f"segments: {parts} parts of the density over {plan.paths.shape[0]} steps",
               "give fewer segments (segments.size_m larger)")
    pos = np.zeros(parts)
    alive = 1.0
    looks = plan.paths if plan.walk_paths is None else plan.walk_paths[plan.lead:]
    ny, nx = h.shape
    for k in range(plan.paths.shape[0]):
        # the cells the plan looks at in step k (its arrivals' footprints, on the map)
        cells = looks[k][(looks[k, :, 0] >= 0) & (looks[k, :, 0] < ny)
                         & (looks[k, :, 1] >= 0) & (looks[k, :, 1] < nx)]
        cells = np.unique(cells.reshape(-1, 2), axis=0)
        r, c = cells[:, 0], cells[:, 1]
        total = u.sum()
        with np.errstate(under="ignore"):
            found = pd * u[:, r, c].sum(axis=1) / total
        q = min(float(found.sum()), 1.0)
        pos += alive * found
        alive *= 1.0 - q
        u = _advance(u, h, t.sigma, d, r, c, eps, propagate)
    return poa, pos


def _advance(u, h, sigma, d, r, c, eps, propagate):
    """One step of each part: spread, each part keeping its mass (exact for the barrier walk,
    which is linear and conserves mass; under eq. 7 an approximation, as its normalisation is
    not linear), then the looked-at cells lowered."""
    out = np.empty_like(u)
    with warnings.catch_warnings(), np.errstate(under="ignore"):  # far cells go to 0
        warnings.simplefilter("ignore")
        for s in range(u.shape[0]):
            mass = u[s].sum()
            if not mass > 0:
                out[s] = 0.0
                continue
            v = propagate(u[s] / mass, steps=1, dt=1.0, sigma=sigma, hmap=h,
                          hmap_mode=d.hmap_mode, boundary=d.boundary,
                          max_substeps=sys.maxsize)
            out[s] = v * mass
    hv = h[r, c]
    low = hv > eps
    with np.errstate(under="ignore"):
        out[:, r[low], c[low]] *= eps / hv[low]
    return out


def previous_cumulative(folder: str | Path | None) -> tuple[int, dict[str, float]]:
    """``(sortie, cumulative POS by row name)`` of a plan folder's ``segments.csv``
    (``(0, {})`` when there is none)."""
    if folder is None:
        return 0, {}
    try:
        with (Path(folder) / FILE).open(encoding="utf-8", newline="") as fh:
            rows = list(csv.DictReader(fh))
        return (max(int(r["sortie"]) for r in rows),
                {r["segment"]: float(r["cumulative_pos"]) for r in rows})
    except (OSError, ValueError, KeyError):
        return 0, {}


def segment_table(plan, seg: Segments, replanned_from: str | Path | None = None
                  ) -> SegmentTable:
    """The sortie's :class:`SegmentTable` (see the module docstring)."""
    n = len(seg.names)
    labels = np.where(seg.labels >= 0, seg.labels, n)
    success = float(plan.success[-1])
    if plan.launch_walkers is not None:
        poa, pos, rest = walker_split(plan.launch_walkers, labels, n + 1)
    else:
        poa, pos = split_success(plan, labels, n + 1)
        diff = float(pos.sum())
        pos = pos * (success / diff) if diff > 0 else np.zeros_like(pos)
        rest = 0.0
    sortie, prev = previous_cumulative(replanned_from)
    left = 1.0 - prev.get(TOTAL, 0.0)
    cell_km2 = (plan.fmap.cell / 1000.0) ** 2
    rows = []
    for i, name in enumerate([*seg.names, OUTSIDE]):
        area = float((labels == i).sum()) * cell_km2
        if name == OUTSIDE and area == 0.0:
            continue
        rows.append(Row(name=name, area_km2=area, poa=float(poa[i]),
                        pod=float(pos[i] / poa[i]) if poa[i] > 0 else 0.0, pos=float(pos[i]),
                        cumulative=prev.get(name, 0.0) + left * float(pos[i])))
    rows.append(Row(name=REST, area_km2=math.nan, poa=rest, pod=0.0, pos=0.0,
                    cumulative=prev.get(REST, 0.0)))
    rows.append(Row(name=TOTAL, area_km2=float(labels.size) * cell_km2, poa=1.0,
                    pod=success, pos=success,
                    cumulative=prev.get(TOTAL, 0.0) + left * success))
    return SegmentTable(sortie=sortie + 1, rows=rows)


def walker_split(lw, labels: np.ndarray, parts: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``(poa, pos, rest of world)`` per launch part (``labels`` ``0..parts-1`` on the map)
    from the forecast's walkers at launch ``lw`` (:class:`hmapsearch.field.reach.
    LaunchWalkers`; see the module docstring)."""
    flat = labels.ravel()
    where = np.where(lw.cell >= 0, flat[np.maximum(lw.cell, 0)], parts)
    total = float(lw.before.sum())
    if not total > 0:
        return np.zeros(parts), np.zeros(parts), 0.0
    poa = np.bincount(where, weights=lw.before, minlength=parts + 1) / total
    pos = np.bincount(where, weights=lw.before - lw.after, minlength=parts + 1) / total
    return poa[:parts], pos[:parts], float(poa[parts])


def write_segments_csv(path: Path, table: SegmentTable) -> Path:
    """``segments.csv``: ``sortie, segment, area_km2, poa, pod, pos, cumulative_pos``."""
    from hmapsearch.common.outputs import atomic_path

    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["sortie", "segment", "area_km2", "poa", "pod", "pos", "cumulative_pos"])
        for r in table.rows:
            w.writerow([table.sortie, r.name, "" if math.isnan(r.area_km2) else
                        f"{r.area_km2:.4f}", f"{r.poa:.6f}", f"{r.pod:.6f}", f"{r.pos:.6f}",
                        f"{r.cumulative:.6f}"])
    return path
