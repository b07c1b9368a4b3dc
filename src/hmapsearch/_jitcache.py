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
    root = Path(__file__).resolve().parent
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


MESSAGE = "hmapsearch: compiling kernels (first run only)"
_MARKER = "announced"
_registered: list[object] = []


def _claim() -> bool:
    """True for the first process of a cache folder to ask (a marker file, made atomically)."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if not folder:
        return True
    try:
        os.close(os.open(Path(folder) / _MARKER, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    except OSError:
        return True
    return True


def announce_compiles(stream=None):
    """Print :data:`MESSAGE` once, when a kernel of this package is first compiled rather than
    loaded from the cache (a Numba ``numba:compile`` event: a cache miss). Worker processes
    forked from here inherit the listener; the marker file in the cache folder lets only the
    first of them print. Returns the listener registered now (``None`` when one is already):
    :func:`announcing` removes it again."""
    import sys

    from numba.core import event

    if _registered:
        return None

    class _Announce(event.Listener):
        done = False

        def on_start(self, ev) -> None:
            if self.done:
                return
            disp = (ev.data or {}).get("dispatcher")
            module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
            if not module.startswith("hmapsearch"):
                return
            self.done = True
            if _claim():
                print(MESSAGE, file=stream or sys.stderr, flush=True)

        def on_end(self, ev) -> None:
            pass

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
        Path(__file__).resolve().parent / "**" / "__pycache__")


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
