"""The mission's map: the layers' grid, cut to what the target can reach by the sortie's end."""

import pytest
from field_helpers import road_mission

from hmapsearch.field.geomap import field_map, reach_box
from hmapsearch.field.mission import load_mission

pytest.importorskip("rasterio")


def _map(folder, speed):
    folder.mkdir()
    return field_map(load_mission(road_mission(folder, target=f"speed_kmh = {speed}")))


def test_the_map_is_cut_to_the_targets_reach(tmp_path):
    # [0, 3] km/h for 5 + 4 minutes: 450 m + 3 sigma (120 m) + a footprint, beyond the
    # layers' 325 m of road + 200 m margin each way: the whole grid, 1050 m / 25 m = 42 cells
    fast = _map(tmp_path / "fast", "[0, 3]")
    assert fast.shape[1] == 42
    # [0, 1] km/h: (150 + 120 + 25) m x 1.02 = 301 m east of the sighting; west, the launch
    # point 378 m from it (0.007 degrees at 61 N) and a footprint: 704 m, 29 cells of 25 m
    slow = _map(tmp_path / "slow", "[0, 1]")
    assert slow.shape[1] == 29
    assert slow.shape[0] <= fast.shape[0]
    col, _ = slow.tm.lonlat_to_cell(25.006, 61.0)
    assert 15 < col < 17  # the sighting 403 m from the west edge: column 16.1


def test_the_reach_box_holds_the_sighting_disc_and_every_launch_point(tmp_path):
    m = load_mission(road_mission(tmp_path, target="speed_kmh = [0, 1]"))
    lon0, lat0, lon1, lat1 = reach_box(m)
    assert lon0 < 25.006 - 0.007 < 25.006 < lon1 and lat0 < 61.0 < lat1
    # north-south: only the disc, 301 m = 0.00272 degrees of latitude
    assert lat1 - 61.0 == pytest.approx(301.0 / 110_540.0, rel=1e-3)
