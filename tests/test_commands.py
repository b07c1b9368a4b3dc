import io
import subprocess
import sys
from collections import namedtuple

from numba import njit

from hmapsearch import __version__, _jitcache


def test_version():
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "--version"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == f"hmapsearch {__version__}"


def test_compiling_is_announced_once(tmp_path, monkeypatch):
    # a cache miss of one of the package's kernels prints one line, once per cache folder
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(_jitcache, "_registered", [])
    err = io.StringIO()
    _jitcache.announce_compiles(err)
    try:
        def probe(x):
            return x + 1

        probe.__module__ = "hmapsearch.probe"
        assert njit(probe)(1) == 2  # compiled now: no cache
        assert njit(probe)(2.5) == 3.5
        assert err.getvalue() == _jitcache.MESSAGE + "\n"
        assert (tmp_path / "announced").exists()

        def other(x):  # not the package's: no message
            return x * 2

        monkeypatch.setattr(_jitcache, "_registered", [])
        err2 = io.StringIO()
        _jitcache.announce_compiles(err2)
        assert njit(other)(2) == 4
        assert err2.getvalue() == ""
        assert njit(probe)(3.0 + 1j) == 4.0 + 1j  # the package's, but announced already
        assert err2.getvalue() == ""
    finally:
        from numba.core import event

        for listener in _jitcache._registered:
            event.unregister("numba:compile", listener)


def test_an_in_process_command_leaves_no_compile_listener(tmp_path, monkeypatch, capsys):
    # cli.main run in-process (as tests/test_catalog.py does) used to leave its listener
    # registered: it then announced, and took the marker file of, a later cache miss
    from hmapsearch.cli import main

    monkeypatch.setattr(_jitcache, "_registered", [])
    assert main(["scenarios", "list"]) == 0
    assert _jitcache._registered == []
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    capsys.readouterr()

    def probe(x):
        return x + 1

    probe.__module__ = "hmapsearch.probe"
    assert njit(probe)(1) == 2  # a cache miss of the package's after the command
    assert _jitcache.MESSAGE not in capsys.readouterr().err
    assert not (tmp_path / "announced").exists()


Foreign = namedtuple("Foreign", ["x"])  # a class of this test module: foreign to the package


def test_a_signature_with_a_foreign_type_stays_out_of_the_cache():
    # one index per function holds every cached signature; one naming a class another process
    # cannot import makes the whole index fail to load there
    def twice(p):
        return p[0] * 2

    disp = njit(cache=True)(twice)
    _jitcache.package_only({"twice": disp})
    assert disp((1.5,)) == 3.0 and disp(Foreign(2.0)) == 4.0
    assert _jitcache.foreign_signature(disp.signatures[1])
    assert not _jitcache.foreign_signature(disp.signatures[0])
    cached = list(disp._cache._cache_file._load_index())
    assert [key[0] for key in cached] == [disp.signatures[0]]
