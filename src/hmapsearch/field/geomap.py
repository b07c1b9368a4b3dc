"""The map of a mission: a georeferenced hospitability map whose cell is one UAV footprint.

From a layers file the map is built with the grid cell replaced by the footprint; a
scenario's map (``cross``, ``three_roads``, ``array``) is placed with its south-west corner at
``map.origin_lonlat``, in the UTM zone of that point, one cell a footprint.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.mission import Mission
from hmapsearch.hmap import HospitabilityMap
from hmapsearch.terrain.build import TerrainMap


@dataclass(frozen=True, kw_only=True)
class FieldMap:
    """The map a plan runs on.

    Attributes:
        tm: The georeferenced map (cell = footprint); with ``target.motion = "road"`` cut to
            the road cells.
        roads: Road cells (bool, package orientation), for the figure.
        dem: The DEM file of the layers, if any (for the launch points' elevation).
        source: What the map was made from, for the summary.
    """

    tm: TerrainMap
    roads: np.ndarray
    dem: Path | None
    source: str

    @property
    def cell(self) -> float:
        return self.tm.cell

    @property
    def shape(self) -> tuple[int, int]:
        return self.tm.shape

    def cell_of(self, lonlat: tuple[float, float], name: str) -> tuple[int, int]:
        """The ``(row, col)`` holding a point.

        Raises:
            HmapsearchError: the point lies outside the map (the message names ``name``).
        """
        col, row = self.tm.lonlat_to_cell(*lonlat)
        ny, nx = self.shape
        if not (0 <= col < nx and 0 <= row < ny):
            (w, e), (s, n) = self.tm.cell_to_lonlat(np.array([0, nx]), np.array([0, ny]))
            raise HmapsearchError(
                f"{name} {list(lonlat)!r} lies outside the map (lon {w:.5f}..{e:.5f}, lat "
                f"{s:.5f}..{n:.5f})")
        return int(row), int(col)

    def elevation(self, lonlat: tuple[float, float]) -> float | None:
        """The DEM's elevation at a point (metres), or ``None`` without a DEM covering it."""
        if self.dem is None:
            return None
        import rasterio
        from pyproj import Transformer

        with rasterio.open(self.dem) as src:
            x, y = Transformer.from_crs("EPSG:4326", src.crs, always_xy=True).transform(*lonlat)
            r, c = src.index(x, y)
            if not (0 <= r < src.height and 0 <= c < src.width):
                return None
            v = float(src.read(1, window=((r, r + 1), (c, c + 1)))[0, 0])
            return None if (src.nodata is not None and v == src.nodata) or not math.isfinite(
                v) else v


def dem_cell_m(path: Path) -> float:
    """The larger side of a DEM's cell, in metres (degrees converted at the DEM's centre)."""
    import rasterio

    with rasterio.open(path) as src:
        dx, dy = abs(src.transform.a), abs(src.transform.e)
        if src.crs is not None and src.crs.is_geographic:
            lat = src.transform.f + src.transform.e * src.height / 2
            dx *= 111_320.0 * math.cos(math.radians(lat))
            dy *= 110_540.0
    return max(dx, dy)


def reach_box(mission: Mission) -> tuple[float, float, float, float]:
    """The ``(lon_min, lat_min, lon_max, lat_max)`` box a map of the mission needs: every
    point the target can reach by the end of the sortie (its top speed for the time since
    the sighting plus the endurance, beyond three sigma of the sighting) and every launch
    point, with a footprint (and 2 %) to spare."""
    seen, launch = mission.times()
    u = mission.uavs
    r = (mission.target.speed_kmh[1] / 3.6 * ((launch - seen).total_seconds()
                                             + max(a.endurance_min for a in u.fleet()) * 60.0)
         + 3.0 * mission.sighting.sigma_m + u.footprint) * 1.02
    lon, lat = mission.sighting.lonlat
    dlat = r / 110_540.0
    dlon = r / (111_320.0 * max(math.cos(math.radians(lat)), 1e-6))
    pad_lat = u.footprint / 110_540.0
    pad_lon = u.footprint / (111_320.0 * max(math.cos(math.radians(lat)), 1e-6))
    lons = [lon - dlon, lon + dlon, *(p[0] - pad_lon for p in u.launches),
            *(p[0] + pad_lon for p in u.launches)]
    lats = [lat - dlat, lat + dlat, *(p[1] - pad_lat for p in u.launches),
            *(p[1] + pad_lat for p in u.launches)]
    return (max(min(lons), -180.0), max(min(lats), -90.0), min(max(lons), 180.0),
            min(max(lats), 90.0))


def _from_layers(path: Path, cell: float, clip=None) -> FieldMap:
    from hmapsearch.terrain.build import build_terrain
    from hmapsearch.terrain.config import load_layers

    cfg = load_layers(path)
    dem = None
    if cfg.dem is not None:
        dem = cfg.path(cfg.dem.file)
        if dem.exists():
            res = dem_cell_m(dem)
            if cell < res * (1 - 1e-9):
                raise HmapsearchError(
                    f"uavs.footprint_m: the footprint ({cell:g} m) is smaller than a cell of "
                    f"the DEM ({dem.name}: {res:.1f} m); the map cannot be finer than its "
                    "elevation data: give a larger footprint or a finer DEM")
    cfg = dataclasses.replace(cfg, grid=dataclasses.replace(cfg.grid, cell=float(cell)))
    tm = build_terrain(cfg, clip, cell_key="uavs.footprint_m")
    return FieldMap(tm=tm, roads=tm.factors.get("roads", np.zeros(tm.shape)) > 0, dem=dem,
                    source=f"layers {path.name}")


def _placed(h: HospitabilityMap, origin: tuple[float, float], cell: float) -> TerrainMap:
    from pyproj import CRS, Transformer
    from rasterio.transform import from_origin

    from hmapsearch.terrain.build import utm_for

    crs = CRS.from_user_input(utm_for(*origin))
    x0, y0 = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(*origin)
    ny, nx = h.shape
    extent = (float(x0), float(y0), float(x0 + nx * cell), float(y0 + ny * cell))
    return TerrainMap(hmap=HospitabilityMap(values=h.values), crs=crs.to_wkt(),
                      transform=from_origin(x0, extent[3], cell, cell), cell=float(cell),
                      extent=extent, factors={"roads": h.values.copy()})


def _from_scenario(name: str, mission: Mission, cell: float) -> FieldMap:
    from hmapsearch.config import catalog
    from hmapsearch.config.assemble import build_map
    from hmapsearch.config.mapkinds import map_kind
    from hmapsearch.config.scenario import load_scenario

    path = catalog.resolve(name, mission.base_dir, what="map.scenario")
    sc = load_scenario(path).resolve()
    layers = map_kind(sc.map.kind).layers(sc.map, sc.base_dir)
    if layers is not None:
        return _from_layers(layers, cell, reach_box(mission))
    h = build_map(sc)
    return FieldMap(tm=_placed(h, mission.map.origin_lonlat, cell), roads=h.values > 0,
                    dem=None, source=f"{sc.map.kind} map of {path.stem}")


def field_map(mission: Mission) -> FieldMap:
    """The map of a mission, one cell a footprint, no larger than the target can reach by
    the end of the sortie (:func:`reach_box`, where the data extend that far); cut to the
    roads for ``motion = "road"``.

    Raises:
        HmapsearchError: bad layers, a footprint finer than the DEM, no road for a road target.
    """
    from hmapsearch.terrain import require_geo

    require_geo("hmapsearch plan")
    cell = mission.uavs.footprint
    if mission.map.layers is not None:
        fm = _from_layers(mission.path(mission.map.layers), cell, reach_box(mission))
    else:
        fm = _from_scenario(mission.map.scenario, mission, cell)
    if mission.target.motion == "road":
        if not fm.roads.any():
            raise HmapsearchError("target.motion = 'road', but the map has no road cell at a "
                                  f"{cell:g} m cell")
        h = np.where(fm.roads, fm.tm.hmap.values, 0.0)
        fm = dataclasses.replace(fm, tm=dataclasses.replace(
            fm.tm, hmap=HospitabilityMap(values=h)))
    return fm
