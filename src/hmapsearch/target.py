"""The true target for simulation (SPEC §7), as compiled kernels and their settings.

The target starts at a uniformly random point of the junction area, picks a random road
direction, and drives on at ``speed`` cells per step. At the junction and at a road's end it
picks a new admissible direction at random. It never leaves ``H > 0``. Positions are continuous,
in cell units: ``x`` along the columns, ``y`` along the rows.

On a map without a road network the directions are 16 evenly spaced ones, the start area is a
disc of ``start_radius`` cells around the last sighting, and the target only turns where it is
blocked.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# state vector layout: x, y (cell units) and heading theta (radians; NaN when boxed in)
X, Y, THETA = 0, 1, 2
N_STATE = 3
PROBES = (1.0, 0.5)  # cells ahead that must be hospitable for a direction to be admissible


@njit(cache=True, nogil=True)
def on_hospitable(h, x, y):  # pragma: no cover - compiled
    ny, nx = h.shape
    if not (0.0 <= x < nx and 0.0 <= y < ny):
        return False
    return h[int(y), int(x)] > 0.0


@njit(cache=True, nogil=True)
def _admissible(h, x, y, theta, speed):  # pragma: no cover - compiled
    c, s = math.cos(theta), math.sin(theta)
    if not on_hospitable(h, x + speed * c, y + speed * s):
        return False
    for d in PROBES:
        if not on_hospitable(h, x + d * c, y + d * s):
            return False
    return True


@njit(cache=True, nogil=True)
def _same_angle(a, b):  # pragma: no cover - compiled
    d = (a - b) % (2.0 * math.pi)
    return d < 1e-6 or d > 2.0 * math.pi - 1e-6


@njit(cache=True, nogil=True)
def _pick_direction(h, x, y, dirs, speed, exclude, rng):  # pragma: no cover - compiled
    """A random admissible direction from ``dirs``; ``exclude`` (an angle or NaN) is left out
    unless it is the only one. Falls back to directions that only need the next position."""
    n = dirs.shape[0]
    ok = np.zeros(n, dtype=np.bool_)
    count = 0
    for i in range(n):
        if _admissible(h, x, y, dirs[i], speed) and not (
            exclude == exclude and _same_angle(dirs[i], exclude)
        ):
            ok[i] = True
            count += 1
    if count == 0:
        for i in range(n):
            if _admissible(h, x, y, dirs[i], speed):
                ok[i] = True
                count += 1
    if count == 0:
        for i in range(n):
            c, s = math.cos(dirs[i]), math.sin(dirs[i])
            if on_hospitable(h, x + speed * c, y + speed * s):
                ok[i] = True
                count += 1
    if count == 0:
        return math.nan
    pick = rng.integers(0, count)
    for i in range(n):
        if ok[i]:
            if pick == 0:
                return dirs[i]
            pick -= 1
    return math.nan


@njit(cache=True, nogil=True)
def target_start(state, h, dirs, jx, jy, half, box, speed, rng):  # pragma: no cover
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
    theta = _pick_direction(h, x, y, dirs, speed, math.nan, rng)
    state[THETA] = theta


@njit(cache=True, nogil=True)
def target_step(state, h, dirs, jx, jy, jrad, roads, speed, rng):  # pragma: no cover
    """Move the target one step; new directions at the junction and where it is blocked."""
    theta = state[THETA]
    if theta != theta:  # boxed in: stays
        return
    x, y = state[X], state[Y]
    c, s = math.cos(theta), math.sin(theta)
    nxp, nyp = x + speed * c, y + speed * s
    if not on_hospitable(h, nxp, nyp):
        theta = _pick_direction(h, x, y, dirs, speed, math.nan, rng)
        if theta != theta:
            state[THETA] = theta
            return
        c, s = math.cos(theta), math.sin(theta)
        nxp, nyp = x + speed * c, y + speed * s
        if not on_hospitable(h, nxp, nyp):
            nxp, nyp = x, y
    if roads:
        along = (jx - nxp) * c + (jy - nyp) * s
        prev = (jx - x) * c + (jy - y) * s
        perp = abs(-(jx - nxp) * s + (jy - nyp) * c)
        if prev > 0.0 and along <= 0.0 and perp <= jrad:
            # crossing the junction: a new road at random, never straight back
            back = math.atan2(-s, -c)
            new = _pick_direction(h, nxp, nyp, dirs, speed, back, rng)
            if new == new:
                theta = new
    state[X] = nxp
    state[Y] = nyp
    state[THETA] = theta


def directions(angles_deg: tuple[float, ...] | None) -> np.ndarray:
    """Candidate directions in radians: the road arms, or 16 evenly spaced ones."""
    if not angles_deg:
        return np.radians(np.arange(16) * 22.5)
    return np.radians(np.asarray(angles_deg, dtype=np.float64))
