"""Read the layers, bring them onto one metric grid, and combine them into ``H``."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.hmap import HospitabilityMap
from hmapsearch.terrain import require_geo
from hmapsearch.terrain.config import LayersConfig
from hmapsearch.terrain.slope import slope_degrees


@dataclass(frozen=True, kw_only=True)
class TerrainMap:
    """A hospitability map on a georeferenced grid.

    ``hmap`` is indexed like every map of the package, row 0 at the south edge, in unit cells;
    ``transform`` and ``crs`` place the grid (north-up, as rasters are stored).

    Attributes:
        hmap: The map.
        crs: The grid's CRS as WKT.
        transform: The north-up affine transform of the grid (``rasterio.Affine``).
        cell: Cell size in metres.
        extent: ``(xmin, ymin, xmax, ymax)`` in the grid CRS.
        factors: The factor layers (same orientation as ``hmap``): ``slope_deg``,
            ``w_slope``, ``w_landcover``, ``roads`` (road weight, 0 off the roads), ``water``.
        seconds: How long building took.
    """

    hmap: HospitabilityMap
    crs: str
    transform: object
    cell: float
    extent: tuple[float, float, float, float]
    factors: dict[str, np.ndarray] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def shape(self) -> tuple[int, int]:
        return self.hmap.shape

    def to_raster(self, arr: np.ndarray) -> np.ndarray:
        """South-up (package) array to north-up (raster) order; works on a stack too."""
        return np.asarray(arr)[..., ::-1, :]

    def xy_to_cell(self, x: float, y: float) -> tuple[float, float]:
        """Grid-CRS ``(x, y)`` to continuous cell coordinates ``(col, row)`` from the SW corner."""
        return ((x - self.extent[0]) / self.cell, (y - self.extent[1]) / self.cell)

    def cell_to_xy(self, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Continuous cell coordinates to grid-CRS ``(x, y)``."""
        return (self.extent[0] + np.asarray(col) * self.cell,
                self.extent[1] + np.asarray(row) * self.cell)

    def lonlat_to_cell(self, lon: float, lat: float) -> tuple[float, float]:
        from pyproj import Transformer

        t = Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)
        x, y = t.transform(lon, lat)
        return self.xy_to_cell(x, y)

    def cell_to_lonlat(self, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from pyproj import Transformer

        x, y = self.cell_to_xy(col, row)
        t = Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)
        return t.transform(x, y)


# ---------------------------------------------------------------------------- readers
def _is_pbf(path: Path) -> bool:
    return path.name.endswith(".osm.pbf") or path.suffix == ".pbf"


def _exists(path: Path, what: str) -> None:
    if not path.exists():
        raise HmapsearchError(f"{what}.file {str(path)!r}: no such file")


def read_vector(path: Path, what: str):
    """A GeoDataFrame from GeoJSON, GeoPackage, Shapefile (pyogrio) or an OSM ``.osm.pbf``.

    For OSM, ``what`` picks the features: ``roads`` (the driving network, ``highway`` class),
    ``landcover`` (``landuse`` and ``natural`` polygons, in a ``class`` column) or ``water``.
    """
    import geopandas as gpd

    _exists(path, what)
    if _is_pbf(path):
        return _read_osm(path, what)
    try:
        gdf = gpd.read_file(path)
    except Exception as exc:
        raise HmapsearchError(f"{what}.file {str(path)!r}: not a readable vector file: "
                              f"{str(exc).splitlines()[0]}") from None
    if gdf.crs is None:
        raise HmapsearchError(f"{what}.file {str(path)!r} has no CRS: give the file one "
                              "(GeoJSON is WGS 84 by definition; check the .prj of a Shapefile)")
    gdf = gdf[gdf.geometry.notna() & ~gdf.geometry.is_empty]
    if gdf.empty:
        raise HmapsearchError(f"{what}.file {str(path)!r} holds no geometry")
    return gdf


def _read_osm(path: Path, what: str):
    import geopandas as gpd
    import pandas as pd

    try:
        from pyrosm import OSM
    except ImportError:
        raise HmapsearchError("reading .osm.pbf needs pyrosm: pip install 'hmapsearch[geo]'"
                              ) from None
    try:
        osm = OSM(str(path))
        if what == "roads":
            gdf = osm.get_network(network_type="driving")
        elif what == "landcover":
            parts = []
            lu = osm.get_landuse()
            if lu is not None and not lu.empty:
                parts.append(gpd.GeoDataFrame({"class": lu["landuse"].astype(str)},
                                              geometry=lu.geometry, crs=lu.crs))
            nat = osm.get_natural()
            if nat is not None and not nat.empty:
                parts.append(gpd.GeoDataFrame({"class": nat["natural"].astype(str)},
                                              geometry=nat.geometry, crs=nat.crs))
            gdf = (gpd.GeoDataFrame(pd.concat(parts, ignore_index=True), crs=parts[0].crs)
                   if parts else None)
        else:
            gdf = osm.get_data_by_custom_criteria(
                custom_filter={"natural": ["water"], "waterway": True,
                               "landuse": ["reservoir", "basin"]},
                filter_type="keep", keep_nodes=False)
    except Exception as exc:
        raise HmapsearchError(f"{what}.file {str(path)!r}: not a readable OSM extract: "
                              f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                              ) from None
    if gdf is None or gdf.empty:
        if what == "water":
            return None
        raise HmapsearchError(f"{what}.file {str(path)!r}: the extract holds no {what}")
    if gdf.crs is None:
        gdf = gdf.set_crs("EPSG:4326")
    return gdf[gdf.geometry.notna() & ~gdf.geometry.is_empty]


@dataclass(frozen=True, kw_only=True)
class RasterFile:
    """A raster layer before its pixels are read: where it lies, and how big it is."""

    path: Path
    what: str
    transform: object
    crs: object
    nodata: float | None
    shape: tuple[int, int]


def read_raster(path: Path, what: str) -> RasterFile:
    """The georeferencing and size of band 1 of a raster file (no pixels are read yet: only
    the window the grid needs is, by :func:`read_window`)."""
    import rasterio
    from rasterio.errors import RasterioIOError

    _exists(path, what)
    try:
        with rasterio.open(path) as src:
            info = RasterFile(path=path, what=what, transform=src.transform, crs=src.crs,
                              nodata=src.nodata, shape=(src.height, src.width))
    except RasterioIOError as exc:
        raise HmapsearchError(f"{what}.file {str(path)!r}: not a raster: "
                              f"{str(exc).splitlines()[0]}") from None
    if info.crs is None:
        raise HmapsearchError(f"{what}.file {str(path)!r}: the raster has no CRS")
    return info


#: Raster cells read beyond the grid on each side: slopes there are central differences and
#: the resampling kernels are whole.
WINDOW_PAD = 8


def read_window(r: RasterFile, crs, extent) -> tuple[np.ndarray, object, object, float | None]:
    """``(array, transform, crs, nodata)`` of the part of a raster that covers ``extent``
    (in ``crs``) and :data:`WINDOW_PAD` cells around it; nodata as NaN.

    Raises:
        HmapsearchError: the window would not fit in memory.
    """
    import rasterio
    from rasterio.windows import Window

    from hmapsearch.common import guards

    b = _bounds_in(extent, crs, r.crs)
    inv = ~r.transform
    corners = [inv * (x, y) for x in (b[0], b[2]) for y in (b[1], b[3])]
    h, w = r.shape
    c0 = max(math.floor(min(c for c, _ in corners)) - WINDOW_PAD, 0)
    c1 = min(math.ceil(max(c for c, _ in corners)) + WINDOW_PAD, w)
    r0 = max(math.floor(min(q for _, q in corners)) - WINDOW_PAD, 0)
    r1 = min(math.ceil(max(q for _, q in corners)) + WINDOW_PAD, h)
    if c1 <= c0 or r1 <= r0:  # pragma: no cover - the overlap was checked with the grid
        c0, c1, r0, r1 = 0, w, 0, h
    guards.check_raster(r1 - r0, c1 - c0, f"{r.what}.file {r.path.name!r}")
    window = Window(c0, r0, c1 - c0, r1 - r0)
    with rasterio.open(r.path) as src:
        arr = src.read(1, window=window).astype(np.float64)
        transform = src.window_transform(window)
    if r.nodata is not None:
        arr[arr == r.nodata] = np.nan
    return arr, transform, r.crs, r.nodata


# ---------------------------------------------------------------------------- the grid
def utm_for(lon: float, lat: float) -> str:
    zone = math.floor((lon + 180.0) / 6.0) + 1
    return f"EPSG:{32600 + zone if lat >= 0 else 32700 + zone}"


def _bounds_in(bounds, src_crs, dst_crs) -> tuple[float, float, float, float]:
    from rasterio.warp import transform_bounds

    return tuple(transform_bounds(src_crs, dst_crs, *bounds, densify_pts=21))


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _layer_bounds(cfg: LayersConfig, loaded: dict) -> list[tuple[str, Path, tuple, object]]:
    out = []
    for what in ("roads", "landcover", "dem", "water"):
        item = loaded.get(what)
        if item is None:
            continue
        kind, data = item
        path = cfg.path(getattr(cfg, what).file)
        if kind == "vector":
            out.append((what, path, tuple(data.total_bounds), data.crs))
        else:
            from rasterio.transform import array_bounds

            west, south, east, north = array_bounds(*data.shape, data.transform)
            out.append((what, path, (west, south, east, north), data.crs))
    return out


def _finite(extent: tuple, cfg: LayersConfig, crs: str) -> None:
    """Refuse an extent whose corners or sides are not finite numbers of metres."""
    if all(math.isfinite(v) for v in (*extent, extent[2] - extent[0], extent[3] - extent[1])):
        return
    what = (f"grid.extent {list(cfg.grid.extent)!r}" if cfg.grid.extent is not None else
            f"the layers' bounds in {crs} with grid.margin = {cfg.grid.margin:g}")
    raise HmapsearchError(f"{what}: the grid's extent {list(extent)!r} is not a finite "
                          "number of metres across: give a smaller grid.extent")


def _make_grid(cfg: LayersConfig, loaded: dict, clip=None, cell_key: str = "grid.cell"):
    from rasterio.transform import from_origin

    bounds = _layer_bounds(cfg, loaded)
    first = bounds[0]
    crs = cfg.grid.crs
    if crs == "auto":
        b = _bounds_in(first[2], first[3], "EPSG:4326")
        crs = utm_for((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)
    try:
        from pyproj import CRS

        crs_obj = CRS.from_user_input(crs)
    except Exception:
        raise HmapsearchError(f"grid.crs {crs!r}: not a CRS pyproj knows") from None
    if crs_obj.is_geographic:
        raise HmapsearchError(f"grid.crs {crs!r} is geographic: the grid needs a metric CRS "
                              "(for example a UTM zone, or 'auto')")
    if cfg.grid.extent is not None:
        extent = cfg.grid.extent
    else:
        e = _bounds_in(first[2], first[3], crs_obj)
        m = cfg.grid.margin
        extent = (e[0] - m, e[1] - m, e[2] + m, e[3] + m)
    if clip is not None:  # a (lon, lat) box the map need not exceed (a target's reach)
        c = _bounds_in(clip, "EPSG:4326", crs_obj)
        if _overlap(c, extent):
            extent = (max(extent[0], c[0]), max(extent[1], c[1]), min(extent[2], c[2]),
                      min(extent[3], c[3]))
    for what, path, b, bcrs in bounds:
        if not _overlap(_bounds_in(b, bcrs, crs_obj), extent):
            raise HmapsearchError(f"{what}.file {str(path)!r} does not overlap the grid's extent "
                                  f"{[round(v, 1) for v in extent]} ({crs}): the layers do not "
                                  "overlap")
    _finite(extent, cfg, crs)
    cell = cfg.grid.cell
    nx = max(math.ceil((extent[2] - extent[0]) / cell), 2)
    ny = max(math.ceil((extent[3] - extent[1]) / cell), 2)
    from hmapsearch.common import guards

    guards.check_grid(ny, nx, f"{cell_key} = {cell:g} over an extent of "
                      f"{extent[2] - extent[0]:.6g} x {extent[3] - extent[1]:.6g} (grid CRS)")
    extent = (extent[0], extent[1], extent[0] + nx * cell, extent[1] + ny * cell)
    transform = from_origin(extent[0], extent[3], cell, cell)
    return crs_obj, transform, extent, (ny, nx)


# ---------------------------------------------------------------------------- factors
def _rasterize(shapes, shape, transform, fill=0.0, all_touched=False) -> np.ndarray:
    from rasterio.features import rasterize

    shapes = list(shapes)
    if not shapes:
        return np.full(shape, fill)
    return rasterize(shapes, out_shape=shape, transform=transform, fill=fill,
                     all_touched=all_touched, dtype="float64")


def _class_value(v) -> str:
    if isinstance(v, (list, tuple)):
        v = v[0] if v else ""
    return "" if v is None else str(v)


def _roads_layer(cfg, gdf, crs, transform, shape) -> np.ndarray:
    spec = cfg.roads
    if spec.class_field not in gdf.columns:
        raise HmapsearchError(f"roads.file {str(cfg.path(spec.file))!r} has no "
                              f"{spec.class_field!r} field (roads.class_field); fields: "
                              f"{', '.join(c for c in gdf.columns if c != 'geometry')}")
    g = gdf.to_crs(crs)
    cls = [_class_value(v) for v in g[spec.class_field]]
    weights = np.array([spec.weights.get(c, spec.default_weight) for c in cls])
    widths = np.array([spec.widths.get(c, spec.default_width) for c in cls])
    geoms = g.geometry.buffer(widths / 2.0, cap_style="round")
    order = np.argsort(weights, kind="stable")  # the best road wins a shared cell
    return _rasterize(((geoms.iloc[i], weights[i]) for i in order if weights[i] > 0), shape,
                      transform, all_touched=True)


def _landcover_layer(cfg, item, crs, transform, shape, extent) -> np.ndarray:
    spec = cfg.landcover
    kind, data = item
    if kind == "vector":
        col = "class" if "class" in data.columns else None
        if col is None:
            raise HmapsearchError(f"landcover.file {str(cfg.path(spec.file))!r} needs a 'class' "
                                  "field with the land cover class of each polygon")
        g = data.to_crs(crs)
        g = g[g.geom_type.isin(["Polygon", "MultiPolygon"])]
        w = [spec.weights.get(_class_value(c), spec.default) for c in g[col]]
        return _rasterize(zip(g.geometry, w, strict=True), shape, transform, fill=spec.default)
    from rasterio.enums import Resampling

    codes = _warp(read_window(data, crs, extent), crs, transform, shape, Resampling.nearest)
    out = np.full(shape, spec.default)
    ok = np.isfinite(codes)
    lut = {int(float(k)): v for k, v in spec.weights.items() if _is_number(k)}
    for code in np.unique(codes[ok]):
        out[codes == code] = lut.get(int(code), spec.default)
    return out


def _is_number(k: str) -> bool:
    try:
        float(k)
    except ValueError:
        return False
    return True


def _warp(data, crs, transform, shape, resampling) -> np.ndarray:
    from rasterio.warp import reproject

    arr, src_transform, src_crs, _ = data
    dst = np.full(shape, np.nan)
    reproject(source=arr, destination=dst, src_transform=src_transform, src_crs=src_crs,
              dst_transform=transform, dst_crs=crs, resampling=resampling,
              src_nodata=np.nan, dst_nodata=np.nan)
    return dst


def _dem_layer(cfg, data, crs, transform, shape, extent) -> np.ndarray:
    from rasterio.enums import Resampling

    arr, src_transform, src_crs, nodata = read_window(data, crs, extent)
    slope = slope_degrees(arr, src_transform, src_crs)
    return _warp((slope, src_transform, src_crs, nodata), crs, transform, shape,
                 Resampling.bilinear)


def _water_layer(gdf, crs, transform, shape) -> np.ndarray:
    g = gdf.to_crs(crs)
    lines = g.geom_type.isin(["LineString", "MultiLineString"])
    geoms = list(g.geometry[~lines]) + list(g.geometry[lines].buffer(3.0))
    return _rasterize(((geom, 1.0) for geom in geoms), shape, transform) > 0


# ---------------------------------------------------------------------------- build
def build_terrain(cfg: LayersConfig, clip=None, cell_key: str = "grid.cell") -> TerrainMap:
    """Build the hospitability map of a layers configuration (see :mod:`.config`), over
    the grid's extent, cut to the ``(lon_min, lat_min, lon_max, lat_max)`` box ``clip``;
    ``cell_key`` names the grid's cell in messages (a mission's ``uavs.footprint_m``).

    Raises:
        HmapsearchError: a file that is missing, not a raster or vector, without a CRS, or
            outside the grid; a map with no hospitable cell.
    """
    require_geo("building a map from GIS layers")
    t0 = time.perf_counter()
    loaded: dict[str, tuple[str, object]] = {}
    if cfg.roads is not None:
        loaded["roads"] = ("vector", read_vector(cfg.path(cfg.roads.file), "roads"))
    if cfg.landcover is not None:
        p = cfg.path(cfg.landcover.file)
        if p.suffix.lower() in (".tif", ".tiff", ".vrt", ".img"):
            loaded["landcover"] = ("raster", read_raster(p, "landcover"))
        else:
            loaded["landcover"] = ("vector", read_vector(p, "landcover"))
    if cfg.dem is not None:
        loaded["dem"] = ("raster", read_raster(cfg.path(cfg.dem.file), "dem"))
    if cfg.water is not None:
        w = read_vector(cfg.path(cfg.water.file), "water")
        if w is not None:
            loaded["water"] = ("vector", w)
    crs, transform, extent, shape = _make_grid(cfg, loaded, clip, cell_key)
    factors: dict[str, np.ndarray] = {}
    off = np.full(shape, cfg.offroad_scale if cfg.offroad else 0.0)
    if "dem" in loaded:
        slope = _dem_layer(cfg, loaded["dem"][1], crs, transform, shape, extent)
        w_slope = np.where(np.isfinite(slope), np.clip(1.0 - slope / cfg.dem.slope_max, 0, 1),
                           1.0)  # cells the DEM does not cover: no slope penalty
        factors["slope_deg"] = slope
        factors["w_slope"] = w_slope
        off = off * w_slope
    if "landcover" in loaded:
        w_lc = _landcover_layer(cfg, loaded["landcover"], crs, transform, shape, extent)
        factors["w_landcover"] = w_lc
        off = off * w_lc
    h = off.copy()
    roads = np.zeros(shape)
    if "roads" in loaded:
        roads = _roads_layer(cfg, loaded["roads"][1], crs, transform, shape)
        h = np.where(roads > 0, roads, h)
    factors["roads"] = roads
    water = np.zeros(shape, dtype=bool)
    if "water" in loaded:
        water = _water_layer(loaded["water"][1], crs, transform, shape)
        keep = (roads > 0) if cfg.water.bridges else np.zeros(shape, dtype=bool)
        h = np.where(water & ~keep, 0.0, h)
    factors["water"] = water.astype(float)
    # rasters are north-up; the package's maps have row 0 at the south edge
    h = h[::-1].copy()
    factors = {k: v[::-1].copy() for k, v in factors.items()}
    if not np.isfinite(h).all():
        h = np.nan_to_num(h, nan=0.0)
    hm = HospitabilityMap(values=h)
    return TerrainMap(hmap=hm, crs=crs.to_wkt(), transform=transform, cell=float(cfg.grid.cell),
                      extent=tuple(float(v) for v in extent), factors=factors,
                      seconds=time.perf_counter() - t0)


_CACHE: dict[tuple[str, float], TerrainMap] = {}


def build_terrain_file(path: str | Path) -> TerrainMap:
    """:func:`build_terrain` of a layers file, cached by path and modification time."""
    from hmapsearch.terrain.config import load_layers

    path = Path(path).resolve()
    if not path.exists():
        raise HmapsearchError(f"map.layers {str(path)!r}: no such file")
    key = (str(path), path.stat().st_mtime)
    tm = _CACHE.get(key)
    if tm is None:
        tm = build_terrain(load_layers(path))
        _CACHE.clear()
        _CACHE[key] = tm
    return tm
