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


def is_cold() -> bool:
    """Whether the kernel cache holds no compiled kernel yet (the next run compiles them)."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if not folder:
        return False  # Numba's default cache beside the sources: not ours to inspect
    path = Path(folder)
    return not (path.is_dir() and any(path.rglob("*.nbi")))
