"""Generated scenario files: a small valid base (a synthetic map of at most 24 cells, at most 40
steps) with a few documented keys set to valid, edge or wrong values, sometimes a key of another
map kind, an unknown key, variants or a sweep; ``array`` maps with a generated ``.npy`` and
``terrain`` maps with a generated layers file."""

from __future__ import annotations

import io

import numpy as np
from hypothesis import strategies as st
from keyspace import COST_CAPS, Key, kind_only, scenario_keys
from tomlgen import ODD_TEXT, TEXT, WRONG, document, edge, mixed, valid

SMALL_N = st.integers(5, int(COST_CAPS["map.n"]))


def planner_names() -> list[str]:
    from hmapsearch.planners.registry import planner_names as names

    return names()


def _list_value(key: Key, n: int) -> st.SearchStrategy:
    """The keys whose values are lists of records (starts, static targets, prior peaks,
    planner parameters)."""
    cell = st.integers(0, n - 1) | st.sampled_from([-1, n, 2**40])
    coord = st.floats(0, n) | st.sampled_from([-1.0, float(n) * 10, float("nan")])
    if key.dotted == "vehicles.starts":
        start = st.lists(cell, min_size=3, max_size=3) | st.lists(cell, max_size=4)
        return st.lists(start, min_size=1, max_size=5) | WRONG
    if key.dotted == "target.static":
        return st.lists(st.lists(coord, min_size=2, max_size=2), max_size=3) | WRONG
    if key.dotted == "target.prior":
        peak = st.fixed_dictionaries({"x": coord, "y": coord},
                                     optional={"c": coord, "v": coord, "w": coord})
        return st.lists(peak, max_size=3) | WRONG
    if key.dotted == "planner.params":
        return st.dictionaries(st.sampled_from(["lookahead", "beam_width", "map", "seed",
                                                "flat_tol", "x", ""]), WRONG, max_size=2)
    if key.dotted == "density.last_known":
        return st.lists(coord, min_size=2, max_size=2) | WRONG
    return mixed(key)


@st.composite
def key_value(draw, key: Key, n: int):
    if key.dotted == "planner.name":
        return draw(st.sampled_from(planner_names()) | edge(key) | WRONG)
    if key.dotted == "planner.module":
        return draw(st.sampled_from(["mine.py", "os", "../x.py", "@ROOT@/m.py"]) | ODD_TEXT)
    if key.dotted in ("map.file", "map.layers"):
        return draw(st.sampled_from(["h.npy", "layers.toml", "missing.npy", "../h.npy"])
                    | ODD_TEXT)
    if key.dotted in ("vehicles.starts", "target.static", "target.prior", "planner.params",
                      "density.last_known"):
        return draw(_list_value(key, n))
    if key.dotted == "run.snapshots":
        return draw(st.lists(st.integers(0, 45) | edge(key), max_size=4) | WRONG)
    return draw(mixed(key))


@st.composite
def scenario(draw, kinds=("cross", "three_roads", "cross", "three_roads", "array",
                          "terrain")):
    """``(data, files)``: a scenario's TOML data and the other files it needs."""
    kind = draw(st.sampled_from(kinds))
    n = draw(SMALL_N)
    data: dict = {"name": draw(st.sampled_from(["fz"]) | TEXT), "map": {"kind": kind},
                  "run": {"max_steps": draw(st.integers(1, int(COST_CAPS["run.max_steps"]))),
                          "snapshots": [2, 4]}}
    files: dict[str, bytes | str] = {}
    if kind in ("cross", "three_roads"):
        data["map"]["n"] = n
    elif kind == "array":
        data["map"]["file"] = "h.npy"
        files["h.npy"] = draw(npy_file(n))
    else:
        from layersgen import ROAD_LONLAT

        data["map"]["layers"] = "layers.toml"
        files.update(draw(st.sampled_from([True, True, False]).flatmap(layers_files)))
        data["map"]["last_known_lonlat"] = list(ROAD_LONLAT)
    if draw(st.booleans()):
        data["density"] = {"model": "particles", "particles": draw(st.integers(1, 300))}
    only = kind_only()
    keys = scenario_keys()
    for key in draw(st.lists(st.sampled_from(keys), max_size=6, unique_by=lambda k: k.dotted)):
        kinds_ok = only.get(key.dotted)
        if kinds_ok and kind not in kinds_ok and draw(st.integers(0, 3)) > 0:
            continue  # mostly keys this kind reads; sometimes one it refuses
        data.setdefault(key.section, {})[key.name] = draw(key_value(key, n))
    extra = draw(st.integers(0, 20))
    if extra == 0:
        data.setdefault(draw(st.sampled_from(["map", "run", "nosuch"])), {})["nosuch"] = 1
    elif extra == 1:
        data["variants"] = draw(st.lists(variant(n), min_size=1, max_size=2))
    elif extra == 2:
        key = draw(st.sampled_from([k for k in scenario_keys() if k.section != "map"]))
        data["sweep"] = {key.dotted: draw(st.lists(key_value(key, n), min_size=1,
                                                   max_size=3))}
    elif extra == 3:
        data[draw(st.sampled_from(["map", "run", "variants", "sweep"]))] = draw(WRONG)
    return data, files


@st.composite
def variant(draw, n: int):
    v: dict = {"name": draw(st.sampled_from(["v1", "v2"]) | TEXT)}
    if draw(st.booleans()):
        v["planner"] = draw(st.sampled_from(planner_names()) | TEXT)
    if draw(st.booleans()):
        v["converging"] = draw(st.integers(-1, 5))
    if draw(st.booleans()):
        key = draw(st.sampled_from([k for k in scenario_keys() if k.section != "map"]))
        v["set"] = {key.dotted: draw(key_value(key, n))}
    return v


@st.composite
def npy_file(draw, n: int) -> bytes:
    """A hospitability array: mostly a valid ``n x n`` map in ``[0, 1]``, sometimes NaN,
    negative, all zero, the wrong shape or dtype, or not an array at all."""
    how = draw(st.sampled_from(["ok", "ok", "ok", "nan", "neg", "zero", "1d", "3d", "int",
                                "bool", "big", "tiny", "garbage"]))
    if how == "garbage":
        return draw(st.binary(max_size=64))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    a = rng.random((n, n))
    a[a < 0.3] = 0.0
    if how == "nan":
        a[0, 0] = np.nan
    elif how == "neg":
        a[1, 1] = -1.0
    elif how == "zero":
        a[:] = 0.0
    elif how == "1d":
        a = a.ravel()
    elif how == "3d":
        a = a[None]
    elif how == "int":
        a = (a > 0.5).astype(np.int64)
    elif how == "bool":
        a = a > 0.5
    elif how == "big":
        a = a * 1e308
    elif how == "tiny":
        a = a[:2, :2]
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def layers_files(valid_layers: bool):
    from layersgen import layers

    return layers(valid_only=valid_layers)


def scenario_text(data: dict) -> str:
    return document(data)


__all__ = ["scenario", "scenario_text", "valid"]
