"""Where Numba keeps the compiled kernels: a folder keyed by a hash of this package's sources.

Numba's own cache checks only the file that defines a function. A compiled trial loop that
inlines kernels from other modules would survive a change to those modules and run stale code.
Keying the cache folder by the hash of every source file of the package makes any change start
a fresh cache. A ``NUMBA_CACHE_DIR`` set by the user is left alone.

The cache is trusted: Numba unpickles its files. A damaged one is reported with the folder to
delete (:func:`guard`).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import pickle
import sys
from collections.abc import Iterator
from pathlib import Path


def configure() -> None:
    """Point Numba's cache at the folder keyed by this package's sources."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    root = Path(__file__).resolve().parents[1]  # the package
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "hmapsearch" / f"numba-{digest.hexdigest()[:16]}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # not writable: Numba's default (beside the sources) stays
    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # read by Numba when it is imported, here
    # and in worker processes started from here; a Numba imported already is told directly
    # (importing it here would load it for commands that compile nothing, such as --help)

    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = str(folder)



#: Top-level packages whose types a cached signature may hold (besides the standard library).
_CACHEABLE = frozenset({"hmapsearch", "numba", "numpy", "llvmlite"})


class _Probe(pickle.Pickler):
    """Pickles a signature as Numba's cache index would, noting any class or function it
    reaches that is defined outside :data:`_CACHEABLE` and the standard library."""

    foreign = False

    def reducer_override(self, obj):
        if isinstance(obj, type) or (callable(obj) and hasattr(obj, "__qualname__")):
            top = (getattr(obj, "__module__", None) or "").partition(".")[0]
            if top and top not in _CACHEABLE and top not in sys.stdlib_module_names:
                self.foreign = True
        return NotImplemented


def foreign_signature(sig) -> bool:
    """Whether a compiled signature holds a type defined outside the package (a density model
    or a planner of the user's, or of a test), or cannot be pickled."""
    probe = _Probe(io.BytesIO(), protocol=pickle.HIGHEST_PROTOCOL)
    try:
        probe.dump(sig)
    except Exception:
        return True
    return probe.foreign


def package_only(namespace: dict) -> None:
    """Keep the signatures that hold a foreign type (:func:`foreign_signature`) of the compiled
    functions in ``namespace`` (a module's globals) out of Numba's cache.

    Numba's cache index of a function pickles every signature it holds; one that names a class
    of a module another process cannot import makes the whole index fail to load there, and a
    class whose module changed would load stale code. Such signatures are compiled in each
    process instead; the package's own stay cached.
    """
    from numba.core.caching import FunctionCache
    from numba.core.registry import CPUDispatcher

    class _PackageCache(FunctionCache):
        def load_overload(self, sig, target_context):
            if foreign_signature(sig):
                return None
            return super().load_overload(sig, target_context)

        def save_overload(self, sig, data):
            if not foreign_signature(sig):
                super().save_overload(sig, data)

    for fn in list(namespace.values()):
        if isinstance(fn, CPUDispatcher) and type(fn._cache) is FunctionCache:
            fn._cache = _PackageCache(fn.py_func)


#: Kernel groups by the module that starts a compile (the first prefix that matches).
GROUPS = (("hmapsearch.env", "environment"), ("hmapsearch.forecast", "forecast"),
          *((f"hmapsearch.density.{m}", "particle") for m in ("particles", "particle_model",
                                                               "pfilter")),
          ("hmapsearch", "trial"))
#: CPU seconds a first compile of a group took on the project's 2-core machine, until this
#: machine has its own figure: ``hmapsearch run paper/fig4 --no-gif`` (trial) and the first
#: ``SearchEnv("scenarios/paper/table1.toml", variant="ppp/3").reset()`` (environment, with
#: its trial kernels), each on an empty ``NUMBA_CACHE_DIR``, user + sys time.
DEFAULT_SECONDS = {"trial": 43, "environment": 37}
_registered: list[object] = []


def group_of(module: str) -> str | None:
    """The kernel group of a compiled function's module, ``None`` outside the package."""
    return next((g for prefix, g in GROUPS if module == prefix or module.startswith(prefix + ".")),
                None)


def _times_file() -> Path | None:
    folder = os.environ.get("NUMBA_CACHE_DIR")
    return Path(folder).parent / "compile-seconds.json" if folder else None


def _measured(group: str) -> float | None:
    """The seconds the last first compile of ``group`` took here (any version's cache)."""
    import json

    path = _times_file()
    try:
        return float(json.loads(path.read_text())[group]) if path else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _record(group: str, seconds: float) -> None:
    import json

    path = _times_file()
    if path is None:
        return
    try:
        times = json.loads(path.read_text()) if path.exists() else {}
        times = times if isinstance(times, dict) else {}
        times[group] = round(seconds, 1)
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        tmp.write_text(json.dumps(times, sort_keys=True))
        os.replace(tmp, path)
    except (OSError, ValueError):
        pass  # only the estimate of the next message is lost


def message(group: str) -> str:
    """The line printed when ``group``'s kernels are first compiled."""
    seconds = _measured(group)
    where = "on this machine" if seconds is not None else "on 2 cores"
    seconds = DEFAULT_SECONDS.get(group) if seconds is None else seconds
    about = "" if seconds is None else f", about {seconds:.0f} s {where}"
    return (f"hmapsearch: compiling the {group} kernels for this kind of run{about}; later runs "
            "of its kind start at once")


#: The run a process belongs to: set by the first process that listens for compiles and
#: inherited by the worker processes it starts, so that one run announces a group once.
RUN_ENV = "HMAPSEARCH_COMPILE_RUN"


_RUN_MADE: list[str] = []  # the run id this process made (it is the run's first process)


def _run_id() -> str:
    """This run's id (:data:`RUN_ENV`), made here when no parent process made one."""
    rid = os.environ.get(RUN_ENV, "")
    if not rid.isalnum():
        import time

        rid = f"{os.getpid()}x{time.time_ns()}"
        os.environ[RUN_ENV] = rid
        _RUN_MADE[:] = [rid]
    return rid


def _claim(group: str) -> bool:
    """True for the first process of a run (:func:`_run_id`: a command and its workers) to
    compile a kernel of ``group`` (a marker file in the cache folder, made atomically). A later
    run that compiles the group again (a configuration the cache does not hold yet) claims it
    anew; the run's first process removes the marker as it exits."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if not folder:
        return True
    marker = Path(folder) / f"announced-{group}-{_run_id()}"
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    except OSError:
        return True
    import atexit
    import time

    if _RUN_MADE == [_run_id()]:  # not a worker's: the workers may still compile
        pid = os.getpid()
        atexit.register(lambda: os.getpid() == pid and marker.unlink(missing_ok=True))
    for old in Path(folder).glob("announced-*"):  # a worker's, or a killed run's: after a day
        with contextlib.suppress(OSError):
            if time.time() - old.stat().st_mtime > 86400:
                old.unlink()
    return True


class _Ticker:
    """The seconds spent compiling, rewritten on one line of a terminal once a second."""

    def __init__(self, stream, label: str, before: float = 0.0):
        import threading

        self.stream, self.label, self.before = stream, label, before
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        import time

        t0 = time.monotonic()
        while not self.stop.wait(1.0):
            seconds = self.before + time.monotonic() - t0
            self.stream.write(f"\r  {self.label}: {seconds:.0f} s ")
            self.stream.flush()

    def close(self) -> None:
        self.stop.set()
        self.thread.join()
        self.stream.write("\r\033[K")
        self.stream.flush()


def announce_compiles(stream=None):
    """Print :func:`message` once per kernel group and run, when a kernel of this package is
    compiled rather than loaded from the cache (a Numba ``numba:compile`` event: a cache miss),
    and on a terminal the seconds it has taken so far; the seconds are kept for the next
    message. Worker processes forked from here inherit the listener and the run's id; a marker
    file per group and run in the cache folder lets only the first of them print, and a later
    run that misses the cache again (a configuration compiled for the first time) prints
    again. Returns the listener registered now
    (``None`` when one is already): :func:`announcing` removes it again."""
    import time

    from numba.core import event

    if _registered:
        return None
    _run_id()  # made before any worker starts: the workers inherit it

    class _Announce(event.Listener):
        def __init__(self):
            self.depth, self.group, self.t0, self.ticker = 0, None, 0.0, None
            self.asked: set[str] = set()
            self.spent: dict[str, float] = {}  # the groups this process announced: seconds

        def on_start(self, ev) -> None:
            self.depth += 1
            if self.depth > 1:
                return  # a callee compiled for the outermost compile: its group's
            disp = (ev.data or {}).get("dispatcher")
            group = group_of(getattr(getattr(disp, "py_func", None), "__module__", "") or "")
            out = stream or sys.stderr
            if group is not None and group not in self.asked:
                self.asked.add(group)
                if _claim(group):
                    print(message(group), file=out, flush=True)
                    self.spent[group] = 0.0
            self.group = group if group in self.spent else None
            if self.group is None:
                return
            self.t0 = time.monotonic()
            if getattr(out, "isatty", lambda: False)():
                self.ticker = _Ticker(out, f"compiling the {group} kernels", self.spent[group])

        def on_end(self, ev) -> None:
            self.depth -= 1
            if self.depth or self.group is None:
                return
            if self.ticker is not None:
                self.ticker.close()
                self.ticker = None
            self.spent[self.group] += time.monotonic() - self.t0
            _record(self.group, self.spent[self.group])
            self.group = None

    listener = _Announce()
    event.register("numba:compile", listener)
    _registered.append(listener)
    return listener


@contextlib.contextmanager
def announcing(stream=None) -> Iterator[None]:
    """:func:`announce_compiles` within the block only: a command run in-process (``cli.main``
    from a test or a notebook) leaves no listener behind to print, or to take the marker file,
    for a later run."""
    listener = announce_compiles(stream)
    try:
        yield
    finally:
        if listener is not None:
            from numba.core import event

            event.unregister("numba:compile", listener)
            _registered.remove(listener)


def cache_dir() -> str:
    """The folder Numba keeps the compiled kernels in."""
    try:
        from numba.core import config

        folder = config.CACHE_DIR
    except ImportError:  # pragma: no cover - numba is a dependency
        folder = ""
    return folder or os.environ.get("NUMBA_CACHE_DIR") or str(
        Path(__file__).resolve().parents[1] / "**" / "__pycache__")


def is_cache_error(exc: BaseException) -> bool:
    """Whether ``exc`` (or an exception it arose from) was raised in Numba's cache code."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        tb = e.__traceback__
        while tb is not None:
            if Path(tb.tb_frame.f_code.co_filename).as_posix().endswith("numba/core/caching.py"):
                return True
            tb = tb.tb_next
        e = e.__cause__ or e.__context__
    return False


@contextlib.contextmanager
def guard() -> Iterator[None]:
    """Turn a failure inside Numba's cache (a damaged or truncated cache file, a full disk)
    into one line that says which folder to delete."""
    from hmapsearch.errors import HmapsearchError

    try:
        yield
    except HmapsearchError:
        raise
    except Exception as exc:
        if not is_cache_error(exc):
            raise
        folder = cache_dir()
        raise HmapsearchError(
            f"the Numba cache of compiled kernels in {folder!r} cannot be used "
            f"({type(exc).__name__}: {exc}): delete that folder and run again (it is rebuilt "
            "on the next run), or set NUMBA_CACHE_DIR to another folder") from None
