import io
import json
import subprocess
import sys
from collections import namedtuple

from numba import njit

from hmapsearch import __version__
from hmapsearch.common import jitcache


def test_version():
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "--version"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == f"hmapsearch {__version__}"


def _probe(module, offset=1):
    def probe(x):
        return x + offset

    probe.__module__ = module
    return probe


def test_compiling_is_announced_once_per_kernel_group_and_run(tmp_path, monkeypatch):
    # a cache miss of one of the package's kernels prints one line per group, once per run (a
    # command and its workers), with the seconds the group took here the last time (kept
    # beside the folders); a later run that misses the cache again prints again
    cache = tmp_path / "numba-x"
    cache.mkdir()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    monkeypatch.setenv(jitcache.RUN_ENV, "run1")
    monkeypatch.setattr(jitcache, "_registered", [])
    (tmp_path / "compile-seconds.json").write_text('{"trial": 42.4}')
    err = io.StringIO()
    jitcache.announce_compiles(err)
    try:
        assert njit(_probe("hmapsearch.probe"))(1) == 2  # compiled now: no cache
        assert njit(_probe("hmapsearch.probe", 2))(2.5) == 4.5
        assert err.getvalue() == ("hmapsearch: compiling the trial kernels for this kind of run, "
                                  "about 42 s on this machine; later runs of its kind start at "
                                  "once\n")
        assert njit(_probe("hmapsearch.env.probe"))(1) == 2  # another group: its own line
        assert err.getvalue().splitlines()[1] == (
            "hmapsearch: compiling the environment kernels for this kind of run, about "
            f"{jitcache.DEFAULT_SECONDS['environment']} s on 2 cores; later runs of its kind "
            "start at once")
        assert {p.name for p in cache.glob("announced*")} == {"announced-trial-run1",
                                                              "announced-environment-run1"}
        inner = njit(_probe("hmapsearch.density.particles"))

        def calls(x):
            return inner(x) + 1

        calls.__module__ = "hmapsearch.forecast.probe"
        assert njit(calls)(1) == 3  # the inner kernel compiled for the outer: one line
        assert [line.split()[3] for line in err.getvalue().splitlines()] == [
            "trial", "environment", "forecast"]
        times = json.loads((tmp_path / "compile-seconds.json").read_text())
        assert set(times) == {"trial", "environment", "forecast"}
        assert times["trial"] < 42  # measured now

        monkeypatch.setattr(jitcache, "_registered", [])
        err2 = io.StringIO()
        jitcache.announce_compiles(err2)
        assert njit(lambda x: x * 2)(2) == 4  # not the package's: no message
        assert njit(_probe("hmapsearch.probe", 3))(3.0 + 1j) == 6.0 + 1j  # announced already
        assert err2.getvalue() == ""  # in this run (a worker of it, say)

        monkeypatch.setattr(jitcache, "_registered", [])
        monkeypatch.setenv(jitcache.RUN_ENV, "run2")  # a later command
        err3 = io.StringIO()
        jitcache.announce_compiles(err3)
        assert njit(_probe("hmapsearch.probe", 4))(4) == 8  # a configuration new to the cache
        assert err3.getvalue().startswith(
            "hmapsearch: compiling the trial kernels for this kind of run")
    finally:
        from numba.core import event

        for listener in jitcache._registered:
            event.unregister("numba:compile", listener)


def test_kernel_groups_by_module():
    assert jitcache.group_of("hmapsearch.sim.steps") == "trial"
    assert jitcache.group_of("hmapsearch.env.kernels") == "environment"
    assert jitcache.group_of("hmapsearch.density.particles") == "particle"
    assert jitcache.group_of("hmapsearchx.y") is None
    assert jitcache.group_of("numba.core") is None


def test_an_in_process_command_leaves_no_compile_listener(tmp_path, monkeypatch, capsys):
    # cli.main run in-process (as tests/test_catalog.py does) used to leave its listener
    # registered: it then announced, and took the marker file of, a later cache miss
    from hmapsearch.cli.main import main

    monkeypatch.setattr(jitcache, "_registered", [])
    assert main(["scenarios", "list"]) == 0
    assert jitcache._registered == []
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    capsys.readouterr()

    assert njit(_probe("hmapsearch.probe"))(1) == 2  # a cache miss of the package's after it
    assert "compiling" not in capsys.readouterr().err
    assert not list(tmp_path.glob("announced-trial*"))


Foreign = namedtuple("Foreign", ["x"])  # a class of this test module: foreign to the package


def test_a_signature_with_a_foreign_type_stays_out_of_the_cache():
    # one index per function holds every cached signature; one naming a class another process
    # cannot import makes the whole index fail to load there
    def twice(p):
        return p[0] * 2

    disp = njit(cache=True)(twice)
    jitcache.package_only({"twice": disp})
    assert disp((1.5,)) == 3.0 and disp(Foreign(2.0)) == 4.0
    assert jitcache.foreign_signature(disp.signatures[1])
    assert not jitcache.foreign_signature(disp.signatures[0])
    cached = list(disp._cache._cache_file._load_index())
    assert [key[0] for key in cached] == [disp.signatures[0]]


def test_a_group_never_measured_gets_no_figure(monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)  # no cache folder: nothing recorded
    assert jitcache.message("forecast") == ("hmapsearch: compiling the forecast kernels for this "
                                             "kind of run; later runs of its kind start at once")
    assert jitcache.message("trial").endswith(
        f"about {jitcache.DEFAULT_SECONDS['trial']} s on 2 cores; later runs of its kind start "
        "at once")


def test_a_numba_cache_save_holds_the_lock_of_its_folder(tmp_path, monkeypatch):
    # make test (TEST_WORKERS = 2) runs two test processes on one cache: a save (read the index,
    # add the entry, rewrite it) holds the folder's lock: two saves of one function cannot
    # interleave
    import fcntl

    from numba.core.caching import IndexDataCacheFile

    held = []

    def probe(self, overloads):  # inside the save: may another open file take the lock?
        with open(tmp_path / ".save.lock") as other:
            try:
                fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                held.append(True)
            else:
                held.append(False)

    monkeypatch.setattr(IndexDataCacheFile, "_save_index", probe)
    monkeypatch.setattr(IndexDataCacheFile, "_save_data", lambda self, name, data: None)
    IndexDataCacheFile(str(tmp_path), "probe", (0, 0)).save(("key",), b"data")
    assert held == [True]
