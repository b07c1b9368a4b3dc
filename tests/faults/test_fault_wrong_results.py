"""Class 4, wrong results that became errors: a last sighting off the roads, a DEM whose CRS
units are not ground metres, a fractional turn, a last sighting given twice or where it is
ignored."""

from __future__ import annotations

import numpy as np
import pytest
from faultkit import assert_one_line, cli, write_planner

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario, load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.sim import run_trial


def test_a_last_sighting_off_the_roads_is_refused_not_found_at_once(tmp_path):
    # two cells off both roads of a cross map, with a wide sighting that reaches them:
    # the target used to start on that cell, never move, and be "found" at once
    sc = Scenario().override({"map.kind": "cross", "density.last_known": [30.5, 30.5],
                              "density.sigma0": 3.0})
    with pytest.raises(HmapsearchError, match=r"density.last_known \[30.5, 30.5\] lies on a "
                                              r"cell with H = 0 \(row 30, col 30\), off the roads"):
        build_setup(sc)
    build_setup(sc.override({"density.last_known": [28.5, 28.5]}))  # on the road: fine


@pytest.mark.parametrize(("section", "message"), [
    ('[map]\nkind = "cross"\nlast_known_xy = [3.0, 4.0]\n',
     "map.last_known_xy is for map.kind = 'terrain', not 'cross'"),
    ('[map]\nkind = "terrain"\nlayers = "l.toml"\nlast_known_xy = [3.0, 4.0]\n'
     'last_known_lonlat = [27.0, 60.0]\n',
     "map.last_known_lonlat and map.last_known_xy both give the last sighting"),
    ('[map]\nkind = "terrain"\nlayers = "l.toml"\nlast_known_lonlat = [27.0, 60.0]\n'
     '[density]\nlast_known = [3.0, 4.0]\n',
     "map.last_known_lonlat and density.last_known both give the last sighting"),
])
def test_a_last_sighting_given_twice_or_where_it_is_ignored(tmp_path, section, message):
    p = tmp_path / "s.toml"
    p.write_text(section)
    with pytest.raises(HmapsearchError, match=message):
        load_scenario(p)


def test_an_override_cannot_slip_a_last_sighting_past_the_checks():
    with pytest.raises(HmapsearchError, match=r"is for map.kind = .terrain., not .three_roads."):
        Scenario().override({"map.last_known_xy": [1.0, 2.0]})


def test_a_fractional_turn_is_an_error_not_truncated(tmp_path, monkeypatch):
    monkeypatch.setenv("HMAPSEARCH_ALLOW_CODE", "1")
    sc = write_planner(tmp_path, "return {v: 1.7}", name="frac")
    with pytest.raises(HmapsearchError, match=r"planner 'frac' \(Mine\.plan\) returned turn 1.7 "
                                              r"for vehicle 2: a turn must be an integer "
                                              r"in -3..3"):
        run_trial(build_setup(load_scenario(sc)), 0)
    assert_one_line(cli("run", sc, "--no-gif", "--out", tmp_path / "o"),
                    "planner 'frac' (Mine.plan) returned turn 1.7 for vehicle 2")


def _ramp_utm(n: int, cell: float):
    """A plane rising 1 m per 10 m to the east, on a UTM grid at 60° N, 27° E."""
    from pyproj import Transformer
    from rasterio.transform import from_origin

    x0, y0 = Transformer.from_crs("EPSG:4326", "EPSG:32635", always_xy=True).transform(27, 60)
    return x0, y0, from_origin(x0, y0 + n * cell, cell, cell)


def test_slopes_of_a_web_mercator_dem_are_ground_slopes():
    pytest.importorskip("rasterio")
    from pyproj import Transformer
    from rasterio.crs import CRS

    from hmapsearch.terrain.slope import slope_degrees

    n = 40
    x0, _, tr_utm = _ramp_utm(n, 20.0)
    xs = x0 + (np.arange(n) + 0.5) * 20.0
    utm = slope_degrees(np.tile(0.1 * (xs - x0), (n, 1)), tr_utm, CRS.from_epsg(32635))
    # the same ramp sampled on Web Mercator cells of 40 "metres" (about 20 ground metres)
    from rasterio.transform import from_origin

    mx0, my0 = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True).transform(27, 60)
    cc, rr = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    lon, lat = Transformer.from_crs("EPSG:3857", "EPSG:4326", always_xy=True).transform(
        mx0 + cc * 40.0, my0 + n * 40.0 - rr * 40.0)
    ux, _ = Transformer.from_crs("EPSG:4326", "EPSG:32635", always_xy=True).transform(lon, lat)
    merc = slope_degrees(0.1 * (ux - x0), from_origin(mx0, my0 + n * 40.0, 40.0, 40.0),
                         CRS.from_epsg(3857))
    truth = np.degrees(np.arctan(0.1))
    np.testing.assert_allclose(utm[1:-1, 1:-1], truth, rtol=1e-3)
    np.testing.assert_allclose(merc[1:-1, 1:-1], truth, rtol=2e-3)  # was half of it
    # and on a geographic DEM of the same ramp
    geo_tr = from_origin(27.0, 60.01, 0.0004, 0.0002)
    lon, lat = 27.0 + cc * 0.0004, 60.01 - rr * 0.0002
    ux, _ = Transformer.from_crs("EPSG:4326", "EPSG:32635", always_xy=True).transform(lon, lat)
    geo = slope_degrees(0.1 * (ux - x0), geo_tr, CRS.from_epsg(4326))
    np.testing.assert_allclose(geo[1:-1, 1:-1], truth, rtol=2e-3)
