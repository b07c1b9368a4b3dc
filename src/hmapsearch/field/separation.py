"""The team kept apart: 3-D separation along the flown times, layer orders, shared launch points.

**Separation.** Each UAV's 3-D track runs from its take-off to its touch-down (linear between
its points); two UAVs are apart when their least distance over the time both are in the air
is at least ``uavs.min_separation_m``. The team's layer orders are tried (UAV ``i`` in layer
``i`` first); the first that keeps every pair apart is flown, else the plan is refused in
one line naming the closest pair, when and where.

**A shared launch point [choice].** A crew often launches several aircraft from one spot.
UAVs whose launch points lie within the separation (or 1 m) of each other share a *pad*: they
take off in turn, each ``uavs.takeoff_interval_s`` after the one before (the plan prints each
take-off time; the crew arms and starts each mission at its time, as they would with
QGroundControl: a ``.plan`` holds no start time), and they land in turn: a UAV that would
touch down there less than that interval after another holds over the pad at its layer
(``MAV_CMD_NAV_LOITER_TIME`` before its finish) until the interval has passed. An aircraft on
the ground, before its take-off or after its landing, is not in the air: the crew clears the
pad. The interval is the crew's time to clear it, not a separation in the air: the check
above still holds every pair in the air apart, the climbs and descents included (a second
aircraft climbing through the first's layer above the pad is a conflict, refused).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hmapsearch.errors import HmapsearchError

#: Layer orders tried to keep the UAVs apart: every order up to this many UAVs, else a few.
ALL_ORDERS_UP_TO = 5
#: Launch points closer than this (m), or than the separation, are one pad.
PAD_M = 1.0


def pads(launch: np.ndarray, min_sep: float) -> tuple[int, ...]:
    """The pad of each launch point (``(m, 2)`` grid CRS m): the index of the first UAV whose
    launch point lies within ``max(min_sep, PAD_M)`` of it."""
    radius = max(float(min_sep), PAD_M)
    out: list[int] = []
    for v, p in enumerate(launch):
        near = [u for u in range(v) if out[u] == u and np.hypot(*(launch[u] - p)) < radius]
        out.append(near[0] if near else v)
    return tuple(out)


def takeoff_delays(pad: tuple[int, ...], interval: float) -> tuple[float, ...]:
    """Each UAV's take-off after the launch (s): the ``k``-th UAV of a pad ``k · interval``."""
    seen: dict[int, int] = {}
    out = []
    for p in pad:
        out.append(seen.get(p, 0) * float(interval))
        seen[p] = seen.get(p, 0) + 1
    return tuple(out)


def landing_holds(touchdowns: list[float], pad: tuple[int, ...], interval: float
                  ) -> list[float]:
    """The hold over its pad (s) each UAV needs so that the UAVs of a pad touch down at least
    ``interval`` apart, in the order they would (``touchdowns``: without a hold)."""
    holds = [0.0] * len(touchdowns)
    for p in set(pad):
        members = sorted((touchdowns[v], v) for v in range(len(pad)) if pad[v] == p)
        last = -math.inf
        for t, v in members:
            holds[v] = max(0.0, last + interval - t)
            last = t + holds[v]
    return holds


def closest(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """``(least 3-D distance, time)`` of two tracks (``(n, 4)``: t, x, y, z; linear between
    their points) over the time both are in the air."""
    lo, hi = max(a[0, 0], b[0, 0]), min(a[-1, 0], b[-1, 0])
    if hi < lo:
        return math.inf, lo
    ts = np.unique(np.r_[a[:, 0], b[:, 0]])
    ts = np.unique(np.r_[lo, ts[(ts > lo) & (ts < hi)], hi])
    pa = np.stack([np.interp(ts, a[:, 0], a[:, j]) for j in (1, 2, 3)], axis=1)
    pb = np.stack([np.interp(ts, b[:, 0], b[:, j]) for j in (1, 2, 3)], axis=1)
    d = pa - pb
    if len(ts) == 1:
        return float(np.linalg.norm(d[0])), float(ts[0])
    d0, dd = d[:-1], np.diff(d, axis=0)  # per interval: d0 + s dd, s in [0, 1]
    den = (dd * dd).sum(axis=1)
    s = np.clip(-(d0 * dd).sum(axis=1) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    dist = np.linalg.norm(d0 + s[:, None] * dd, axis=1)
    k = int(np.argmin(dist))
    return float(dist[k]), float(ts[k] + s[k] * (ts[k + 1] - ts[k]))


@dataclass(frozen=True)
class Conflict:
    """Two UAVs closer than the separation: ``(uav a, uav b, distance m, seconds after
    launch, grid CRS x, y)``."""

    a: int
    b: int
    distance: float
    t: float
    xy: tuple[float, float]


def conflicts(sorties: list, min_sep: float) -> list[Conflict]:
    """Every pair of sorties (with a ``track``) that comes closer than ``min_sep`` (closest
    first)."""
    out = []
    for i, j in itertools.combinations(range(len(sorties)), 2):
        d, t = closest(sorties[i].track, sorties[j].track)
        if d < min_sep - 1e-9:
            tr = sorties[i].track
            xy = (float(np.interp(t, tr[:, 0], tr[:, 1])), float(np.interp(t, tr[:, 0], tr[:, 2])))
            out.append(Conflict(i, j, d, t, xy))
    return sorted(out, key=lambda c: c.distance)


def least_separation(sorties: list) -> float:
    """The least 3-D distance between any two sorties (inf for one UAV)."""
    return min((closest(a.track, b.track)[0]
                for a, b in itertools.combinations(sorties, 2)), default=math.inf)


def orders(m: int):
    """The layer orders tried for ``m`` UAVs (``order[v]``: UAV ``v``'s layer)."""
    if m <= ALL_ORDERS_UP_TO:
        yield from itertools.permutations(range(m))
        return
    base = list(range(m))
    for k in range(m):
        yield tuple(base[k:] + base[:k])
        yield tuple(reversed(base[k:] + base[:k]))


def with_holds(make: Callable, layers, pad: tuple[int, ...], interval: float) -> list:
    """The team's sorties in ``layers`` (``make(v, layer, hold)``), each UAV of a shared pad
    holding over it as :func:`landing_holds` says."""
    team = [make(v, layer, 0.0) for v, layer in enumerate(layers)]
    holds = landing_holds([float(s.track[-1, 0]) for s in team], pad, interval)
    return [make(v, layers[v], h) if h > 0.0 else team[v] for v, h in enumerate(holds)]


def separated(make: Callable, m: int, pad: tuple[int, ...], interval: float, min_sep: float,
              where: Callable[[float, float], str]) -> list:
    """The team's sorties in the first layer order that keeps every pair ``min_sep`` apart
    and every UAV that holds before landing within its endurance.

    Raises:
        HmapsearchError: no order tried does; the message names the closest pair of the
            first order, when and where (``where(x, y)`` gives the place as text), or the
            UAV whose landing hold takes it past its endurance.
    """
    first = over = None
    for order in orders(m):
        team = with_holds(make, order, pad, interval)
        long = [s for s in team if s.land_hold_s > 0.0 and s.total_s > s.endurance_s + 1e-6]
        found = conflicts(team, min_sep)
        if not found and not long:
            return team
        first = first if first is not None or not found else found[0]
        over = over if over is not None or not long else long[0]
    if first is None and over is not None:
        raise HmapsearchError(
            f"uavs.takeoff_interval_s = {interval:g}: UAV {over.uav + 1}'s hold over its "
            f"shared launch point ({over.land_hold_s:.0f} s, waiting for the pad) takes it "
            f"past its endurance in every altitude order tried; give a shorter "
            "uavs.takeoff_interval_s or separate launch points")
    c = first
    raise HmapsearchError(
        f"uavs.min_separation_m = {min_sep:g}: UAV {c.a + 1} and UAV {c.b + 1} come within "
        f"{c.distance:.1f} m of each other {c.t / 60:.1f} min after the launch near "
        f"{where(*c.xy)}, in every altitude order tried; give a larger uavs.altitude_step_m, "
        "a longer uavs.takeoff_interval_s, launch points farther apart, or a smaller "
        "uavs.min_separation_m")
