"""Generated layers files (``hmap build``, ``map.kind = "terrain"``, a mission's ``map.layers``):
one short straight road as GeoJSON (a few hundred metres, a small grid) and a layers TOML whose
documented keys are set to valid, edge or wrong values."""

from __future__ import annotations

import json

from hypothesis import strategies as st
from keyspace import base_type, bounds, layers_keys
from tomlgen import ODD_TEXT, WRONG, document, mixed, valid

ROAD_W, ROAD_E, ROAD_LAT = 25.000, 25.006, 61.000  # about 320 m of road
ROAD_LONLAT = ((ROAD_W + ROAD_E) / 2, ROAD_LAT)


def road_geojson(highway: str = "residential", coords=None) -> str:
    coords = coords or [[ROAD_W, ROAD_LAT], [ROAD_E, ROAD_LAT]]
    return json.dumps({"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"highway": highway},
        "geometry": {"type": "LineString", "coordinates": coords}}]})


@st.composite
def layers(draw, valid_only: bool = False) -> dict[str, str | bytes]:
    """``{file name: content}``: ``layers.toml`` and the files it names."""
    files: dict[str, str | bytes] = {}
    geo = draw(st.sampled_from(["ok", "ok", "ok", "class", "empty", "garbage", "point",
                                "far", "nan"]) if not valid_only else st.just("ok"))
    if geo == "garbage":
        files["road.geojson"] = draw(st.binary(max_size=40))
    elif geo == "empty":
        files["road.geojson"] = json.dumps({"type": "FeatureCollection", "features": []})
    elif geo == "class":
        files["road.geojson"] = road_geojson(draw(ODD_TEXT))
    elif geo == "point":
        files["road.geojson"] = road_geojson(coords=[[ROAD_W, ROAD_LAT], [ROAD_W, ROAD_LAT]])
    elif geo == "far":
        files["road.geojson"] = road_geojson(coords=[[-179.9, -89.0], [179.9, 89.0]])
    elif geo == "nan":
        files["road.geojson"] = road_geojson(coords=[[ROAD_W, ROAD_LAT], ["NaN", 1e400]])
    else:
        files["road.geojson"] = road_geojson()
    data: dict = {"grid": {"cell": 10.0, "margin": 100.0}, "roads": {"file": "road.geojson"},
                  "combine": {"offroad": False}}
    if not valid_only:
        keys = [k for k in layers_keys() if k.name != "file"]
        for key in draw(st.lists(st.sampled_from(keys), max_size=3,
                                 unique_by=lambda k: (k.section, k.name))):
            data.setdefault(key.section, {})
            if key.section != "grid" and key.section != "combine":
                data[key.section].setdefault("file", "road.geojson")
            data[key.section][key.name] = draw(_value(key))
        if draw(st.integers(0, 9)) == 0:
            data[draw(st.sampled_from(["grid", "roads", "nosuch"]))] = draw(WRONG)
    files["layers.toml"] = document(data)
    return files


def _value(key):
    t = base_type(key)
    if key.name == "extent":
        x = st.floats(-1e7, 1e7) | st.sampled_from([float("nan"), float("inf"), 0.0])
        return st.lists(x, min_size=4, max_size=4) | WRONG
    if key.name == "crs":
        return st.sampled_from(["auto", "EPSG:32635", "EPSG:4326", "EPSG:3857", "EPSG:0",
                                "+proj=longlat", "nonsense"]) | ODD_TEXT
    if t == "table":
        return st.dictionaries(st.sampled_from(["residential", "track", "10", "x"]),
                               mixed(_scalar_key(key)) | WRONG, max_size=2) | WRONG
    if key.name == "cell" and bounds(key)[0] is not None:
        return mixed(key)
    return mixed(key) if t != "str" else valid(key)


def _scalar_key(key):
    from keyspace import Key

    return Key(key.section, key.name, "float", 0.5, "number", lo=0)
