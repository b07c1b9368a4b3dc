"""The base map of a plan's figures: roads, water and land cover as vectors in map metres.

From a layers file the vector layers (GeoJSON, GeoPackage, Shapefile, OSM ``.osm.pbf``) are
read again, brought into the grid's CRS and clipped to the map; a raster layer (a land-cover
GeoTIFF) and a scenario's map give the outlines of the map's own cells instead (the roads of a
scenario's map are its cells with ``H > 0``). Coordinates are metres from the map's south-west
corner, ``x`` east and ``y`` north, as in :func:`hmapsearch.field.mapfig.map_figure`.

Land cover is drawn in a few groups (:data:`LAND_GROUPS`, OSM ``landuse`` / ``natural``
values and ESA WorldCover codes); a class in none of them is ``other``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Land-cover groups of the figures: ``group: (colour, classes)``.
LAND_GROUPS: dict[str, tuple[str, tuple[str, ...]]] = {
    "forest": ("#b5d3a0", ("forest", "wood", "10", "scrub", "20", "orchard")),
    "open land": ("#e6eec4", ("grass", "meadow", "grassland", "heath", "farmland",
                              "farmyard", "30", "40", "park", "recreation_ground",
                              "village_green", "allotments", "cemetery")),
    "built-up": ("#e3d6d3", ("residential", "commercial", "industrial", "retail",
                             "construction", "brownfield", "railway", "garages", "50")),
    "wetland": ("#c6dfe0", ("wetland", "marsh", "90", "95")),
    "bare": ("#e9e1d0", ("quarry", "bare_rock", "sand", "scree", "60", "70")),
    "other": ("#eeeeea", ()),
}
WATER_COLOUR = "#9cc3e6"
ROAD_COLOUR = "#6b6b6b"
#: Rings or lines with fewer points are dropped after simplification.
MIN_POINTS = 2


def land_group(cls: object) -> str:
    """The :data:`LAND_GROUPS` name of a land-cover class (``other`` when none)."""
    text = str(cls).strip().lower()
    if text.endswith(".0"):
        text = text[:-2]
    for name, (_, classes) in LAND_GROUPS.items():
        if text in classes:
            return name
    return "other"


@dataclass(frozen=True, kw_only=True)
class BaseMap:
    """Vectors of the base map in map metres.

    Attributes:
        roads: Polylines, ``(n, 2)`` arrays.
        water: Polygon rings (exteriors and holes), ``(n, 2)`` arrays.
        land: ``(group, ring)`` pairs, the group a key of :data:`LAND_GROUPS`.
        width: Map width in metres (east).
        height: Map height in metres (north).
        source: What the vectors come from, for the figures' notes.
    """

    roads: list[np.ndarray] = field(default_factory=list)
    water: list[np.ndarray] = field(default_factory=list)
    land: list[tuple[str, np.ndarray]] = field(default_factory=list)
    width: float = 0.0
    height: float = 0.0
    source: str = ""

    @property
    def groups(self) -> list[str]:
        """The land-cover groups present, in :data:`LAND_GROUPS` order."""
        present = {g for g, _ in self.land}
        return [g for g in LAND_GROUPS if g in present]


def geometry_lines(geom) -> list[np.ndarray]:
    """The coordinate arrays of a (multi)line or the rings of a (multi)polygon."""
    if geom is None or geom.is_empty:
        return []
    kind = geom.geom_type
    if kind in ("LineString", "LinearRing"):
        return [np.asarray(geom.coords)[:, :2]]
    if kind == "Polygon":
        return [np.asarray(geom.exterior.coords)[:, :2],
                *(np.asarray(r.coords)[:, :2] for r in geom.interiors)]
    if hasattr(geom, "geoms"):
        return [a for g in geom.geoms for a in geometry_lines(g)]
    return []


def _vector_parts(gdf, crs: str, extent, tol: float, polygons: bool) -> list:
    """``(row index, coordinates)`` of a layer's geometries in map metres, clipped to the
    map and simplified by ``tol`` metres."""
    from shapely import box, clip_by_rect

    gdf = gdf.to_crs(crs)
    x0, y0, x1, y1 = extent
    gdf = gdf[gdf.intersects(box(x0, y0, x1, y1))]
    out = []
    for i, geom in zip(gdf.index, gdf.geometry, strict=True):
        if polygons and geom.geom_type not in ("Polygon", "MultiPolygon"):
            continue
        if not polygons and geom.geom_type in ("Polygon", "MultiPolygon"):
            geom = geom.boundary
        g = clip_by_rect(geom, x0, y0, x1, y1).simplify(tol)
        for a in geometry_lines(g):
            if len(a) >= MIN_POINTS:
                out.append((i, a - (x0, y0)))
    return out


def cell_outlines(mask: np.ndarray, cell: float) -> list[np.ndarray]:
    """Outline rings (map metres) of the ``True`` cells of a south-up mask."""
    from rasterio.features import shapes
    from rasterio.transform import Affine

    if not mask.any():
        return []
    t = Affine(cell, 0.0, 0.0, 0.0, cell, 0.0)  # south-up: row r spans y in [r, r+1) cells
    out = []
    for geom, value in shapes(mask.astype(np.uint8), mask=mask, transform=t):
        if value:
            out.extend(np.asarray(ring, dtype=np.float64) for ring in geom["coordinates"])
    return out


def _is_raster(path: Path) -> bool:
    return path.suffix.lower() in (".tif", ".tiff", ".vrt", ".img")


def _from_layers(path: Path, fm) -> BaseMap:
    from hmapsearch.terrain.build import read_vector
    from hmapsearch.terrain.config import load_layers

    cfg = load_layers(path)
    tm = fm.tm
    ny, nx = tm.shape
    tol = tm.cell / 4.0
    roads: list[np.ndarray] = []
    water: list[np.ndarray] = []
    land: list[tuple[str, np.ndarray]] = []
    if cfg.roads is not None:
        gdf = read_vector(cfg.path(cfg.roads.file), "roads")
        roads = [a for _, a in _vector_parts(gdf, tm.crs, tm.extent, tol, polygons=False)]
    if cfg.water is not None and not _is_raster(cfg.path(cfg.water.file)):
        gdf = read_vector(cfg.path(cfg.water.file), "water")
        if gdf is not None:
            water = [a for _, a in _vector_parts(gdf, tm.crs, tm.extent, tol, polygons=True)]
            water += [a for _, a in _vector_parts(gdf, tm.crs, tm.extent, tol, polygons=False)
                      if not np.allclose(a[0], a[-1])]  # rivers drawn as lines
    elif "water" in tm.factors:
        water = cell_outlines(tm.factors["water"] > 0, tm.cell)
    if cfg.landcover is not None:
        lc = cfg.path(cfg.landcover.file)
        if _is_raster(lc) and "w_landcover" in tm.factors:
            w = tm.factors["w_landcover"]
            land = [("other", a) for a in cell_outlines(np.isfinite(w) & (w > 0), tm.cell)]
        elif not _is_raster(lc):
            gdf = read_vector(lc, "landcover")
            col = "class" if "class" in gdf.columns else None
            for i, a in _vector_parts(gdf, tm.crs, tm.extent, tol, polygons=True):
                land.append((land_group(gdf.at[i, col]) if col else "other", a))
    return BaseMap(roads=roads, water=water, land=land, width=nx * tm.cell,
                   height=ny * tm.cell, source=f"the layers of {path.name}")


def base_map(mission, fm) -> BaseMap:
    """The base map of a mission on its map (see the module docstring)."""
    ny, nx = fm.shape
    if mission.map.layers is not None:
        path = mission.path(mission.map.layers).resolve()
        key = (str(path), fm.tm.crs, tuple(fm.tm.extent), fm.cell)
        if key not in _CACHE:
            _CACHE.clear()  # one map at a time (the demo's plans share it)
            _CACHE[key] = _from_layers(path, fm)
        return _CACHE[key]
    return BaseMap(roads=cell_outlines(fm.roads, fm.cell), width=nx * fm.cell,
                   height=ny * fm.cell, source="the map's cells")


_CACHE: dict[tuple, BaseMap] = {}
