"""The true target for simulation (SPEC §7), as compiled kernels and their settings.

Two motion models (``target.motion``), both continuous at ``speed`` cells per step and never
leaving ``H > 0``. Positions are in cell units: ``x`` along the columns, ``y`` along the rows.

- ``road``: the target starts at a uniformly random point of the junction area, picks a random
  road direction, and drives on. At the junction and at a road's end it picks a new admissible
  direction at random, never straight back while another one is open. On a map without a road
  network the directions are 16 evenly spaced ones, the start area is a disc of
  ``start_radius`` cells around the last sighting, and the target only turns where it is
  blocked.
- ``random-heading``: the same start area; a uniform random heading, kept until the next
  position would leave ``H > 0``, when a new uniform heading is drawn (the paper's "moves in a
  random direction but the motion is continuous").

The kernels are functions of a small state vector (:data:`N_STATE` values), the map, a few
parameters and a generator, so that a particle density can move every particle with them
(:mod:`hmapsearch.density.particles`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

from hmapsearch.errors import HmapsearchError

# state vector layout: x, y (cell units), heading theta (radians; NaN when boxed in) and its
# cosine and sine (kept with theta, so that a step needs no trigonometry)
X, Y, THETA, COS, SIN = 0, 1, 2, 3, 4
N_STATE = 5
PROBES = (1.0, 0.5)  # cells ahead that must be hospitable for a direction to be admissible
MOTIONS = ("road", "random-heading")
ROAD, RANDOM_HEADING = 0, 1
HEADING_TRIES = 64  # uniform headings drawn per step before a blocked target waits a step


def motion_code(name: str, field: str = "target.motion") -> int:
    """The kernels' code of a motion model's name (``road`` 0, ``random-heading`` 1).

    Raises:
        HmapsearchError: an unknown name (the message names ``field`` and the value).
    """
    if name not in MOTIONS:
        raise HmapsearchError(f"{field} must be one of {', '.join(MOTIONS)}; got {name!r}")
    return MOTIONS.index(name)


@njit(cache=True, nogil=True)
def on_hospitable(h, x, y):  # pragma: no cover - compiled
    """Whether ``(x, y)`` lies on the map on a cell with ``H > 0`` (False for NaN)."""
    ny, nx = h.shape
    # four plain comparisons: Numba compiles the chained form much slower
    if not (x >= 0.0 and y >= 0.0 and x < nx and y < ny):
        return False
    return h[int(y), int(x)] > 0.0


@njit(cache=True, nogil=True)
def set_heading(state, theta):  # pragma: no cover - compiled
    """Set the heading and its cosine and sine (NaN for NaN)."""
    state[THETA] = theta
    state[COS] = math.cos(theta)
    state[SIN] = math.sin(theta)


@njit(cache=True, nogil=True)
def _same_angle(a, b):  # pragma: no cover - compiled
    d = a - b
    d -= 2.0 * math.pi * math.floor(d / (2.0 * math.pi))  # Python's float modulo, faster
    return d < 1e-6 or d > 2.0 * math.pi - 1e-6


def _as_table(dirs):  # pragma: no cover - compiled only (see the overload below)
    """The ``(n, 3)`` direction table (angle, cosine, sine) of angles or of a table."""
    raise NotImplementedError


@overload(_as_table, jit_options={"cache": True})
def _as_table_impl(dirs):  # pragma: no cover - compiled
    if dirs.ndim == 2:
        return lambda dirs: dirs

    def impl(dirs):
        t = np.empty((dirs.shape[0], 3))
        for i in range(dirs.shape[0]):
            t[i, 0] = dirs[i]
            t[i, 1] = math.cos(dirs[i])
            t[i, 2] = math.sin(dirs[i])
        return t

    return impl


@njit(cache=True, nogil=True)
def _pick(h, x, y, tab, speed, exclude, rng):  # pragma: no cover - compiled
    """The row of :func:`pick_direction`'s draw in the direction table ``tab``, or -1."""
    n = min(tab.shape[0], 64)
    # three tiers of open directions, as bits: admissible and not excluded; admissible; only
    # the next position open
    strict, ok, loose = np.uint64(0), np.uint64(0), np.uint64(0)
    for i in range(n):
        c, s = tab[i, 1], tab[i, 2]
        bit = np.uint64(1) << np.uint64(i)
        if not on_hospitable(h, x + speed * c, y + speed * s):
            continue
        loose |= bit
        # admissible: the probes ahead are open too
        if (on_hospitable(h, x + PROBES[0] * c, y + PROBES[0] * s)
                and on_hospitable(h, x + PROBES[1] * c, y + PROBES[1] * s)):
            ok |= bit
            if not (exclude == exclude and _same_angle(tab[i, 0], exclude)):
                strict |= bit
    bits = strict if strict else (ok if ok else loose)
    count = 0
    for i in range(n):
        if bits & (np.uint64(1) << np.uint64(i)):
            count += 1
    if count == 0:
        return -1
    pick = rng.integers(0, count)
    for i in range(n):
        if bits & (np.uint64(1) << np.uint64(i)):
            if pick == 0:
                return i
            pick -= 1
    return -1


@njit(cache=True, nogil=True)
def pick_direction(h, x, y, dirs, speed, exclude, rng):  # pragma: no cover - compiled
    """A random admissible direction from ``dirs`` (at most 64), NaN when none is open.

    ``exclude`` (an angle or NaN) is left out unless it is the only one; when no direction is
    admissible (the next position and the probes ahead on ``H > 0``), one whose next position
    is open. ``dirs`` holds angles in radians or is a :func:`direction_table` (no
    trigonometry then).
    """
    tab = _as_table(dirs)
    k = _pick(h, x, y, tab, speed, exclude, rng)
    return tab[k, 0] if k >= 0 else math.nan


@njit(cache=True, nogil=True)
def turn_to(state, h, dirs, speed, exclude, rng):  # pragma: no cover - compiled
    """Set the heading to :func:`pick_direction`'s draw; returns False (heading unchanged)
    when none is open."""
    tab = _as_table(dirs)
    k = _pick(h, state[X], state[Y], tab, speed, exclude, rng)
    if k < 0:
        return False
    state[THETA] = tab[k, 0]
    state[COS] = tab[k, 1]
    state[SIN] = tab[k, 2]
    return True


@njit(cache=True, nogil=True)
def uniform_heading(state, h, speed, rng):  # pragma: no cover - compiled
    """Draw uniform headings until the next position lies on ``H > 0`` (at most
    :data:`HEADING_TRIES`); returns whether one did. The last draw is kept either way."""
    x, y = state[X], state[Y]
    for _ in range(HEADING_TRIES):
        set_heading(state, 2.0 * math.pi * rng.random())
        if on_hospitable(h, x + speed * state[COS], y + speed * state[SIN]):
            return True
    return False


@njit(cache=True, nogil=True)
def start_point(state, h, jx, jy, half, box, rng):  # pragma: no cover - compiled
    """Sample the start: uniform in the junction square (``box``) or disc, on ``H > 0``."""
    x, y = jx, jy
    for _ in range(10000):
        u = rng.random() * 2.0 - 1.0
        v = rng.random() * 2.0 - 1.0
        if not box and u * u + v * v > 1.0:
            continue
        cx, cy = jx + u * half, jy + v * half
        if on_hospitable(h, cx, cy):
            x, y = cx, cy
            break
    state[X] = x
    state[Y] = y


@njit(cache=True, nogil=True)
def road_step(state, h, dirs, jx, jy, jrad, roads, speed, rng):  # pragma: no cover
    """Move a road driver one step; new directions at the junction and where it is blocked.

    ``dirs`` holds angles or is a :func:`direction_table`.
    """
    if state[THETA] != state[THETA]:  # boxed in: stays
        return
    x, y = state[X], state[Y]
    nxp, nyp = x + speed * state[COS], y + speed * state[SIN]
    if not on_hospitable(h, nxp, nyp):
        if not turn_to(state, h, dirs, speed, math.nan, rng):
            set_heading(state, math.nan)
            return
        nxp, nyp = x + speed * state[COS], y + speed * state[SIN]
        if not on_hospitable(h, nxp, nyp):
            nxp, nyp = x, y
    state[X] = nxp
    state[Y] = nyp
    if roads:
        c, s = state[COS], state[SIN]
        along = (jx - nxp) * c + (jy - nyp) * s
        prev = (jx - x) * c + (jy - y) * s
        perp = abs(-(jx - nxp) * s + (jy - nyp) * c)
        if prev > 0.0 and along <= 0.0 and perp <= jrad:
            # crossing the junction: a new road at random (picked at the new position), never
            # straight back
            turn_to(state, h, dirs, speed, math.atan2(-s, -c), rng)


@njit(cache=True, nogil=True)
def heading_step(state, h, speed, rng):  # pragma: no cover - compiled
    """Move a random-heading target one step: on along its heading, or, when the next
    position would leave ``H > 0``, along a new uniform heading (it waits a step when
    :data:`HEADING_TRIES` draws all fail)."""
    x, y = state[X], state[Y]
    nxp, nyp = x + speed * state[COS], y + speed * state[SIN]
    if not on_hospitable(h, nxp, nyp):
        if not uniform_heading(state, h, speed, rng):
            return
        nxp, nyp = x + speed * state[COS], y + speed * state[SIN]
    state[X] = nxp
    state[Y] = nyp


@njit(cache=True, nogil=True)
def target_start(state, h, dirs, jx, jy, half, box, speed, rng, motion=ROAD):  # pragma: no cover
    """Sample the start point (:func:`start_point`) and the first heading of ``motion``."""
    start_point(state, h, jx, jy, half, box, rng)
    if motion == RANDOM_HEADING:
        uniform_heading(state, h, speed, rng)
    else:
        if not turn_to(state, h, dirs, speed, math.nan, rng):
            set_heading(state, math.nan)


@njit(cache=True, nogil=True)
def target_step(state, h, dirs, jx, jy, jrad, roads, speed, rng, motion=ROAD):  # pragma: no cover
    """Move the target one step by ``motion`` (:data:`ROAD` or :data:`RANDOM_HEADING`)."""
    if motion == RANDOM_HEADING:
        heading_step(state, h, speed, rng)
    else:
        road_step(state, h, dirs, jx, jy, jrad, roads, speed, rng)


def directions(angles_deg: tuple[float, ...] | None) -> np.ndarray:
    """Candidate directions in radians: the road arms, or 16 evenly spaced ones."""
    if not angles_deg:
        return np.radians(np.arange(16) * 22.5)
    return np.radians(np.asarray(angles_deg, dtype=np.float64))


def direction_table(dirs: np.ndarray) -> np.ndarray:
    """``(n, 3)``: each direction's angle (radians), cosine and sine, for the kernels that
    take ``dirs`` (the same results as the angles, without their trigonometry)."""
    # math's cosine and sine, as the compiled kernels use: the same values to the bit
    return np.array([(a, math.cos(a), math.sin(a)) for a in np.asarray(dirs, np.float64)],
                    dtype=np.float64).reshape(-1, 3)
