import json
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("rasterio")  # the geo extra is part of the dev install; skip without it

from hmapsearch.density import gaussian_initial, propagate
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo_geo import junction_lonlat, osm_extract, prepare_example
from hmapsearch.terrain.build import build_terrain
from hmapsearch.terrain.config import load_layers
from hmapsearch.terrain.io import read_geotiff, write_geotiff


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    out = tmp_path_factory.mktemp("geo")
    layers, scenario = prepare_example(out)
    return out, layers, scenario, build_terrain(load_layers(layers))


def test_density_stays_on_real_roads_and_follows_the_network(example):
    _, _, _, tm = example
    h = tm.hmap
    off = h.values == 0
    assert 0.05 < (~off).mean() < 0.5
    lon, lat = junction_lonlat(osm_extract())
    col, row = tm.lonlat_to_cell(lon, lat)
    p = gaussian_initial(h.grid, (col, row), 1.0, h)
    for mode in ("barrier", "multiply"):
        q = p
        for _ in range(20):
            q = propagate(q, steps=20, dt=0.5, sigma=1.0, hmap=h, hmap_mode=mode)
            assert q[off].sum() == 0.0
        assert q.sum() == pytest.approx(1.0, abs=1e-12)
    # the barrier walk spreads along the network from the junction: its support is a connected
    # set of road cells of the start's road component, and it has reached far along it
    from scipy.ndimage import label

    lab, _ = label(~off)
    comp = lab == lab[int(row), int(col)]
    support = q > 1e-12
    assert (support <= comp).all()
    assert support.sum() > 300
    rr, cc = np.nonzero(support)
    assert max(np.ptp(rr), np.ptp(cc)) > 40  # 400 m and more along the roads


def test_geotiff_round_trip(example, tmp_path):
    _, _, _, tm = example
    path = write_geotiff(tmp_path / "h.tif", tm.hmap.values, tm, ["hospitability"])
    bands, transform, crs = read_geotiff(path)
    np.testing.assert_array_equal(bands[0], tm.hmap.values)
    assert transform == tm.transform
    from pyproj import CRS

    assert CRS.from_user_input(crs) == CRS.from_wkt(tm.crs)


def test_worked_example_outputs_read_back(example):
    out, _, scenario, _ = example
    import geopandas as gpd
    import rasterio
    import xarray as xr

    from hmapsearch.runs.runner import prepare, run_one

    sc = prepare(scenario).override({"run.max_steps": 60, "run.snapshots": [0, 30, 59]})
    setup, result, _ = run_one(sc, out / "search", gif=False)
    with rasterio.open(out / "search" / "density.tif") as src:
        assert src.count == 3 and src.crs is not None
        d = src.read()[..., ::-1, :]
    np.testing.assert_allclose(d.sum(axis=(1, 2)), 1.0, atol=1e-9)
    assert d[:, setup.hmap == 0].sum() == 0.0
    ds = xr.open_dataset(out / "search" / "density.nc")
    assert ds["density"].dims == ("time", "y", "x") and ds["density"].shape[0] == 3
    assert "crs_wkt" in ds["spatial_ref"].attrs
    with np.errstate(under="ignore"):
        np.testing.assert_allclose(ds["density"].values, d[:, ::-1, :])
    ds.close()
    g = gpd.read_file(out / "search" / "paths.geojson")
    assert g.crs.to_epsg() == 4326
    assert (g["kind"] == "vehicle").sum() == 4 and (g["kind"] == "target").sum() == 1
    raw = json.loads((out / "search" / "paths.geojson").read_text())
    v = raw["features"][0]
    assert len(v["properties"]["times"]) == len(v["geometry"]["coordinates"]) == result.steps
    assert v["properties"]["times"][1] == "2004-06-30T12:00:02Z"


def test_roads_from_a_geojson_file_and_a_class_raster(example, tmp_path):
    out, _, _, tm = example
    import rasterio

    from hmapsearch.terrain.build import read_vector

    roads = read_vector(osm_extract(), "roads")[["highway", "geometry"]]
    roads.to_file(tmp_path / "roads.geojson", driver="GeoJSON")
    # a land-cover class raster: WorldCover code 10 (trees) in the west half, 30 in the east
    with rasterio.open(out / "dem.tif") as dem:
        meta, shape = dem.meta.copy(), dem.shape
    classes = np.full(shape, 30, dtype=np.float32)
    classes[:, : shape[1] // 2] = 10
    meta.update(dtype="float32")
    with rasterio.open(tmp_path / "lc.tif", "w", **meta) as dst:
        dst.write(classes[None])
    (tmp_path / "layers.toml").write_text(
        '[grid]\ncell = 10.0\nmargin = 50.0\n[roads]\nfile = "roads.geojson"\n'
        '[landcover]\nfile = "lc.tif"\n[combine]\noffroad = true\noffroad_scale = 0.5\n')
    t = build_terrain(load_layers(tmp_path / "layers.toml"))
    np.testing.assert_array_equal(t.factors["roads"] > 0, tm.factors["roads"] > 0)
    off = t.factors["roads"] == 0
    vals = np.unique(np.round(t.hmap.values[off], 6))
    assert set(vals) <= {0.15, 0.4}  # 0.5 x 0.3 (trees) and 0.5 x 0.8 (grassland)
    assert len(vals) == 2


def _layers(tmp_path, body):
    p = tmp_path / "layers.toml"
    p.write_text(body)
    return p


def test_bad_files_are_named(example, tmp_path):
    import geopandas as gpd
    from shapely.geometry import LineString

    (tmp_path / "fake.tif").write_text("this is not a raster")
    p = _layers(tmp_path, f'[roads]\nfile = "{osm_extract()}"\n[dem]\nfile = "fake.tif"\n')
    with pytest.raises(HmapsearchError, match=r"dem.file '.*fake.tif': not a raster"):
        build_terrain(load_layers(p))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "crs was not provided": the point here
        gpd.GeoDataFrame({"highway": ["primary"]},
                         geometry=[LineString([(0, 0), (100, 100)])]
                         ).to_file(tmp_path / "nocrs.shp")
    p = _layers(tmp_path, '[roads]\nfile = "nocrs.shp"\n')
    with pytest.raises(HmapsearchError, match=r"roads.file '.*nocrs.shp' has no CRS"):
        build_terrain(load_layers(p))
    from hmapsearch.runs.demo_geo import make_dem

    make_dem(tmp_path / "far.tif", (10.0, 45.0, 10.05, 45.05))
    p = _layers(tmp_path, f'[roads]\nfile = "{osm_extract()}"\n[dem]\nfile = "far.tif"\n')
    with pytest.raises(HmapsearchError, match=r"dem.file '.*far.tif' does not overlap"):
        build_terrain(load_layers(p))
    p = _layers(tmp_path, '[roads]\nfile = "missing.geojson"\n')
    with pytest.raises(HmapsearchError, match=r"roads.file '.*missing.geojson': no such file"):
        build_terrain(load_layers(p))
    p = _layers(tmp_path, '[roads]\nfile = "x.geojson"\nwidht = 3\n')
    with pytest.raises(HmapsearchError, match=r"roads: unknown key 'widht'"):
        load_layers(p)


def test_last_known_outside_the_extent(example, tmp_path):
    _, _, scenario, _ = example
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.scenario import load_scenario

    sc = load_scenario(scenario).override({"map.last_known_lonlat": [27.5, 60.0]})
    with pytest.raises(HmapsearchError, match=r"map.last_known_lonlat \[27.5, 60.0\] lies "
                                              r"outside the map's extent"):
        build_setup(sc)


def test_cli_hmap_build_and_errors(example, tmp_path):
    _, layers, _, _ = example
    out = tmp_path / "m.tif"
    ok = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "hmap", "build", str(layers),
                         "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert out.exists() and out.with_suffix(".png").exists()
    assert "cells of 10 m" in ok.stdout
    (tmp_path / "fake.tif").write_text("nope")
    bad = _layers(tmp_path, '[dem]\nfile = "fake.tif"\n')
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "hmap", "build", str(bad)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "not a raster" in proc.stderr


def test_core_import_does_not_need_the_geo_stack():
    code = ("import sys, hmapsearch, hmapsearch.sim, hmapsearch.experiments.experiment;"
            "print(any(m in sys.modules for m in ('rasterio', 'geopandas', 'xarray', 'pyproj')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False"


def test_missing_extra_is_named(monkeypatch):
    import importlib.util

    from hmapsearch.terrain import require_geo

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "rasterio" else real(name, *a))
    with pytest.raises(HmapsearchError, match=r"needs the geo extra \(rasterio missing\): "
                                              r"pip install 'hmapsearch\[geo\]'"):
        require_geo("map.kind = 'terrain'")


def test_last_known_in_the_grid_crs_and_cli_names_the_file(example, tmp_path):
    _, _, scenario, tm = example
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.scenario import load_scenario

    lon, lat = junction_lonlat(osm_extract())
    col, row = tm.lonlat_to_cell(lon, lat)
    x, y = tm.cell_to_xy(col, row)
    base = load_scenario(scenario).override({"map.last_known_lonlat": None})
    a = build_setup(base.override({"map.last_known_xy": [float(x), float(y)]}))
    b = build_setup(load_scenario(scenario))
    assert a.last_known_cell == b.last_known_cell
    bad = scenario.parent / "far.toml"
    bad.write_text(scenario.read_text().replace(f"last_known_lonlat = [{lon:.7f}, {lat:.7f}]",
                                                "last_known_lonlat = [27.5, 60.0]"))
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "run", str(bad), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "far.toml: map.last_known_lonlat [27.5, 60.0] lies outside" in proc.stderr


@pytest.mark.parametrize(("grid", "message"), [
    ("cell = 1e308", "grid.cell must be <= 100000, got 1e+308"),
    ("margin = 1e308", "grid.margin must be <= 1e+06, got 1e+308"),
])
def test_a_grid_cell_or_margin_past_its_bound_is_refused_at_load(tmp_path, grid, message):
    p = _layers(tmp_path, f'[grid]\n{grid}\n[roads]\nfile = "{osm_extract()}"\n')
    with pytest.raises(HmapsearchError, match=re.escape(message)):
        load_layers(p)


def test_an_extent_no_finite_number_of_metres_across_is_refused(tmp_path):
    p = _layers(tmp_path, '[grid]\nextent = [-1e308, -1e308, 1e308, 1e308]\n'
                          f'[roads]\nfile = "{osm_extract()}"\n')
    with pytest.raises(HmapsearchError, match=r"grid.extent \[-1e\+308, .*\]: the grid's "
                                              r"extent .* is not a finite number of metres"):
        build_terrain(load_layers(p))


def _build(tmp_path, layers, out):
    return subprocess.run([sys.executable, "-m", "hmapsearch.cli", "hmap", "build", str(layers),
                           "--out", str(out)], capture_output=True, text=True, timeout=300)


def test_hmap_build_refused_leaves_the_earlier_map_and_preview(tmp_path):
    good = _layers(tmp_path, f'[grid]\ncell = 20.0\n[roads]\nfile = "{osm_extract()}"\n')
    out = tmp_path / "hm.tif"
    assert _build(tmp_path, good, out).returncode == 0
    before = {p.name: p.read_bytes() for p in tmp_path.glob("hm.*")}
    assert set(before) == {"hm.tif", "hm.png"}
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace("cell = 20.0", "cell = 1e308"))
    proc = _build(tmp_path, bad, out)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "grid.cell must be <= 100000, got 1e+308" in proc.stderr
    assert {p.name: p.read_bytes() for p in tmp_path.glob("hm.*")} == before


def test_hmap_build_writes_neither_file_when_the_preview_fails(example, tmp_path, monkeypatch):
    from hmapsearch.cli.main import main
    from hmapsearch.terrain import preview

    _, layers, _, _ = example
    out = tmp_path / "hm.tif"
    out.write_bytes(b"earlier map")
    out.with_suffix(".png").write_bytes(b"earlier preview")

    def broken(tm, path):
        raise HmapsearchError("the preview could not be drawn")

    monkeypatch.setattr(preview, "preview", broken)
    assert main(["hmap", "build", str(layers), "--out", str(out)]) == 2
    assert out.read_bytes() == b"earlier map"
    assert out.with_suffix(".png").read_bytes() == b"earlier preview"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hm.png", "hm.tif"]


@pytest.mark.parametrize("name", ["same.png", "same.PNG"])
def test_hmap_build_refuses_a_map_named_like_its_preview(tmp_path, name):
    good = _layers(tmp_path, f'[grid]\ncell = 20.0\n[roads]\nfile = "{osm_extract()}"\n')
    proc = _build(tmp_path, good, tmp_path / name)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert f"--out '{tmp_path / name}': the preview 'same.png' would be the same file" in (
        proc.stderr)
    assert not list(tmp_path.glob("same.*"))


def test_a_cell_too_fine_for_any_memory_is_refused_with_its_size(tmp_path):
    p = _layers(tmp_path, f'[grid]\ncell = 1e-300\n[roads]\nfile = "{osm_extract()}"\n')
    with pytest.raises(HmapsearchError, match=r"grid.cell = 1e-300 over an extent of .* a grid "
                                              r"of [\d.]+e\+\d+ x [\d.]+e\+\d+ cells needs "
                                              r"about [\d.]+e\+\d+ PB"):
        build_terrain(load_layers(p))
