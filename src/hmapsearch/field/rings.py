r"""A target profile from distance rings: the density at launch from lost-person statistics.

``[target] distance_rings_km = [d25, d50, d75, d95]`` are the distances from the last known
point within which 25, 50, 75 and 95 % of subjects of the same kind were found: a row of a
lost-person-behaviour table (a category such as "hiker, mountainous, dry" gives its four
distances), or the user's own statistics. hmapsearch ships no such table: take the row from
the reference your team uses, under its licence.

**How to read a table.** Each row is a subject category (age, activity, terrain, climate);
its columns are the 25 %, 50 % (median), 75 % and 95 % distances, straight-line from the last
known point to where the subject was found, usually in km (convert miles: 1 mi = 1.609 km).
Give the four values of the row that fits, in that order; a table that gives other
percentiles does not fit these four keys.

**The density [choice].** The rings cut the plane into five bands around the sighting:
``[0, d25)``, ``[d25, d50)``, ``[d50, d75)``, ``[d75, d95)`` and the last 5 % in
``[d95, d95 + (d95 - d75))``. A band's probability is spread over its cells in proportion to
their hospitability ``H`` (the terrain decides *where* in the band; the statistics *how far*),
each cell's share of a band taken from 7 x 7 points within it. The part of a band that lies
beyond the map (by area, the disc's overlap with the map integrated) keeps its share of the
band's probability as the **rest of world** (:math:`r_0`): the map's cells then hold
:math:`1 - r_0`. The rings replace the spread of the sighting's Gaussian over the time before
the launch; the speed range still spreads the density over the sortie. A band finer than the
points goes to the sighting's cell; a band with no hospitable cell on the map gives its mass
to the other bands on the map.

**The success [choice].** The plan is made on that density at launch; its success is the
whole target's, from walkers (:func:`hmapsearch.field.reach.forecast`) that start at launch
from the rings (off the map with the share :math:`r_0`, else in a cell drawn by the density)
and move over the sortie by the mission's motion model, leaving the map through its edge as
the sighting's walkers do. So the rest of world grows over the sortie by the walkers that
leave, and ``plan --check`` draws its targets the same way.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import numpy as np

from hmapsearch.errors import HmapsearchError

#: The share of the probability in each band (the last: beyond d95).
BAND_MASS = (0.25, 0.25, 0.25, 0.20, 0.05)
#: Points per cell side for the cells' shares of the bands.
SUB = 7


def check_rings(value: Any) -> tuple[float, float, float, float]:
    """``value`` as four increasing distances in km (``[d25, d50, d75, d95]``).

    Raises:
        HmapsearchError: anything else (the message names the key and the value).
    """
    name = "target.distance_rings_km"
    ok = isinstance(value, (list, tuple)) and len(value) == 4 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    if ok:
        d = tuple(float(v) for v in value)
        ok = all(np.isfinite(d)) and d[0] > 0 and all(a < b for a, b in itertools.pairwise(d)) and (
            d[3] <= 1000)
    if not ok:
        raise HmapsearchError(f"{name} must be [d25, d50, d75, d95]: four increasing "
                              f"distances in km, above 0 and at most 1000, got {value!r}")
    return d


def band_edges(rings_km) -> np.ndarray:
    """The six band edges in metres: 0, the four rings and the end of the last band."""
    d = np.asarray(rings_km, dtype=np.float64) * 1000.0
    return np.r_[0.0, d, d[3] + (d[3] - d[2])]


def band_shares(shape: tuple[int, int], cell: float, centre: tuple[float, float],
                edges: np.ndarray) -> np.ndarray:
    """``(5, ny, nx)`` each cell's share of its area in each band (``centre`` in cell units
    ``(col, row)``), from :data:`SUB` x :data:`SUB` points per cell."""
    ny, nx = shape
    off = (np.arange(SUB) + 0.5) / SUB
    out = np.zeros((len(edges) - 1, ny, nx))
    cols = np.arange(nx)
    for row in range(ny):
        for oy in off:
            dy = (row + oy - centre[1]) * cell
            x = (cols[:, None] + off[None, :] - centre[0]) * cell
            r = np.hypot(x, dy)
            b = np.searchsorted(edges, r, side="right") - 1
            for k in range(len(edges) - 1):
                out[k, row] += (b == k).sum(axis=1)
    return out / (SUB * SUB)


def disc_area_on_map(radius: float, cx: float, cy: float, width: float, height: float,
                     n: int = 20_000) -> float:
    """The area of the disc of ``radius`` about ``(cx, cy)`` that lies on the rectangle
    ``[0, width] x [0, height]`` (exact when the disc is inside; else a midpoint rule over
    ``n`` columns, with the endpoints' square-root behaviour substituted away)."""
    if radius <= 0:
        return 0.0
    if cx - radius >= 0 and cx + radius <= width and cy - radius >= 0 and cy + radius <= height:
        return math.pi * radius * radius
    # x = cx + radius sin(theta): dx = radius cos(theta) dtheta, smooth at the disc's sides
    theta = -math.pi / 2 + (np.arange(n) + 0.5) * math.pi / n
    x = cx + radius * np.sin(theta)
    half = radius * np.cos(theta)
    lo, hi = np.maximum(cy - half, 0.0), np.minimum(cy + half, height)
    inside = (x >= 0) & (x <= width)
    dx = radius * np.cos(theta) * math.pi / n
    return float((np.maximum(hi - lo, 0.0) * dx)[inside].sum())


def ring_density(mission, fm) -> tuple[np.ndarray, float]:
    """``(p on the map, rest of world)`` at launch from the mission's rings (see the module
    docstring); ``p`` sums to 1 (the plan's density is conditional on the map).

    Raises:
        HmapsearchError: no hospitable cell in any band on the map.
    """
    edges = band_edges(mission.target.distance_rings_km)
    col, row = fm.tm.lonlat_to_cell(*mission.sighting.lonlat)
    h = fm.tm.hmap.values
    shares = band_shares(h.shape, fm.cell, (col, row), edges)
    ny, nx = h.shape
    with np.errstate(under="ignore"):  # rings far finer than a cell: their areas are 0
        disc = [disc_area_on_map(e, col * fm.cell, row * fm.cell, nx * fm.cell, ny * fm.cell)
                for e in edges]
        area = np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)
    inside = np.divide(np.diff(disc), area, out=np.ones(area.size), where=area > 0)
    on_map = np.clip(inside, 0.0, 1.0)
    mass = np.asarray(BAND_MASS) * on_map
    weights = shares * h[None]
    held = weights.sum(axis=(1, 2))
    p = np.zeros(h.shape)
    r, c = min(max(int(row), 0), ny - 1), min(max(int(col), 0), nx - 1)
    for k in range(len(mass)):
        if held[k] > 0:
            p += mass[k] * weights[k] / held[k]
        elif mass[k] > 0 and h[r, c] > 0:  # a band finer than the points: the sighting's cell
            p[r, c] += mass[k]
    if not p.sum() > 0:
        raise HmapsearchError(
            f"target.distance_rings_km {list(mission.target.distance_rings_km)!r}: no "
            "hospitable cell of the map lies within the rings around the sighting")
    rest = float(1.0 - mass.sum())
    return p / p.sum(), rest


def ring_plan(mission, fm, notes, flown, plan_mission):
    """Plan from the rings' density at launch (``plan_mission`` given it, which forecasts the
    whole target's success from walkers of the rings: see the module docstring), with the
    rings' rest of world at launch and a note."""
    p, rest = ring_density(mission, fm)
    plan = plan_mission(mission, fmap=fm, p_launch=p, notes=notes, flown=flown)
    note = (f"distance rings {list(mission.target.distance_rings_km)!r} km: "
            f"{100 * rest:.1f} % of the probability lies beyond the map at launch (rest of "
            "world); the success is the whole target's")
    return dataclasses.replace(plan, rest_launch=rest, notes=(*plan.notes, note))
