"""Class 2, resources: what would not fit in memory (or in the process table) is refused before
anything is allocated, with the estimate and the way to raise the limit."""

from __future__ import annotations

import numpy as np
import pytest
from faultkit import ROOT, assert_one_line, cli

from hmapsearch.common import guards
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario, load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments import experiment
from hmapsearch.experiments.experiment import run_experiment
from hmapsearch.sim import run_trial

TABLE1 = ROOT / "scenarios" / "paper" / "table1.toml"


def test_a_huge_map_is_refused_with_the_estimate(tmp_path):
    p = tmp_path / "big.toml"
    p.write_text("[map]\nn = 100000\n")
    assert_one_line(cli("run", p, "--out", tmp_path / "o"), "map.n = 100000: one trial on a "
                    "100000 x 100000 map needs about 1.2 TB", "HMAPSEARCH_MAX_MEMORY=2T")
    assert not (tmp_path / "o").exists()


def test_the_limit_can_be_lowered_and_raised(monkeypatch):
    sc = Scenario().override({"map.n": 300})
    monkeypatch.setenv(guards.MEMORY_ENV, "5M")
    with pytest.raises(HmapsearchError, match=r"map.n = 300: .* needs about 10.4 MB, more than "
                                              r"the 5.0 MB of memory allowed by "
                                              r"HMAPSEARCH_MAX_MEMORY"):
        build_setup(sc)
    monkeypatch.setenv(guards.MEMORY_ENV, "20M")
    build_setup(sc)
    monkeypatch.setenv(guards.MEMORY_ENV, "lots")
    with pytest.raises(HmapsearchError, match="HMAPSEARCH_MAX_MEMORY must be a size"):
        build_setup(sc)


def test_a_npy_header_is_read_before_the_array(tmp_path, monkeypatch):
    path = tmp_path / "h.npy"
    h = np.zeros((400, 400))
    h[200] = 1.0
    np.save(path, h)
    sc = tmp_path / "a.toml"
    sc.write_text('[map]\nkind = "array"\nfile = "h.npy"\n[density]\nlast_known = [10, 200.5]\n')
    monkeypatch.setenv(guards.MEMORY_ENV, "10M")
    loads = []
    monkeypatch.setattr(np, "load", lambda *a, **k: loads.append(a) or 1 / 0)
    with pytest.raises(HmapsearchError, match=r"map.file 'h.npy': one trial on a 400 x 400 map "
                                              r"needs about 18.6 MB"):
        build_setup(load_scenario(sc))
    # a header that promises more than the file holds
    with open(path, "r+b") as fh:
        fh.truncate(path.stat().st_size // 2)
    with pytest.raises(HmapsearchError, match=r"the file is truncated: its header gives a "
                                              r"\(400, 400\) float64 array of 1.3 MB"):
        build_setup(load_scenario(sc))
    (tmp_path / "h.npy").write_bytes(b"\x93NUMPY not really")
    with pytest.raises(HmapsearchError, match=r"cannot read a \.npy array"):
        build_setup(load_scenario(sc))
    assert loads == []  # np.load was never reached


def test_recorded_snapshots_are_sized_before_recording(monkeypatch):
    sc = Scenario().override({"run.snapshots": list(range(0, 400)), "run.max_steps": 300})
    setup = build_setup(sc)
    monkeypatch.setenv(guards.MEMORY_ENV, "10M")
    with pytest.raises(HmapsearchError, match=r"run.snapshots and run.max_steps: recording 400 "
                                              r"density snapshot\(s\) of 56 x 56 cells"):
        run_trial(setup, 0, record=True)
    run_trial(setup, 0)  # unrecorded: no snapshots, nothing to refuse


def test_trial_counts_and_sweeps_are_refused_before_they_are_made(tmp_path):
    assert_one_line(cli("mc", TABLE1, "--trials", 10**12, "--no-progress"),
                    "--trials 1000000000000: 1000000000000 trial(s) of 12 variant(s) needs about")
    p = tmp_path / "sweep.toml"
    values = ", ".join(str(i) for i in range(1000))
    p.write_text(f'[sweep]\n"run.seed" = [{values}]\n"run.max_steps" = [{values}]\n'
                 f'"target.speed" = [{", ".join(str(i / 10000) for i in range(1000))}]\n')
    assert_one_line(cli("mc", p, "--no-progress"), "[sweep] over run.seed, run.max_steps, "
                    "target.speed: 1000000000 combinations needs about 2.0 TB")


def test_workers_are_capped_at_the_tasks_and_refused_beyond_memory(tmp_path, monkeypatch):
    sc = load_scenario(TABLE1)
    assert guards.check_workers(16, 3, 0) == 3 and guards.check_workers(2, 0, 0) == 1
    started = []
    monkeypatch.setattr(experiment, "LocalBackend", lambda n: started.append(n) or 1 / 0)
    res = run_experiment(sc, trials=8, variants=["ppp/1"], workers=16, progress=False)
    assert started == [] and res.ran == 8  # one chunk: one worker, in this process
    with pytest.raises(ZeroDivisionError):
        run_experiment(sc, trials=40, variants=["ppp/1"], workers=16, progress=False)
    assert started == [5]  # 40 trials are 5 chunks of 8
    monkeypatch.setenv(guards.MEMORY_ENV, "1G")
    with pytest.raises(HmapsearchError, match=r"--workers 16: 5 worker processes needs about "
                                              r"1.0 GB, more than the 1.0 GB"):
        run_experiment(sc, trials=40, variants=["ppp/1"], workers=16, progress=False)


def test_a_huge_terrain_grid_and_raster_window_are_refused(tmp_path, monkeypatch):
    pytest.importorskip("rasterio")
    from hmapsearch.runs.demo_geo import make_dem, osm_extract
    from hmapsearch.terrain.build import build_terrain, read_vector
    from hmapsearch.terrain.config import load_layers

    pbf = osm_extract()
    w, s, e, n = read_vector(pbf, "roads").total_bounds
    p = tmp_path / "l.toml"
    p.write_text(f'[grid]\ncell = 0.001\n[roads]\nfile = "{pbf}"\n')
    with pytest.raises(HmapsearchError, match=r"grid.cell = 0.001 over an extent of .* a grid of "
                                              r"\d+ x \d+ cells needs about [\d.]+ [TP]B"):
        build_terrain(load_layers(p))
    make_dem(tmp_path / "dem.tif", (w - 0.01, s - 0.01, e + 0.01, n + 0.01), cell_deg=0.0001)
    p.write_text(f'[grid]\ncell = 500.0\n[roads]\nfile = "{pbf}"\n[dem]\nfile = "dem.tif"\n')
    monkeypatch.setenv(guards.MEMORY_ENV, "1M")
    with pytest.raises(HmapsearchError, match=r"dem.file 'dem.tif': a window of \d+ x \d+ raster "
                                              r"cells needs about"):
        build_terrain(load_layers(p))
    monkeypatch.setenv(guards.MEMORY_ENV, "1G")
    tm = build_terrain(load_layers(p))
    assert np.isfinite(tm.factors["slope_deg"]).any()
