import re
import subprocess
import sys

import pytest
from field_helpers import LAUNCH_TIME, ROAD_E, ROAD_LAT, ROAD_W, road_mission

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.mission import load_mission, mission_from_dict
from hmapsearch.field.plan import plan_mission


def _with_dem(folder):
    from hmapsearch.runs.demo_geo import make_dem

    make_dem(folder / "dem.tif", (ROAD_W - 0.01, ROAD_LAT - 0.005, ROAD_E + 0.01,
                                  ROAD_LAT + 0.005))  # 0.0002 deg cells: 22 m north-south
    layers = folder / "layers.toml"
    layers.write_text(layers.read_text() + '[dem]\nfile = "dem.tif"\n', encoding="utf-8")


def _cli(*argv, cwd):
    return subprocess.run([sys.executable, "-m", "hmapsearch.cli", *argv], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize(("change", "expected"), [
    ({"uavs": f"launch = [[{ROAD_E + 0.05}, {ROAD_LAT}]]"},
     "uavs.launch[0] [25.062, 61.0] lies outside the map"),
    ({"extra": "", "dem": True, "footprint": 15},
     "uavs.footprint_m: the footprint (15 m) is smaller than a cell of the DEM (dem.tif: 22.1 m)"),
    ({"speed": -3}, "uavs.speed_ms must be > 0, got -3"),
    ({"endurance": 0}, "uavs.endurance_min must be > 0, got 0"),
    ({"extra": "finish = \"foo\""}, "uavs.finish must be one of rtl, land; got 'foo'"),
    ({"extra": "reserve_pct = 100"}, "uavs.reserve_pct must be < 100, got 100"),
    ({"extra": "reserve_min = -2"}, "uavs.reserve_min must be >= 0, got -2"),
    ({"target": "speed_kmh = [-1, 3]"}, "target.speed_kmh[0] must be >= 0, got -1"),
    ({"target": "distance_rings_km = [1, 3, 2, 4]"},
     "target.distance_rings_km must be [d25, d50, d75, d95]"),
    ({"append": '[segments]\nsplit = "hexagons"'}, "segments.split"),
    ({"append": '[segments]\nfile = "road.geojson"'}, "holds no polygon"),
    ({"append": '[segments]\nsize_m = 1e-300'},
     "segments.size_m = 1e-300 makes 714 segments of the 42 x 17 map; at most 500"),
    ({"endurance": 1e308}, "uavs.endurance_min must be <= 10080, got 1e+308"),
    ({"footprint": 0.001}, "uavs.footprint_m = 0.001 over an extent of"),
])
def test_bad_missions_get_one_line_errors(tmp_path, change, expected):
    path = road_mission(tmp_path, uavs=change.get("uavs", ""), target=change.get("target", ""),
                        extra=change.get("extra", ""))
    text = path.read_text()
    if "speed" in change:
        text = text.replace("speed_ms = 10", f"speed_ms = {change['speed']}")
    if "endurance" in change:
        text = text.replace("endurance_min = 4", f"endurance_min = {change['endurance']}")
    if "footprint" in change:
        text = text.replace("footprint_m = 25", f"footprint_m = {change['footprint']}")
    path.write_text(text + change.get("append", ""))
    if change.get("dem"):
        _with_dem(tmp_path)
    proc = _cli("plan", "mission.toml", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr  # one line, no traceback
    assert proc.stderr.startswith("hmapsearch: error: mission.toml: ")
    assert expected in proc.stderr
    assert not (tmp_path / "out").exists()
    if "append" in change:  # refused before the plan's work (nothing planned, no summary)
        assert "mission 'road'" not in proc.stdout


def test_a_footprint_at_the_dem_resolution_is_fine(tmp_path):
    road_mission(tmp_path)  # 25 m footprint, 22 m DEM cells
    _with_dem(tmp_path)
    plan = plan_mission(load_mission(tmp_path / "mission.toml"))
    assert plan.fmap.dem is not None and plan.fmap.cell == 25.0


BASE = {
    "sighting": {"lonlat": [25.0, 61.0], "minutes_ago": 10},
    "map": {"scenario": "paper/table1", "origin_lonlat": [24.9, 60.9]},
    "uavs": {"launch": [[25.0, 61.0]], "speed_ms": 10, "altitude_m": 50, "footprint_m": 50,
             "endurance_min": 10, "launch_time": LAUNCH_TIME},
}


def _mission(**sections):
    data = {k: dict(v) for k, v in BASE.items()}
    for key, value in sections.items():
        section, _, fld = key.partition("__")
        if value is None:
            data[section].pop(fld, None)
        else:
            data.setdefault(section, {})[fld] = value
    return mission_from_dict(data)


@pytest.mark.parametrize(("sections", "message"), [
    ({"sighting__time": LAUNCH_TIME}, "sighting: give one of time or minutes_ago"),
    ({"sighting__minutes_ago": None, "sighting__time": "2024-06-01T11:00:00Z"},
     "sighting.time '2024-06-01T11:00:00Z' is after uavs.launch_time"),
    ({"uavs__launch_time": "2024-06-01T10:00:00"}, "has no time zone"),
    ({"uavs__launch_time": "tomorrow"}, "uavs.launch_time must be an ISO 8601 time"),
    ({"uavs__fov_deg": 60}, "uavs: give one of footprint_m or fov_deg"),
    ({"uavs__launch": []}, "uavs.launch is required: [[lon, lat], ...] per UAV"),
    ({"uavs__launch": "here"}, "uavs.launch must list [lon, lat] per UAV"),
    ({"uavs__bank_deg": 0}, "uavs.bank_deg must be > 0, got 0"),
    ({"uavs__bank_deg": 90}, "uavs.bank_deg must be < 90"),
    ({"uavs__bank_deg": "steep"}, "uavs.bank_deg must be a finite number"),
    ({"uavs__launch": None, "uavs__aircraft": [{"speed_ms": 3}]},
     "uavs.aircraft[0].launch is required"),
    ({"uavs__launch": None, "uavs__aircraft": [{"launch": [25.7, 61.0], "wings": 2}]},
     "uavs.aircraft[0]: unknown key 'wings'"),
    ({"uavs__launch": None, "uavs__aircraft": [{"launch": [25.7, 61.0], "speed_ms": -1}]},
     "uavs.aircraft[0].speed_ms must be > 0, got -1"),
    ({"uavs__launch": None, "uavs__aircraft": [{"launch": [25.7, 61.0], "bank_deg": 95}]},
     "uavs.aircraft[0].bank_deg must be <= 90, got 95"),
    ({"uavs__launch": None,
      "uavs__aircraft": [{"launch": [25.7, 61.0], "footprint_m": 50, "fov_deg": 60}]},
     "uavs.aircraft[0]: give one of footprint_m or fov_deg"),
    ({"uavs__launch": None, "uavs__aircraft": [{"launch": [200, 61.0]}]},
     "uavs.aircraft[0].launch must be [lon, lat] in degrees"),
    ({"uavs__aircraft": "three"}, "uavs.aircraft must be [[uavs.aircraft]] tables"),
    ({"uavs__aircraft": [{"launch": [25.7, 61.0]}]},
     "uavs.launch and [[uavs.aircraft]] both given"),
    ({"uavs__launch": [[200, 61]]}, "uavs.launch[0] must be [lon, lat] in degrees"),
    ({"uavs__pd": 0}, "uavs.pd must be > 0, got 0"),
    ({"uavs__firmware": "inav"}, "uavs.firmware must be one of px4, ardupilot; got 'inav'"),
    ({"uavs__colour": "red"}, "uavs: unknown key 'colour'"),
    ({"uavs__speed_ms": None}, "uavs.speed_ms is required"),
    ({"map__layers": "layers.toml"}, "map: give one of layers or scenario"),
    ({"map__origin_lonlat": None}, "map.origin_lonlat is required with map.scenario"),
    ({"target__motion": "teleport"}, "target.motion must be one of random-heading, road"),
    ({"target__speed_kmh": [5, 2]}, "target.speed_kmh must be [min, max] with min <= max"),
    ({"planner__lookahead": 9}, "planner.lookahead must be an integer 1..6, got 9"),
    ({"planner__flat_tol": True}, "planner.flat_tol must be a number >= 0, got True"),
    ({"planner__params": 5}, "planner.params must be a table of keyword arguments, got 5"),
    ({"planner__params": [["lookahead"]]}, "planner.params must be a table of keyword"),
    ({"density__hmap_mode": "x"}, "density.hmap_mode must be one of multiply, barrier"),
    ({"uavs__finish": "foo"}, "uavs.finish must be one of rtl, land; got 'foo'"),
    ({"uavs__reserve_pct": -5}, "uavs.reserve_pct must be >= 0, got -5"),
    ({"uavs__reserve_pct": 100}, "uavs.reserve_pct must be < 100, got 100"),
    ({"uavs__reserve_min": -1}, "uavs.reserve_min must be >= 0, got -1"),
    ({"uavs__reserve_min": 10}, "uavs.reserve_min must be < uavs.endurance_min (10), got 10"),
    ({"uavs__reserve_min": 2, "uavs__reserve_pct": 10},
     "uavs: give one of reserve_min or reserve_pct"),
    ({"uavs__altitude_step_m": -10}, "uavs.altitude_step_m must be >= 0, got -10"),
    ({"uavs__min_separation_m": "far"}, "uavs.min_separation_m must be a finite number"),
    ({"uavs__endurance_min": 1e308}, "uavs.endurance_min must be <= 10080, got 1e+308"),
    ({"uavs__launch": None,
      "uavs__aircraft": [{"launch": [25.7, 61.0], "endurance_min": 1e308}]},
     "uavs.aircraft[0].endurance_min must be <= 10080, got 1e+308"),
    ({"output__snapshots_min": [5, 1e308]},
     "output.snapshots_min[1] must be <= 10080, got 1e+308"),
    ({"segments__size_m": 1e308}, "segments.size_m must be <= 1e+06, got 1e+308"),
    ({"sighting__sigma_m": 1e308}, "sighting.sigma_m must be <= 1e+06, got 1e+308"),
    ({"uavs__altitude_m": 0.01}, "uavs.altitude_m must be >= 1, got 0.01"),
    ({"uavs__launch": None,
      "uavs__aircraft": [{"launch": [25.7, 61.0], "altitude_m": 1e-300}]},
     "uavs.aircraft[0].altitude_m must be >= 1, got 1e-300"),
    ({"uavs__footprint_m": 1e308}, "uavs.footprint_m must be <= 100000, got 1e+308"),
    ({"uavs__launch": None, "uavs__aircraft": [{"launch": [25.7, 61.0]},
                                               {"launch": [25.8, 61.0], "footprint_m": 1e4}]},
     "uavs.aircraft[1].footprint_m = 10000.0 gives aircraft 1 a footprint of 10000 m, 200 "
     "cells of the map (the team's smallest footprint, 50 m); at most 99"),
    ({"uavs__footprint_m": 5e3, "uavs__launch": None,
      "uavs__aircraft": [{"launch": [25.7, 61.0], "footprint_m": 10}, {"launch": [25.8, 61.0]}]},
     "uavs.footprint_m = 5000.0 gives aircraft 1 a footprint of 5000 m, 500 cells"),
])
def test_mission_values_are_checked(sections, message):
    with pytest.raises(HmapsearchError) as err:
        _mission(**sections)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_origin_refused_with_a_layers_file():
    data = {k: dict(v) for k, v in BASE.items()}
    data["map"] = {"layers": "layers.toml", "origin_lonlat": [25.0, 61.0]}
    with pytest.raises(HmapsearchError, match=r"map\.origin_lonlat applies to map\.scenario only"):
        mission_from_dict(data)


def test_footprint_from_altitude_and_field_of_view():
    m = _mission(uavs__footprint_m=None, uavs__fov_deg=90.0)
    assert m.uavs.footprint == pytest.approx(100.0)  # 2 x 50 m x tan(45 deg)
    seen, launch = m.times()
    assert (launch - seen).total_seconds() == 600


def test_endurance_shorter_than_a_step(tmp_path):
    path = road_mission(tmp_path)
    path.write_text(path.read_text().replace("endurance_min = 4", "endurance_min = 0.01"))
    with pytest.raises(HmapsearchError, match=r"uavs.endurance_min = 0.01 leaves 0 s to search "
                                              r".* less than one step \(2.5 s"):
        plan_mission(load_mission(path))


def test_sighting_far_from_the_road_is_refused(tmp_path):
    path = road_mission(tmp_path)
    path.write_text(path.read_text().replace(f"lonlat = [{(ROAD_W + ROAD_E) / 2}, {ROAD_LAT}]",
                                             f"lonlat = [{ROAD_W + 0.006}, {ROAD_LAT + 0.0015}]"))
    with pytest.raises(HmapsearchError, match=r"sighting.lonlat .* lies 1\d\d m from the nearest "
                                              "hospitable cell"):
        plan_mission(load_mission(path))


def test_the_shipped_field_example_launches_at_a_fixed_time():
    """``examples/field-mission`` plans the same sortie whenever it is run (no "now")."""
    from hmapsearch.config.catalog import shipped

    m = load_mission(shipped("examples/field-mission"))
    assert m.uavs.launch_time == "2024-06-01T10:00:00Z"
    seen, launch = m.times()
    assert (launch - seen).total_seconds() == 600.0


def test_the_mission_cleans_its_name_once_for_every_writer(tmp_path):
    path = road_mission(tmp_path)
    path.write_text(path.read_text().replace('name = "road"',
                                             'name = "a\\u0001b"\ndescription = "x\\ny\\u0007"'))
    m = load_mission(path)
    assert m.name == "a\ufffdb" and m.description == "x\ny\ufffd"
    assert mission_from_dict(m.to_dict(), base_dir=str(tmp_path)).name == m.name


@pytest.mark.parametrize("name", ["", "  ", " \t", "\n"])
def test_an_empty_mission_name_is_refused(name):
    """The name is the output folder's (``out/<name>``): an empty one would write into
    ``out`` itself."""
    with pytest.raises(HmapsearchError, match=f"^name must be a non-empty string, got "
                                              f"{re.escape(repr(name))}$"):
        mission_from_dict({**BASE, "name": name})


def test_to_dict_names_the_files_relative_to_a_folder(tmp_path):
    path = road_mission(tmp_path)
    m = load_mission(path)
    assert m.to_dict()["map"]["layers"] == str((tmp_path / "layers.toml").resolve())
    rel = m.to_dict(relative_to=tmp_path / "out" / "plan")["map"]["layers"]
    assert rel == "../../layers.toml"
    assert m.files() == {"map.layers": "layers.toml"}


def test_plan_without_the_geo_stack_is_one_line_before_the_mission_is_read(monkeypatch,
                                                                           tmp_path, capsys):
    # the KML is written with the standard library: what plan needs is the geo extra
    import importlib.util

    from hmapsearch.cli.main import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "rasterio" else real(name, *a))
    assert main(["plan", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err == ("hmapsearch: error: none.toml: hmapsearch plan needs the geo extra (rasterio "
                   "missing): pip install 'hmapsearch[geo]'\n"), err  # not: the file is missing
    assert not (tmp_path / "o").exists()
