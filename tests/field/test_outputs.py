import csv
import itertools
import json
from datetime import datetime, timedelta

import numpy as np
import pytest
from field_helpers import ROAD_LAT, ROAD_W, road_mission

from hmapsearch.field.outputs import turn_steps

ITEM_KEYS = {"AMSLAltAboveTerrain", "Altitude", "AltitudeMode", "autoContinue", "command",
             "doJumpId", "frame", "params", "type"}
MISSION_KEYS = {"cruiseSpeed", "firmwareType", "hoverSpeed", "items", "plannedHomePosition",
                "vehicleType", "version"}


def _uav_features(out):
    data = json.loads((out / "tracks.geojson").read_text())
    assert data["type"] == "FeatureCollection"
    return [f for f in data["features"] if f["properties"]["kind"] == "uav"], data


def test_geojson_tracks_have_a_time_per_vertex(synth_plan):
    plan, out = synth_plan
    feats, data = _uav_features(out)
    assert len(feats) == 2
    t0 = datetime.fromisoformat("2024-06-01T10:00:00+00:00")
    for v, f in enumerate(feats):
        coords = np.asarray(f["geometry"]["coordinates"])
        times = f["properties"]["times"]
        steps = f["properties"]["steps"]
        assert len(times) == len(coords) == len(steps) >= 2
        assert np.all((-180 <= coords[:, 0]) & (coords[:, 0] <= 180))
        assert np.all((60.9 < coords[:, 1]) & (coords[:, 1] < 61.1))  # WGS 84 lon, lat
        assert np.all(coords[:, 2] == 120.0)
        # the time of a vertex: when the UAV gets there at 20 m/s along the route (a diagonal
        # move is 1.41 footprints of 100 m)
        d = np.abs(np.diff(plan.paths[:, v], axis=0)).sum(axis=1)
        flown = np.r_[0.0, np.cumsum(np.where(d == 2, np.sqrt(2), 1.0))] * 100.0 / 20.0
        for s, t in zip(steps, times, strict=True):
            got = datetime.fromisoformat(t.replace("Z", "+00:00"))
            assert abs((got - t0 - timedelta(seconds=flown[s])).total_seconds()) < 1e-3
        assert steps[0] == 0 and steps[-1] == plan.timing.steps - 1
        # the pace makes every route fit the endurance (8 min) at the mission's speed
        assert flown[-1] <= 8 * 60 * 1.01
        assert flown[-1] / (plan.timing.steps - 1) <= plan.timing.step_s * 1.01
        # the vertices are the route's turns: between two of them it flies straight
        cells = plan.paths[:, v]
        for a, b in itertools.pairwise(steps):
            d = np.diff(cells[a:b + 1], axis=0)
            assert (d == d[0]).all()
    kinds = [f["properties"]["kind"] for f in data["features"]]
    assert kinds.count("sighting") == 1 and kinds.count("launch") == 2


def test_turn_steps():
    cells = np.array([[0, 0], [0, 1], [0, 2], [1, 3], [2, 4], [2, 5]])
    assert turn_steps(cells).tolist() == [0, 2, 4, 5]


def test_qgc_plan_files_follow_the_documented_format(synth_plan):
    plan, out = synth_plan
    feats, _ = _uav_features(out)
    for v, f in enumerate(feats):
        doc = json.loads((out / f"uav{v + 1}.plan").read_text())  # strict JSON: no NaN
        assert doc["fileType"] == "Plan" and doc["version"] == 1
        assert doc["groundStation"] == "QGroundControl"
        assert doc["geoFence"] == {"circles": [], "polygons": [], "version": 2}
        assert doc["rallyPoints"] == {"points": [], "version": 2}
        m = doc["mission"]
        assert MISSION_KEYS <= set(m)
        assert m["version"] == 2 and m["firmwareType"] == 12 and m["vehicleType"] == 2
        assert m["cruiseSpeed"] == 20.0 and m["hoverSpeed"] == 20.0
        home = plan.mission.uavs.launch[v]
        assert m["plannedHomePosition"][:2] == pytest.approx([home[1], home[0]])
        items = m["items"]
        coords = f["geometry"]["coordinates"]
        assert len(items) == len(coords)
        for i, (item, c) in enumerate(zip(items, coords, strict=True)):
            assert set(item) == ITEM_KEYS
            assert item["type"] == "SimpleItem" and item["command"] == 16
            assert item["frame"] == 3 and item["AltitudeMode"] == 1
            assert item["autoContinue"] is True and item["doJumpId"] == i + 1
            assert item["AMSLAltAboveTerrain"] is None
            p = item["params"]
            assert len(p) == 7 and p[3] is None  # yaw: NaN, written null as QGC does
            assert p[4:6] == pytest.approx([c[1], c[0]], abs=1e-8)  # lat, lon
            assert p[6] == item["Altitude"] == 120.0


def test_kml_parses_back(synth_plan):
    pyogrio = pytest.importorskip("pyogrio")
    plan, out = synth_plan
    feats, _ = _uav_features(out)
    layers = [name for name, _ in pyogrio.list_layers(out / "tracks.kml")]
    assert layers == ["UAV 1", "UAV 2", "points"]
    for v, f in enumerate(feats):
        df = pyogrio.read_dataframe(out / "tracks.kml", layer=f"UAV {v + 1}")
        route = df[df["Name"] == f"UAV {v + 1} route"].geometry.iloc[0]
        got = np.asarray(route.coords)
        np.testing.assert_allclose(got, np.asarray(f["geometry"]["coordinates"]), atol=1e-7)
    pts = pyogrio.read_dataframe(out / "tracks.kml", layer="points")
    sighting = pts[pts["Name"] == "last sighting"].geometry.iloc[0]
    assert (sighting.x, sighting.y) == pytest.approx(plan.mission.sighting.lonlat)
    # the timed track (gx:Track) carries a time per vertex
    import xml.etree.ElementTree as ET

    ns = {"k": "http://www.opengis.net/kml/2.2", "gx": "http://www.google.com/kml/ext/2.2"}
    root = ET.parse(out / "tracks.kml").getroot()
    tracks = root.findall(".//gx:Track", ns)
    assert len(tracks) == 2
    whens = [w.text for w in tracks[0].findall("k:when", ns)]
    assert whens == feats[0]["properties"]["times"]


def test_success_csv_and_density_rasters(synth_plan):
    import rasterio
    import xarray as xr

    plan, out = synth_plan
    with (out / "success.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == plan.timing.steps
    s = np.array([float(r["success"]) for r in rows])
    assert np.all(np.diff(s) >= -1e-6) and s[-1] == pytest.approx(plan.success[-1], abs=1e-6)
    meta = json.loads((out / "plan.json").read_text())
    t50 = meta["success"]["t50_s"]
    if t50 is not None:
        k = round(t50 / plan.timing.step_s)
        assert s[k] >= 0.5 and (k == 0 or s[k - 1] < 0.5)
    assert meta["cell_m"] == 100.0 and meta["pace"] >= 1.0
    assert meta["step_s"] == pytest.approx(5.0 * meta["pace"])
    with rasterio.open(out / "density.tif") as src:
        bands = src.read()[..., ::-1, :]
        assert src.count == len(plan.densities) == 5 and src.crs is not None
        assert "2024-06-01T10:00:00Z" in src.descriptions[0]
    np.testing.assert_allclose(bands.sum(axis=(1, 2)), 1.0, atol=1e-9)
    np.testing.assert_allclose(bands[0], plan.p_launch)
    ds = xr.open_dataset(out / "density.nc")
    assert ds["density"].shape[0] == 5
    assert str(ds["time"].values[0]).startswith("2024-06-01T10:00:00")
    for name in ("map.png", "success.png", "state.npz"):
        assert (out / name).stat().st_size > 0


def test_plan_home_altitude_is_the_dem_elevation_at_the_launch_point(tmp_path):
    # a flat DEM at 123.5 m over the road's area: the .plan's home is at that altitude (AMSL)
    import rasterio
    from rasterio.transform import from_origin

    from hmapsearch.field.mission import load_mission
    from hmapsearch.field.outputs import write_outputs
    from hmapsearch.field.plan import plan_mission

    mission = road_mission(tmp_path)
    step = 0.0002  # degrees: about 11 m east-west and 22 m north-south, finer than the footprint
    west, north = ROAD_W - 0.01, ROAD_LAT + 0.005
    with rasterio.open(tmp_path / "dem.tif", "w", driver="GTiff", height=50, width=160, count=1,
                       dtype="float32", crs="EPSG:4326",
                       transform=from_origin(west, north, step, step)) as dst:
        dst.write(np.full((1, 50, 160), 123.5, dtype=np.float32))
    layers = tmp_path / "layers.toml"
    layers.write_text(layers.read_text() + '[dem]\nfile = "dem.tif"\n', encoding="utf-8")
    out = tmp_path / "out"
    write_outputs(plan_mission(load_mission(mission)), out)
    home = json.loads((out / "uav1.plan").read_text())["mission"]["plannedHomePosition"]
    assert home == pytest.approx([ROAD_LAT, ROAD_W - 0.001, 123.5])
