"""Class 5, OS errors and half-written files: a full disk, a file-size limit, read-only and
immutable folders, output paths of the wrong kind, a closed stdout, files that are not UTF-8, a
damaged Numba cache, a damaged store page. Each is one line, exit 2; outputs are whole or
absent; output options are checked before any trial runs."""

from __future__ import annotations

import importlib.util
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from faultkit import ROOT, assert_one_line, cli

from hmapsearch.errors import HmapsearchError

FIG4 = ROOT / "scenarios" / "paper" / "fig4.toml"
TABLE1 = ROOT / "scenarios" / "paper" / "table1.toml"
MC = ["--trials", "4", "--workers", "1", "--no-progress", "--variant", "ppp/1"]


def assert_whole(folder: Path) -> None:
    """No temporary file is left, and every output there is complete."""
    for f in Path(folder).rglob("*"):
        assert ".tmp" not in f.name, f
        data = f.read_bytes() if f.is_file() else None
        if f.suffix == ".png":
            assert data.endswith(b"IEND\xaeB`\x82"), f
        elif f.suffix == ".gif":
            assert data.endswith(b";"), f
        elif f.suffix == ".json":
            json.loads(data)


def _fill(disk: Path, leave: int) -> None:
    """Fill the disk, then free ``leave`` bytes."""
    f = disk / "filler"
    with open(f, "wb", buffering=0) as fh:
        try:
            while True:
                fh.write(b"\0" * 4096)
        except OSError:
            pass
    with open(f, "r+b") as fh:
        fh.truncate(max(f.stat().st_size - leave, 0))


def test_a_full_disk_is_one_line_and_leaves_whole_files(small_disk, tmp_path):
    out = small_disk / "o"
    _fill(small_disk, 150_000)
    assert_one_line(cli("run", FIG4, "--out", out, "--no-gif"), f"{out}/",
                    ": No space left on device")
    assert_whole(out)
    _fill(small_disk, 0)
    assert_one_line(cli("mc", TABLE1, *MC, "--store", small_disk / "s.sqlite"), "--store",
                    "database or disk is full")
    assert not (small_disk / "s.sqlite").exists()  # no empty store left to trip on later


def _fsize_limit(nbytes: int):
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


def test_a_file_size_limit_is_one_line_and_leaves_whole_files(tmp_path):
    assert cli("run", FIG4, "--out", tmp_path / "warm", "--no-gif").returncode == 0
    out = tmp_path / "o"
    proc = cli("run", FIG4, "--out", out, preexec_fn=_fsize_limit(60_000))  # like ulimit -f
    assert_one_line(proc, "File too large")
    assert_whole(out)
    assert not (out / "search.gif").exists()


def test_read_only_and_immutable_folders_are_refused_before_any_trial(tmp_path, make_readonly):
    ro = tmp_path / "ro"
    ro.mkdir()
    make_readonly(ro)
    assert_one_line(cli("run", FIG4, "--out", ro / "o"), f"--out '{ro / 'o'}': cannot write in")
    st = tmp_path / "s.sqlite"
    assert_one_line(cli("mc", TABLE1, *MC, "--store", st, "--csv", ro / "t.csv"),
                    "--csv", "cannot write in")
    assert not st.exists()  # refused before the store was even made
    assert_one_line(cli("mc", TABLE1, *MC, "--store", ro / "s.sqlite"), "--store",
                    "cannot write in")


def test_a_readme_in_a_read_only_folder_is_named_and_left_whole(tmp_path, make_readonly):
    """``results readme`` names the README it cannot write (not its temporary file)."""
    from hmapsearch.experiments.results import markers

    ro, parts = tmp_path / "ro", tmp_path / "parts"
    ro.mkdir()
    parts.mkdir()
    begin, end = markers("particles")
    text = f"# x\n{begin}\nold\n{end}\n"
    (ro / "README.md").write_text(text)
    (parts / "reproduce.md").write_text("new\n")
    (parts / "reproduce.json").write_text(json.dumps({"block": "particles"}))
    make_readonly(ro)
    proc = cli("results", "readme", ro / "README.md", parts)
    assert_one_line(proc, f"{ro / 'README.md'}: ")
    assert ".tmp" not in proc.stderr, proc.stderr
    assert (ro / "README.md").read_text() == text


def test_output_paths_of_the_wrong_kind_are_refused_before_any_trial(tmp_path):
    (tmp_path / "afile").write_text("x")
    assert_one_line(cli("run", FIG4, "--out", tmp_path / "afile"), "is a file, not a folder")
    assert_one_line(cli("run", FIG4, "--out", tmp_path / "afile" / "sub"), "is not a folder")
    (tmp_path / "adir").mkdir()
    st = tmp_path / "s.sqlite"
    assert_one_line(cli("mc", TABLE1, *MC, "--store", st, "--csv", tmp_path / "adir"),
                    "--csv", "is a folder, not a file")
    assert_one_line(cli("mc", TABLE1, *MC, "--store", tmp_path / "adir"),
                    "--store", "is a folder")
    assert_one_line(cli("mc", TABLE1, *MC, "--csv", tmp_path / "t.csv"),
                    "--csv and --parquet export a --store: give one")
    assert not st.exists()


def test_demo_field_out_naming_a_file_is_refused_naming_the_flag(tmp_path):
    """As for ``demo`` and ``demo-geo``: the file is named with ``--out`` and left alone."""
    (tmp_path / "afile").write_text("x")
    assert_one_line(cli("demo-field", "--out", tmp_path / "afile"), "--out",
                    "is a file, not a folder")
    assert (tmp_path / "afile").read_text() == "x"


def test_a_name_too_long_for_the_file_system_is_refused_naming_the_flag(tmp_path):
    """A file name longer than the file system takes: one line naming the flag, before any
    trial (the check's own stat of the name raised, and the line named only the path)."""
    long = "a" * 300
    assert_one_line(cli("forecast", TABLE1, "--trials", "2", "--plot",
                        tmp_path / f"{long}.png"), "--plot", "File name too long")
    assert_one_line(cli("run", FIG4, "--out", tmp_path / long), "--out",
                    "File name too long")


def test_a_closed_stdout_is_one_line(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "hmapsearch.cli", "mc", str(TABLE1), *MC,
                             "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    proc.stdout.close()  # like `| head` that has already gone
    err = proc.stderr.read()
    assert proc.wait(timeout=300) == 2, err
    assert err.count("\n") == 1 and "broken pipe" in err and "Exception ignored" not in err


def test_files_that_are_not_utf8_are_one_line(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes('name = "café"\n'.encode("latin-1"))
    assert_one_line(cli("mc", p, "--no-progress"), "not UTF-8 text (byte 0xe9 at offset 11)")
    pytest.importorskip("rasterio")
    assert_one_line(cli("hmap", "build", p, "--out", tmp_path / "h.tif"),
                    "layers", "not UTF-8 text")


def test_a_damaged_numba_cache_says_which_folder_to_delete(tmp_path):
    from hmapsearch.common import jitcache
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.scenario import Scenario
    from hmapsearch.sim import run_trials, trial_seed

    run_trials(build_setup(Scenario()), [trial_seed(0, 0)])  # the kernels are in the cache
    cache = tmp_path / "numba"
    shutil.copytree(jitcache.cache_dir(), cache)
    damaged = 0
    for f in cache.rglob("*.nbi"):
        with open(f, "r+b") as fh:
            fh.truncate(30)
        damaged += 1
    assert damaged
    assert_one_line(cli("mc", TABLE1, *MC, env={"NUMBA_CACHE_DIR": str(cache)}),
                    f"the Numba cache of compiled kernels in '{cache}' cannot be used",
                    "delete that folder and run again")


def test_a_damaged_store_page_is_one_line(tmp_path):
    from hmapsearch.config.scenario import load_scenario
    from hmapsearch.experiments.experiment import run_experiment, store_digest
    from hmapsearch.experiments.store import Store

    sc = load_scenario(TABLE1)
    st = tmp_path / "s.sqlite"
    db = Store(st, store_digest(sc), sc.name)
    db.add([{"variant": "ppp/1", "trial": i, "found": 1, "T": 3, "k_detect": 3, "k_arrival": 0,
             "steps": 4, "false_alarms": 0, "static_found": 0, "seconds": 0.0}
            for i in range(4000)])
    db.close()
    with open(st, "r+b") as fh:  # overwrite pages in the middle of the trials table
        fh.seek(os.path.getsize(st) // 2)
        fh.write(b"\xff" * 8192)
    assert_one_line(cli("mc", TABLE1, *MC, "--store", st), "--store", "malformed",
                    ".recover")
    with pytest.raises(HmapsearchError, match="malformed"):
        run_experiment(sc, trials=5000, variants=["ppp/1"], workers=1, store=str(st),
                       progress=False)


def test_every_writer_goes_through_a_temporary_file(tmp_path, monkeypatch):
    """The rename that completes a write fails (as on a full disk): each target keeps its old
    contents and no temporary file is left."""
    import types

    from hmapsearch.common import outputs
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.scenario import Scenario
    from hmapsearch.experiments.store import export_csv, export_parquet
    from hmapsearch.hmap import cross
    from hmapsearch.runs.runner import write_record
    from hmapsearch.sim import run_trial
    from hmapsearch.viz import plot

    def refuse(src, dst):
        raise OSError(28, "No space left on device")

    sc = Scenario().override({"run.max_steps": 10})
    setup = build_setup(sc)
    result = run_trial(setup, 0, record=True)
    row = {"variant": "v", "trial": 0, "found": 1, "T": 1, "k_detect": 1, "k_arrival": 0,
           "steps": 2, "false_alarms": 0, "static_found": 0, "seconds": 0.1}
    h = cross(8, 1)
    writers = {
        "t.csv": lambda p: export_csv([row], p),
        "t.json": lambda p: write_record(sc, setup, result, p),
        "f.png": lambda p: plot.fig1_hmaps([h], p, titles=("x",)),
        "a.gif": lambda p: plot.animate_search(h, [h.values] * 2, np.zeros((2, 1, 2), int),
                                              np.zeros((2, 2)), p),
    }
    if importlib.util.find_spec("pyarrow"):
        writers["t.parquet"] = lambda p: export_parquet([row], p)
    if importlib.util.find_spec("rasterio") and importlib.util.find_spec("xarray"):
        writers.update(_gis_writers(h))
    monkeypatch.setattr(outputs, "os", types.SimpleNamespace(**{**vars(os), "replace": refuse}))
    for name, write in writers.items():
        target = tmp_path / name
        target.write_bytes(b"old")
        with pytest.raises(OSError, match="No space left"):
            write(target)
        assert target.read_bytes() == b"old", name
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(writers)


def _gis_writers(h):
    from rasterio.crs import CRS
    from rasterio.transform import from_origin

    from hmapsearch.terrain.build import TerrainMap
    from hmapsearch.terrain.io import write_geojson, write_geotiff, write_netcdf

    tm = TerrainMap(hmap=h, crs=CRS.from_epsg(32635).to_wkt(),
                    transform=from_origin(500000, 6650080, 10, 10), cell=10.0,
                    extent=(500000, 6650000, 500080, 6650080))
    t = {"start_time": "2004-06-30T12:00:00Z", "step_seconds": 1.0}
    return {"h.tif": lambda p: write_geotiff(p, h.values, tm),
            "d.nc": lambda p: write_netcdf(p, {0: h.values}, tm, **t),
            "p.geojson": lambda p: write_geojson(p, tm, np.zeros((2, 1, 2), int), ["converging"],
                                                np.zeros((2, 2)), None, **t)}


FIELD = "examples/field-mission"
#: The order ``plan`` writes its files in (see hmapsearch.field.outputs).
PLAN_ORDER = ("tracks.geojson", "tracks.kml", "uav1.plan", "uav2.plan", "success.csv",
              "success.png", "density.tif", "density.nc")


def _plan_files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture
def field_plan(tmp_path):
    """A plan of the shipped field mission in ``tmp_path / "plan"``: its files."""
    for mod in ("rasterio", "netCDF4"):
        pytest.importorskip(mod)
    proc = cli("plan", FIELD, "--out", tmp_path / "plan")
    assert proc.returncode == 0, proc.stderr
    return _plan_files(tmp_path / "plan")


def test_a_netcdf_file_size_limit_is_one_line_and_leaves_no_half_plan(field_plan, tmp_path):
    """``ulimit -f`` below the NetCDF file's size (HDF5 says only "HDF error"): one line with
    the real cause naming the file; no half plan folder, an earlier plan left whole."""
    sizes = {n: len(b) for n, b in field_plan.items()}
    # above every file written before the NetCDF one (those after it, map.png say, may be as
    # large: the NetCDF file fails first)
    limit = max(sizes[n] for n in PLAN_ORDER[:-1]) + 4096
    assert limit < sizes["density.nc"]  # the NetCDF file is the first that cannot be written
    for out in (tmp_path / "new", tmp_path / "plan"):
        proc = cli("plan", FIELD, "--out", out, preexec_fn=_fsize_limit(limit))
        assert_one_line(proc, f"{out / 'density.nc'}: File too large")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan"]  # nothing half, no tmp
    assert _plan_files(tmp_path / "plan") == field_plan


def test_a_full_disk_under_a_netcdf_file_is_one_line_with_the_cause(field_plan, small_disk):
    """A disk that fills while the NetCDF file is written (HDF5 reported it as "Permission
    denied", naming the temporary file): one line, the real cause, no plan folder."""
    page = 4096
    before = sum(-(-len(field_plan[n]) // page) * page for n in PLAN_ORDER[:-1])
    _fill(small_disk, before + len(field_plan["density.nc"]) // 2)
    out = small_disk / "plan"
    proc = cli("plan", FIELD, "--out", out)
    assert_one_line(proc, f"{out}/", "No space left on device")
    assert "Permission denied" not in proc.stderr and ".tmp" not in proc.stderr
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler"]


def test_a_folder_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """``atomic_folder``: a new folder by one rename, files moved into an existing one (others
    left), nothing left by an error, errors naming the folder's files, ``.`` as a target."""
    from hmapsearch.common.outputs import atomic_folder, write_text

    out = tmp_path / "o"
    with atomic_folder(out) as tmp:
        write_text(tmp / "a.txt", "1")
    assert [p.name for p in tmp_path.iterdir()] == ["o"] and (out / "a.txt").read_text() == "1"
    (out / "mine.txt").write_text("mine")
    with pytest.raises(OSError, match="No space left") as exc, atomic_folder(out) as tmp:
        write_text(tmp / "a.txt", "2")
        raise OSError(28, "No space left on device", str(tmp / "b.txt"))
    assert exc.value.filename == str(out / "b.txt")  # the folder's file, not the temporary one
    assert (out / "a.txt").read_text() == "1" and [p.name for p in tmp_path.iterdir()] == ["o"]
    with atomic_folder(out, stale=["a.txt", "../o", "mine.txt/.."]) as tmp:
        write_text(tmp / "c.txt", "3")
    assert sorted(p.name for p in out.iterdir()) == ["c.txt", "mine.txt"]
    monkeypatch.chdir(out)
    with atomic_folder(".") as tmp:
        write_text(tmp / "d.txt", "4")
    assert sorted(p.name for p in out.iterdir()) == ["c.txt", "d.txt", "mine.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]


def test_a_folder_whose_parent_is_read_only_is_written_from_inside(tmp_path, make_readonly):
    from hmapsearch.common.outputs import atomic_folder, write_text

    parent = tmp_path / "ro"
    out = parent / "o"
    out.mkdir(parents=True)
    make_readonly(parent)
    with atomic_folder(out) as tmp:
        write_text(tmp / "a.txt", "1")
    assert [p.name for p in out.iterdir()] == ["a.txt"]


def test_gis_writers_on_a_full_disk_raise_the_cause_and_leave_nothing(small_disk, capfd):
    """GDAL went on after a full disk with messages on stderr and a broken GeoTIFF; HDF5 said
    "Permission denied" or "HDF error". Each is an OSError naming the file, stderr quiet."""
    pytest.importorskip("rasterio")
    pytest.importorskip("netCDF4")
    import errno

    from hmapsearch.hmap import cross

    writers = _gis_writers(cross(8, 1))
    _fill(small_disk, 0)
    capfd.readouterr()
    for name in ("h.tif", "d.nc"):
        with pytest.raises(OSError) as exc:
            writers[name](small_disk / name)
        assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(small_disk / name)
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler"]
    assert capfd.readouterr().err == ""


def test_write_failure_finds_the_cause_or_names_the_library(tmp_path):
    from hmapsearch.common.outputs import write_failure

    exc = write_failure(tmp_path / "d.nc", tmp_path / ".d.tmp.nc", 10, RuntimeError("HDF error"),
                        "the NetCDF library")
    assert isinstance(exc, HmapsearchError)
    assert str(exc) == (f"{tmp_path / 'd.nc'}: the NetCDF library could not write the file: "
                        "HDF error")
