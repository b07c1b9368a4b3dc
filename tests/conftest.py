import fcntl
import os

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


def _lock_numba_cache_saves() -> None:
    """Numba saves a compiled signature by reading a function's cache index, adding the entry
    (naming its data file by the first free number) and rewriting the index, with no lock: two
    processes saving two signatures of one function at once can leave one entry naming the
    other's data file (numba issue 10128). ``make test`` (``TEST_WORKERS = 2``) runs two test
    processes on one cache (pytest-xdist), so each test process, and every pool worker it
    forks, takes a file lock of the cache folder around a save."""
    from numba.core.caching import IndexDataCacheFile

    save = IndexDataCacheFile.save
    if getattr(save, "locked", False):
        return

    def locked_save(self, key, data):
        with open(os.path.join(self._cache_path, ".save.lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
            return save(self, key, data)

    locked_save.locked = True
    IndexDataCacheFile.save = locked_save


_lock_numba_cache_saves()


def pytest_configure(config):
    """The whole test session (both test processes of ``make test``, by the session's id,
    and every command a test starts) is one run for the compile announcements
    (``jitcache.RUN_ENV``), and it has announced every kernel group already: on a cold cache
    a test that reads a command's one-line error reads that line alone, whichever test
    compiles first (``tests/test_commands.py`` checks the announcements on a cache folder
    of its own)."""
    from pathlib import Path

    from hmapsearch.common import jitcache

    uid = str(getattr(config, "workerinput", {}).get("testrunuid", ""))
    run = "tests" + (uid if uid.isalnum() else str(os.getpid()))
    os.environ[jitcache.RUN_ENV] = run
    jitcache.configure()
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if folder and Path(folder).is_dir():
        for _, group in jitcache.GROUPS:
            (Path(folder) / f"announced-{group}-{run}").touch()


def _compile_each_signature_once() -> None:
    """Two test processes on one cold cache (``make test``: ``TEST_WORKERS = 2``) would each
    compile a kernel both need at once. Each test process (and every pool worker it forks) takes a
    file lock per cached function and signature around its compile: the second to ask waits
    for the first, then loads the kernel from the cache. A compile holds the locks of its
    callers' compiles too; the call graph has no cycle, so no two processes wait on each
    other."""
    import hashlib
    import time

    from numba.core import sigutils
    from numba.core.caching import NullCache
    from numba.core.dispatcher import Dispatcher

    from hmapsearch.common.jitcache import foreign_signature

    compile_ = Dispatcher.compile
    if getattr(compile_, "locked", False):
        return
    held: set[str] = set()  # this process's (a recursive compile does not wait on itself)

    def locked_compile(self, sig):
        args, _ = sigutils.normalize_signature(sig)
        cache = self._cache
        fn = self.py_func
        key = hashlib.sha1(f"{fn.__module__}.{fn.__qualname__}{args}".encode()).hexdigest()
        if (key in held or tuple(args) in self.overloads or isinstance(cache, NullCache)
                or foreign_signature(args)):
            return compile_(self, sig)
        folder = os.path.join(cache._cache_path, ".compile-locks")
        os.makedirs(folder, exist_ok=True)
        with open(os.path.join(folder, key[:20]), "a") as lock:
            give_up = time.monotonic() + 900  # a stuck holder: compile here after all
            while time.monotonic() < give_up:
                try:
                    fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # freed as it closes
                    break
                except BlockingIOError:
                    time.sleep(0.05)
            held.add(key)
            try:
                return compile_(self, sig)
            finally:
                held.discard(key)

    locked_compile.locked = True
    Dispatcher.compile = locked_compile


_compile_each_signature_once()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True)
def _raise_on_float_errors():
    old = np.seterr(all="raise")
    yield
    np.seterr(**old)


@pytest.fixture
def keep_figures(monkeypatch):
    """``keep_figures(module, write=False)``: the figures ``module.save_figure`` would save are
    kept open for inspection (and written when ``write``); all are closed after the test."""
    kept = []

    def patch(module, write: bool = False):
        def keep(fig, path):
            if write:
                fig.savefig(path)
            kept.append(fig)
            return path

        monkeypatch.setattr(module, "save_figure", keep)
        return kept

    yield patch
    import matplotlib.pyplot as plt

    for fig in kept:
        plt.close(fig)


@pytest.fixture
def engines_agree():
    """``engines_agree(setup, n, target_path=False)``: trials ``0 .. n-1`` (root seed 7) give
    the same records and vehicle paths (and target paths) on the compiled and Python loops."""
    from hmapsearch.sim import run_trial, trial_seed

    def check(setup, n: int, target_path: bool = False) -> None:
        for i in range(n):
            a = run_trial(setup, trial_seed(7, i), record=True, engine="compiled")
            b = run_trial(setup, trial_seed(7, i), record=True, engine="python")
            assert a.record() == b.record()
            np.testing.assert_array_equal(a.paths, b.paths)
            if target_path:
                np.testing.assert_array_equal(a.target_path, b.target_path)
            if a.weights is not None or b.weights is not None:  # a mixture's weights
                np.testing.assert_array_equal(a.weights, b.weights)

    return check


@pytest.fixture
def mc_on_one_and_two_workers():
    """``mc_on_one_and_two_workers(scenario, engine=None)``: eight trials of ``mc`` give the
    same records on one worker and on two (in chunks of 3), and each record is the one
    ``run_trial`` gives for that trial's seed (on ``engine``, the default one if ``None``)."""
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.experiments.experiment import run_experiment
    from hmapsearch.sim import run_trial, trial_seed

    def rows(r):
        return [{k: v for k, v in d.items() if k != "seconds"} for d in r.records["default"]]

    def check(sc, engine: str | None = None) -> None:
        one = rows(run_experiment(sc, trials=8, workers=1, progress=False))
        two = rows(run_experiment(sc, trials=8, workers=2, progress=False, chunk=3))
        assert one == two and len(one) == 8
        setup = build_setup(sc)
        kw = {} if engine is None else {"engine": engine}
        for i, row in enumerate(one):
            want = run_trial(setup, trial_seed(sc.run.seed, i), **kw).record()
            assert {k: row[k] for k in want} == want

    return check
