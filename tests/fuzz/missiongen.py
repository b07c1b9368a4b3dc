"""Generated mission files (``hmapsearch plan``): a small valid sortie (a 12-cell scenario map on
the globe, or the short road of :mod:`layersgen`; a few minutes of flight) with a few documented
keys set to valid, edge or wrong values."""

from __future__ import annotations

import tempfile
from pathlib import Path

import fuzzkit
from hypothesis import strategies as st
from keyspace import Key, mission_keys
from layersgen import ROAD_LAT, ROAD_LONLAT, ROAD_W, layers
from scenariogen import key_value, planner_names
from tomlgen import ODD_TEXT, TEXT, WRONG, document, edge, mixed

ORIGIN = (25.0, 61.0)  # the scenario map's south-west corner
INSIDE = (25.0056, 61.0027)  # about 300 m north-east of it: inside a 12 x 50 m map
SMALL_MAP = '[map]\nkind = "cross"\nn = 12\n[run]\nmax_steps = 20\n'
TIMES = st.sampled_from(["2024-06-01T09:50:00Z", "2024-06-01T10:00:00+02:00", "now",
                         "2024-06-01T10:00:00", "2024-13-01T00:00:00Z", "yesterday",
                         "0001-01-01T00:00:00Z", "9999-12-31T23:59:59Z", ""]) | ODD_TEXT


def _value(key: Key) -> st.SearchStrategy:
    lonlat = st.lists(st.floats(-200, 200) | edge(key), min_size=2, max_size=2)
    if key.dotted in ("sighting.lonlat", "map.origin_lonlat"):
        return st.sampled_from([list(INSIDE), list(ORIGIN)]) | lonlat | WRONG
    if key.dotted == "uavs.launch":
        return st.lists(st.sampled_from([list(ORIGIN), list(INSIDE)]) | lonlat, min_size=1,
                        max_size=3) | st.just([]) | WRONG
    if key.dotted in ("sighting.time", "uavs.launch_time"):
        return TIMES | WRONG
    if key.dotted in ("map.layers", "map.scenario"):
        return st.sampled_from(["layers.toml", "small.toml", "paper/table1", "missing.toml",
                                "../small.toml", "@ROOT@/small.toml"]) | ODD_TEXT
    if key.section == "planner":
        return key_value(key, 12) if key.name != "name" else (
            st.sampled_from(planner_names()) | TEXT)
    if key.dotted == "output.snapshots_min":
        return st.lists(st.floats(0, 10) | edge(key), max_size=4) | WRONG
    return mixed(key)


@st.composite
def mission(draw) -> tuple[dict, dict[str, str | bytes]]:
    """``(data, files)``: a mission's TOML data and the files it names."""
    files: dict[str, str | bytes] = {}
    on_road = draw(st.booleans())
    if on_road:
        files.update(draw(layers(valid_only=True)))
        where = {"layers": "layers.toml"}
        seen, launch = list(ROAD_LONLAT), [[ROAD_W - 0.001, ROAD_LAT]]
    else:
        files["small.toml"] = SMALL_MAP
        where = {"scenario": "small.toml", "origin_lonlat": list(ORIGIN)}
        seen, launch = list(INSIDE), [list(ORIGIN)]
    data: dict = {
        "name": draw(st.sampled_from(["fz"]) | TEXT),
        "sighting": {"lonlat": seen, "minutes_ago": draw(st.floats(0, 10))},
        "map": where,
        "uavs": {"launch": launch, "speed_ms": 10.0, "altitude_m": 30.0, "footprint_m": 50.0,
                 "endurance_min": draw(st.floats(0.5, 4)),
                 "launch_time": "2024-06-01T10:00:00Z"},
    }
    for key in draw(st.lists(st.sampled_from(mission_keys()), max_size=4,
                             unique_by=lambda k: k.dotted)):
        table = data.setdefault(key.section, {})
        if key.dotted == "sighting.time":
            table.pop("minutes_ago", None)
        if key.dotted == "uavs.fov_deg" and draw(st.booleans()):
            table.pop("footprint_m", None)
        table[key.name] = draw(_value(key))
    extra = draw(st.integers(0, 20))
    if extra == 0:
        data.setdefault(draw(st.sampled_from(["uavs", "sighting", "nosuch"])), {})["nosuch"] = 1
    elif extra == 1:
        del data[draw(st.sampled_from(["sighting", "map", "uavs"]))]
    elif extra == 2:
        data[draw(st.sampled_from(["uavs", "map", "output"]))] = draw(WRONG)
    return data, files


def mission_text(data: dict) -> str:
    return document(data)


def check_mission(data: dict, files: dict, default_out: bool, log=None) -> None:
    """``hmapsearch plan`` of the mission ``data`` (with its ``files``) in a sandbox: it passes
    :func:`fuzzkit.check`. (Here, not in a test module: importing a module of ``@given`` tests
    from inside a running one is hypothesis' nested-``@given`` health check.)"""
    with tempfile.TemporaryDirectory() as tmp:
        box = fuzzkit.Sandbox(Path(tmp) / "root")
        text = mission_text(data)
        box.write("m.toml", text)
        for name, content in files.items():
            box.write(name, content)
        argv = ["plan", "m.toml"] + ([] if default_out else ["--out", "out/plan"])
        out = fuzzkit.run(argv, box)
        if log:
            log(out)
        fuzzkit.check(out, box, argv, f"--- m.toml ---\n{text}")
