"""The layers file: which GIS files make a hospitability map, and how (TOML).

.. code-block:: toml

    [grid]
    crs = "auto"          # the UTM zone of the data's centre, or e.g. "EPSG:32635"
    cell = 10.0           # metres
    # extent = [xmin, ymin, xmax, ymax] in the grid CRS; default: the roads' bounds
    [roads]
    file = "town.osm.pbf" # or .geojson / .gpkg / .shp with a class field
    [landcover]
    file = "town.osm.pbf" # OSM landuse/natural polygons, or a class GeoTIFF
    [dem]
    file = "dem.tif"
    [water]
    file = "town.osm.pbf"

The combination rule: off the roads ``H = offroad_scale · w_slope · w_landcover`` (the product
of the factor weights present); on a road ``H`` is the road class's weight; water is a barrier,
``H = 0``, except under a road (a bridge) when ``bridges = true``. Every weight table below is a
parameter; the defaults and their sources are written next to them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hmapsearch.common.validate import boolean, load_toml, number
from hmapsearch.errors import HmapsearchError

# Road classes (OSM ``highway`` values, the classes of https://wiki.openstreetmap.org/wiki/Key:highway).
# Weights: ours, falling with the class in that hierarchy (a faster road is more hospitable to a
# vehicle target). Widths in metres: ours, typical paved width for the class (lanes x ~3.5 m plus
# shoulders), rounded; small roads are still given at least one 10 m cell by rasterising.
ROAD_WEIGHTS = {
    "motorway": 1.0, "motorway_link": 0.9, "trunk": 1.0, "trunk_link": 0.9,
    "primary": 1.0, "primary_link": 0.9, "secondary": 0.9, "secondary_link": 0.85,
    "tertiary": 0.8, "tertiary_link": 0.75, "unclassified": 0.7, "residential": 0.7,
    "living_street": 0.5, "service": 0.5, "track": 0.4, "road": 0.6,
}
ROAD_WIDTHS = {
    "motorway": 25.0, "motorway_link": 10.0, "trunk": 20.0, "trunk_link": 10.0,
    "primary": 15.0, "primary_link": 8.0, "secondary": 12.0, "secondary_link": 8.0,
    "tertiary": 10.0, "tertiary_link": 7.0, "unclassified": 7.0, "residential": 7.0,
    "living_street": 6.0, "service": 5.0, "track": 4.0, "road": 7.0,
}
# Land cover weights. Keys are OSM ``landuse``/``natural`` values (for OSM polygons) or class
# codes of a raster. The numeric keys are the ESA WorldCover 2021 classes (product user manual
# v2.0: 10 tree cover, 20 shrubland, 30 grassland, 40 cropland, 50 built-up, 60 bare/sparse,
# 70 snow/ice, 80 water, 90 wetland, 95 mangroves, 100 moss/lichen). Weights: ours, ordered as
# off-road trafficability (open dry ground best, forest and wetland worst).
LANDCOVER_WEIGHTS = {
    "10": 0.3, "20": 0.5, "30": 0.8, "40": 0.6, "50": 0.7, "60": 0.8, "70": 0.1,
    "80": 0.0, "90": 0.1, "95": 0.05, "100": 0.5,
    "residential": 0.7, "commercial": 0.7, "retail": 0.7, "industrial": 0.7,
    "farmland": 0.6, "farmyard": 0.6, "meadow": 0.8, "grass": 0.8, "greenhouse_horticulture": 0.3,
    "orchard": 0.5, "vineyard": 0.4, "forest": 0.3, "wood": 0.3, "scrub": 0.5, "heath": 0.6,
    "wetland": 0.1, "water": 0.0, "reservoir": 0.0, "basin": 0.0, "cemetery": 0.4,
    "construction": 0.5, "brownfield": 0.6, "quarry": 0.3, "railway": 0.3,
}

#: The largest grid cell (m): a coarser one makes a map of a few cells, too coarse to search.
MAX_CELL_M = 100_000.0
#: The largest margin around a default extent (m): a UTM zone is about 670 km wide, and its
#: metres are true only within it.
MAX_MARGIN_M = 1_000_000.0


@dataclass(frozen=True, kw_only=True, slots=True)
class GridSpec:
    """The target grid: ``crs`` (``auto``: the UTM zone of the data's centre), ``cell`` size in
    metres, ``extent`` ``[xmin, ymin, xmax, ymax]`` in that CRS (default: the roads' bounds, or
    the first layer's) and a ``margin`` in metres added around a default extent."""

    crs: str = "auto"
    cell: float = 10.0
    extent: tuple[float, float, float, float] | None = None
    margin: float = 0.0


@dataclass(frozen=True, kw_only=True, slots=True)
class RoadsSpec:
    file: str
    class_field: str = "highway"
    weights: dict[str, float] = field(default_factory=lambda: dict(ROAD_WEIGHTS))
    widths: dict[str, float] = field(default_factory=lambda: dict(ROAD_WIDTHS))
    default_weight: float = 0.6
    default_width: float = 7.0


@dataclass(frozen=True, kw_only=True, slots=True)
class LandcoverSpec:
    file: str
    weights: dict[str, float] = field(default_factory=lambda: dict(LANDCOVER_WEIGHTS))
    default: float = 0.7  # ours: land with no class given, taken as open ground


@dataclass(frozen=True, kw_only=True, slots=True)
class DemSpec:
    """Slope weight ``max(0, 1 - slope / slope_max)``; ``slope_max`` default 30° (ours: a
    common off-road vehicle gradeability limit)."""

    file: str
    slope_max: float = 30.0


@dataclass(frozen=True, kw_only=True, slots=True)
class WaterSpec:
    file: str
    bridges: bool = True


@dataclass(frozen=True, kw_only=True, slots=True)
class LayersConfig:
    grid: GridSpec
    roads: RoadsSpec | None = None
    landcover: LandcoverSpec | None = None
    dem: DemSpec | None = None
    water: WaterSpec | None = None
    offroad: bool = True
    offroad_scale: float = 0.2  # ours: off-road at most a fifth of the best road
    base_dir: str = "."

    def path(self, name: str) -> Path:
        p = Path(name)
        return p if p.is_absolute() else Path(self.base_dir) / p


def _table(data: dict[str, Any], key: str, known: tuple[str, ...]) -> dict[str, Any] | None:
    t = data.get(key)
    if t is None:
        return None
    if not isinstance(t, dict):
        raise HmapsearchError(f"[{key}] must be a table, got {t!r}")
    for k in t:
        if k not in known:
            raise HmapsearchError(f"{key}: unknown key {k!r}; known: {', '.join(known)}")
    if key != "grid" and not isinstance(t.get("file"), str):
        raise HmapsearchError(f"{key}.file must name a file, got {t.get('file')!r}")
    return t


def _weights(t: dict[str, Any], key: str, name: str, base: dict[str, float]) -> dict[str, float]:
    table = t.get(key, {})
    if not isinstance(table, dict):
        raise HmapsearchError(f"{name}.{key} must be a table of class = weight, got {table!r}")
    out = dict(base)
    for k, v in table.items():
        out[str(k)] = number(v, f"{name}.{key}.{k}", lo=0)
    return out


def layers_from_dict(data: dict[str, Any], base_dir: str = ".") -> LayersConfig:
    top = ("grid", "roads", "landcover", "dem", "water", "combine")
    for k in data:
        if k not in top:
            raise HmapsearchError(f"layers: unknown key {k!r}; known: {', '.join(top)}")
    g = _table(data, "grid", ("crs", "cell", "extent", "margin")) or {}
    extent = g.get("extent")
    if extent is not None:
        if not (isinstance(extent, list) and len(extent) == 4):
            raise HmapsearchError(f"grid.extent must be [xmin, ymin, xmax, ymax], got {extent!r}")
        extent = tuple(number(v, f"grid.extent[{i}]") for i, v in enumerate(extent))
        if not (extent[0] < extent[2] and extent[1] < extent[3]):
            raise HmapsearchError(f"grid.extent must have xmin < xmax and ymin < ymax: {extent!r}")
    crs = g.get("crs", "auto")
    if not isinstance(crs, str):
        raise HmapsearchError(f"grid.crs must be a string such as 'EPSG:32635', got {crs!r}")
    grid = GridSpec(crs=crs, cell=number(g.get("cell", 10.0), "grid.cell", lo=0, lo_open=True,
                                         hi=MAX_CELL_M),
                    extent=extent, margin=number(g.get("margin", 0.0), "grid.margin", lo=0,
                                                 hi=MAX_MARGIN_M))
    roads = landcover = dem = water = None
    if (t := _table(data, "roads", ("file", "class_field", "weights", "widths",
                                    "default_weight", "default_width"))) is not None:
        roads = RoadsSpec(file=t["file"], class_field=str(t.get("class_field", "highway")),
                          weights=_weights(t, "weights", "roads", ROAD_WEIGHTS),
                          widths=_weights(t, "widths", "roads", ROAD_WIDTHS),
                          default_weight=number(t.get("default_weight", 0.6),
                                              "roads.default_weight", lo=0),
                          default_width=number(t.get("default_width", 7.0),
                                             "roads.default_width", lo=0, lo_open=True))
    if (t := _table(data, "landcover", ("file", "weights", "default"))) is not None:
        landcover = LandcoverSpec(file=t["file"],
                                  weights=_weights(t, "weights", "landcover", LANDCOVER_WEIGHTS),
                                  default=number(t.get("default", 0.7), "landcover.default", lo=0))
    if (t := _table(data, "dem", ("file", "slope_max"))) is not None:
        dem = DemSpec(file=t["file"], slope_max=number(t.get("slope_max", 30.0), "dem.slope_max",
                                                     lo=0, lo_open=True, hi=90))
    if (t := _table(data, "water", ("file", "bridges"))) is not None:
        water = WaterSpec(file=t["file"], bridges=boolean(t.get("bridges", True), "water.bridges"))
    c = data.get("combine", {})
    if not isinstance(c, dict):
        raise HmapsearchError(f"[combine] must be a table, got {c!r}")
    for k in c:
        if k not in ("offroad", "offroad_scale"):
            raise HmapsearchError(f"combine: unknown key {k!r}; known: offroad, offroad_scale")
    if roads is None and landcover is None and dem is None:
        raise HmapsearchError("layers: give at least one of [roads], [landcover], [dem]")
    return LayersConfig(grid=grid, roads=roads, landcover=landcover, dem=dem, water=water,
                        offroad=boolean(c.get("offroad", True), "combine.offroad"),
                        offroad_scale=number(c.get("offroad_scale", 0.2), "combine.offroad_scale",
                                           lo=0, hi=1),
                        base_dir=base_dir)


def load_layers(path: str | Path) -> LayersConfig:
    """Load a layers TOML file (paths in it are relative to the file)."""
    return load_toml(path, "layers", layers_from_dict)
