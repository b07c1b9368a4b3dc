"""Where Numba keeps the compiled kernels: a folder keyed by a hash of this package's sources.

Numba's own cache checks only the file that defines a function. A compiled trial loop that
inlines kernels from other modules would survive a change to those modules and run stale code.
Keying the cache folder by the hash of every source file of the package makes any change start
a fresh cache. A ``NUMBA_CACHE_DIR`` set by the user is left alone.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def configure() -> None:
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
    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # for worker processes started from here
    try:
        from numba.core import config
    except ImportError:  # pragma: no cover - numba is a dependency
        return
    config.CACHE_DIR = str(folder)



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


def announce_compiles(stream=None) -> None:
    """Print :data:`MESSAGE` once, when a kernel of this package is first compiled rather than
    loaded from the cache (a Numba ``numba:compile`` event: a cache miss). Worker processes
    forked from here inherit the listener; the marker file in the cache folder lets only the
    first of them print."""
    import sys

    from numba.core import event

    if _registered:
        return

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
