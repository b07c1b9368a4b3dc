"""Guards at the edges of a run: resource estimates made before anything is allocated (the
checks on what code of the user's hands back are :mod:`hmapsearch.common.usercode`'s).

A refusal is a :class:`~hmapsearch.errors.HmapsearchError` that names the field, the value and
the estimate, and says how to raise the limit. The limits, each an environment variable:

- ``HMAPSEARCH_MAX_MEMORY`` (a size such as ``64G``): default the memory available when the
  check runs (``MemAvailable``, or the cgroup's limit when it is lower).
- ``HMAPSEARCH_MAX_SUBSTEPS``: FTCS sub-steps per vehicle step, default 10 000.
- ``HMAPSEARCH_MAX_VARIANTS``: variants of a scenario (``[[variants]]`` and ``[sweep]``),
  default 10 000.
- ``HMAPSEARCH_MAX_CELL_UPDATES``: cell updates of one propagation of the density (steps x
  sub-steps x cells: a plan's spread from the sighting to the launch, a call of ``propagate``),
  default 10^11, about two minutes.

The estimates are measured peaks (RSS of a trial on a 3000 x 3000 map, of a worker process,
of a resolved variant), rounded up.
"""

from __future__ import annotations

import math
import os
import re
from decimal import Decimal
from pathlib import Path

import numpy as np

from hmapsearch.errors import HmapsearchError

MEMORY_ENV = "HMAPSEARCH_MAX_MEMORY"
SUBSTEPS_ENV = "HMAPSEARCH_MAX_SUBSTEPS"
DEFAULT_MAX_SUBSTEPS = 10_000
WORK_ENV = "HMAPSEARCH_MAX_CELL_UPDATES"
DEFAULT_MAX_WORK = 10**11
#: Cell updates a second of one propagation, for the estimates in messages: the fused FTCS
#: step runs 1.1-2.6 G a second on one core (PERFORMANCE.md), the barrier walk and a loaded
#: machine slower.
CELL_UPDATES_PER_S = 1e9

#: A worker process with NumPy, Numba and the compiled kernels loaded (measured ~170 MB).
PROCESS_BYTES = 200_000_000
#: Bytes per cell of one trial: setup (map, weights, prior, targets, initial density) and the
#: trial's work arrays (density buffers, search map, stamps); measured 97 + 1 per vehicle.
TRIAL_CELL_BYTES = 112
#: Bytes per cell while a terrain map is built (factor layers, rasterised roads, copies).
TERRAIN_CELL_BYTES = 200
#: Bytes per cell of a raster window: the band as float64, the cell centres in longitude and
#: latitude with their neighbours', the ground distances and the slope's gradients.
RASTER_CELL_BYTES = 160
#: Bytes per trial and variant of a Monte Carlo run (done set, found flags, ``T``).
TRIAL_BYTES = 96
#: Bytes per variant of a scenario: the variant, its resolved scenario and its summary
#: (measured ~760 B for the first two).
VARIANT_BYTES = 2_000
VARIANTS_ENV = "HMAPSEARCH_MAX_VARIANTS"
DEFAULT_MAX_VARIANTS = 10_000
#: Seconds to check one variant when a scenario is read (a sweep of 1000 combinations of three
#: keys took 0.9 s under load).
VARIANT_SECONDS = 1e-3

#: Past this (an exabyte, more than any machine has) a refusal suggests no limit to raise to.
NO_MACHINE_BYTES = 10**18

_UNITS = {"": 1, "K": 10**3, "M": 10**6, "G": 10**9, "T": 10**12, "P": 10**15}


# ---------------------------------------------------------------------------- limits
def parse_size(text: str, name: str = MEMORY_ENV) -> int:
    """``"64G"`` -> bytes (decimal units K, M, G, T, P; a trailing ``B`` allowed)."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([KMGTP]?)B?\s*", str(text), re.IGNORECASE)
    if m is None:
        raise HmapsearchError(f"{name} must be a size such as 8G or 500M, got {text!r}")
    return int(float(m.group(1)) * _UNITS[m.group(2).upper()])


def format_bytes(n: float) -> str:
    """Bytes in decimal units: ``1.2 GB``; beyond a million PB in powers of ten
    (``1.0e+585 PB``: an integer estimate can be past a float's range)."""
    d = Decimal(n)
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(d) < 1000 or unit == "PB":
            break
        d /= 1000
    if unit == "B":
        return f"{d:.0f} {unit}"
    return f"{d:.1e} {unit}" if abs(d) >= 10**6 else f"{d:.1f} {unit}"


def _suggest(need: float) -> str:
    """A value of the limit variable that would let ``need`` through."""
    for unit, size in (("T", 10**12), ("G", 10**9), ("M", 10**6)):
        if need >= size:
            return f"{math.ceil(Decimal(need) / size)}{unit}"
    return "1M"


def _cgroup_free() -> int | None:
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit == "max":
            return None
        used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
        return max(int(limit) - used, 0)
    except (OSError, ValueError):
        return None


def available_memory() -> int:
    """Memory available now: ``MemAvailable``, or the cgroup's free share when lower."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        avail = None
    if avail is None:
        try:
            avail = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
        except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
            avail = 2**63
    cg = _cgroup_free()
    return min(avail, cg) if cg is not None else avail


def memory_limit() -> tuple[int, str]:
    """``(bytes, where the figure comes from)``: the variable when set, else what is free."""
    text = os.environ.get(MEMORY_ENV)
    if text:
        return parse_size(text), f"allowed by {MEMORY_ENV}"
    return available_memory(), "available"


def check_memory(need: float, what: str, hint: str) -> None:
    """Refuse ``what`` when it needs more memory than the limit.

    Args:
        need: Estimated bytes.
        what: What needs them, naming the field and the value (``"map.n = 90000: ..."``).
        hint: How to need less (``"use a smaller map"``).
    """
    limit, source = memory_limit()
    if need > limit:
        more = (f", or raise the limit with {MEMORY_ENV}={_suggest(need)}"
                if need < NO_MACHINE_BYTES else "")
        raise HmapsearchError(
            f"{what} needs about {format_bytes(need)}, more than the {format_bytes(limit)} of "
            f"memory {source}: {hint}{more}")


#: Bytes of memory per byte of a JSON file while it is parsed: the text, and Python's objects
#: (measured 3.7 for coordinate pairs, 31 for arrays of one-element arrays, ``[[[0]], ...]``).
JSON_BYTES_PER_BYTE = 34


def check_json_memory(path: Path, what: str, hint: str) -> None:
    """Refuse to parse the JSON file ``path`` (``what`` names it) when that needs more memory
    than the limit, before it is read."""
    size = Path(path).stat().st_size
    check_memory(size * JSON_BYTES_PER_BYTE, f"{what} ({format_bytes(size)})", hint)


def env_setting(name: str, default, parse, ok, want: str):
    """A setting from environment variable ``name``: ``default`` when unset, else
    ``parse(text)``, refused in one line (``name`` must be ``want``) unless ``ok(value)``."""
    text = os.environ.get(name)
    if not text:
        return default
    try:
        value = parse(text)
    except ValueError:
        value = None
    if value is None or not ok(value):
        raise HmapsearchError(f"{name} must be {want}, got {text!r}")
    return value


def substep_limit() -> int:
    """The most FTCS sub-steps allowed per vehicle step (``HMAPSEARCH_MAX_SUBSTEPS``)."""
    return env_setting(SUBSTEPS_ENV, DEFAULT_MAX_SUBSTEPS, int, lambda v: v >= 1,
                       "an integer >= 1")


def work_limit() -> int:
    """The most cell updates one propagation may take (``HMAPSEARCH_MAX_CELL_UPDATES``)."""
    return env_setting(WORK_ENV, DEFAULT_MAX_WORK, lambda t: int(float(t)), lambda v: v >= 1,
                       "a number >= 1 such as 1e12")


def format_duration(seconds: float) -> str:
    """``"40 s"``, ``"4.8 min"``, ``"2.1 h"``, ``"3.0 days"``, ``"2.0 years"``."""
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.2g} s"


def check_work(updates: float, what: str, hint: str) -> None:
    """Refuse a propagation of more than :func:`work_limit` cell updates, before it starts.

    Args:
        updates: Steps x sub-steps x cells.
        what: What was asked for, naming the field and the value.
        hint: How to ask for less.
    """
    limit = work_limit()
    if updates > limit:
        need = float(f"{updates:.2g}")
        need = need if need >= updates else float(f"{updates * 1.1:.2g}")
        raise HmapsearchError(
            f"{what}: {updates:.3g} cell updates, about "
            f"{format_duration(updates / CELL_UPDATES_PER_S)} of computing, more than the limit "
            f"of {limit:.3g}: {hint}, or raise the limit with {WORK_ENV}={need:.2g}")


# ---------------------------------------------------------------------------- estimates
def trial_bytes(ny: int, nx: int, vehicles: int) -> int:
    """One trial's setup and work arrays."""
    return ny * nx * (TRIAL_CELL_BYTES + vehicles)


def recording_bytes(ny: int, nx: int, vehicles: int, steps: int, snapshots: int) -> int:
    """A recorded trial: density snapshots and paths, kept and copied into the result."""
    return 2 * (snapshots * ny * nx * 8 + (steps + 1) * (vehicles * 16 + 16))


def npy_shape(path: Path, name: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a ``.npy`` header, checked against the file's size; reads no data.

    Raises:
        HmapsearchError: not a ``.npy`` file, or shorter than its header says.
    """
    fmt = np.lib.format
    try:
        with open(path, "rb") as fh:
            version = fmt.read_magic(fh)
            if version not in ((1, 0), (2, 0), (3, 0)):
                raise ValueError(f"unknown .npy format version {version}")
            # version 3.0 differs from 2.0 only in allowing UTF-8 in the header's field names
            reader = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, _, dtype = reader(fh)
            offset = fh.tell()
    except OSError as exc:
        raise HmapsearchError(f"{name} {str(path)!r}: cannot read: {exc.strerror}") from None
    except (ValueError, EOFError) as exc:
        raise HmapsearchError(f"{name} {str(path)!r}: cannot read a .npy array: {exc}") from None
    size = path.stat().st_size
    need = offset + math.prod(shape) * dtype.itemsize
    if not dtype.hasobject and size < need:
        raise HmapsearchError(
            f"{name} {str(path)!r}: the file is truncated: its header gives a {shape} "
            f"{dtype} array of {format_bytes(need - offset)}, the file holds "
            f"{format_bytes(size - offset)}")
    return tuple(shape), dtype


def check_recording(ny: int, nx: int, vehicles: int, steps: int, snapshots: int) -> None:
    """Refuse a recorded trial (``run``) whose snapshots and paths would not fit."""
    check_memory(recording_bytes(ny, nx, vehicles, steps, snapshots),
                 f"run.snapshots and run.max_steps: recording {snapshots} density snapshot(s) "
                 f"of {nx} x {ny} cells and {steps + 1} steps of paths",
                 "record fewer snapshots (run.snapshots), or pass --no-gif")


def format_count(n: int) -> str:
    """A count of cells as digits, or past a billion in powers of ten (``1.0e+303``)."""
    return f"{n}" if n < 10**9 else f"{Decimal(n):.1e}"


def check_grid(ny: int, nx: int, field: str) -> None:
    """Refuse a terrain grid too large to build (``grid.extent`` / ``grid.cell``)."""
    check_memory(ny * nx * TERRAIN_CELL_BYTES,
                 f"{field}: a grid of {format_count(nx)} x {format_count(ny)} cells",
                 "use a larger grid.cell or a smaller grid.extent")


def check_raster(height: int, width: int, field: str) -> None:
    """Refuse a raster window too large to read."""
    check_memory(height * width * RASTER_CELL_BYTES,
                 f"{field}: a window of {width} x {height} raster cells",
                 "use a smaller grid.extent, or a coarser raster")


def check_runs(trials: int, variants: int) -> None:
    """Refuse a Monte Carlo run whose bookkeeping alone would not fit in memory."""
    check_memory(trials * variants * TRIAL_BYTES,
                 f"--trials {trials}: {trials} trial(s) of {variants} variant(s)",
                 "run fewer trials, or fewer variants at a time (--variant)")


def variant_limit() -> int:
    """The most variants a scenario may make (``HMAPSEARCH_MAX_VARIANTS``)."""
    return env_setting(VARIANTS_ENV, DEFAULT_MAX_VARIANTS, int, lambda v: v >= 1,
                       "an integer >= 1")


def check_variants(count: int, what: str) -> None:
    """Refuse more variants than :func:`variant_limit`, before they are made and checked."""
    limit = variant_limit()
    if count > limit:
        raise HmapsearchError(
            f"{what}: {count} variants, more than the limit of {limit}: each is checked when "
            f"the file is read (about {format_duration(count * VARIANT_SECONDS)} for "
            f"{count}) and mc runs every trial of every one; list fewer values, or raise the "
            f"limit with {VARIANTS_ENV}={count}")


def check_sweep(count: int, keys: list[str]) -> None:
    """Refuse a ``[sweep]`` whose variants would not fit in memory, or are more than
    :func:`variant_limit`, before making them."""
    what = f"[sweep] over {', '.join(keys)}: {count} combinations"
    check_memory(count * VARIANT_BYTES, what, "sweep fewer values")
    check_variants(count, what)


def cores(workers: int = 0) -> int:
    """``workers``, or when it is 0 the cores this process may run on (its CPU affinity, which
    a container or ``taskset`` narrows below the machine's count; the machine's count where
    the platform keeps no affinity)."""
    if workers:
        return workers
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_workers(workers: int, tasks: int, per_worker: int, flag: str = "--workers") -> int:
    """The number of worker processes to start: at most one per task, and refused when that
    many processes would not fit in memory or in the process limit.

    Args:
        workers: Requested.
        tasks: Tasks to run.
        per_worker: Bytes one worker needs besides :data:`PROCESS_BYTES`.
        flag: The option that set ``workers``, for the message.
    """
    n = max(min(workers, tasks), 1)
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_NPROC)[0]
        if soft == resource.RLIM_INFINITY:
            soft = -1
    except (ImportError, AttributeError, OSError):  # pragma: no cover - not POSIX
        soft = -1
    if 0 <= soft <= n:
        raise HmapsearchError(f"{flag} {workers}: {n} worker processes reach the limit of {soft} "
                              "processes (ulimit -u): use fewer workers")
    check_memory(n * (PROCESS_BYTES + per_worker), f"{flag} {workers}: {n} worker processes",
                 "use fewer workers")
    return n


# ---------------------------------------------------------------------------- the model
def check_last_known(values: np.ndarray, cell: tuple[int, int], where: tuple[float, float],
                     field: str) -> None:
    """On a road map the last sighting must lie on a road (``H > 0``): there the target starts
    and from there it drives. Off the roads it could not move, and would be found at once."""
    r, c = cell
    if not values[r, c] > 0:
        raise HmapsearchError(
            f"{field} {[round(float(v), 3) for v in where]!r} lies on a cell with H = 0 "
            f"(row {r}, col {c}), off the roads: on a road map the last sighting must be on a "
            "road")
