r"""A sortie from take-off to landing: its legs, its time and distance budget, its 3-D track.

Each UAV takes off from its launch point to its altitude layer (``altitude_m + layer ·
altitude_step_m``), flies to the first cell of its search leg, searches, flies home and ends
as ``uavs.finish`` says; the endurance must hold take-off + search + return + the reserve
(``uavs.reserve_min`` or ``reserve_pct``). Distances are in the map's grid CRS (metres); the
launch point is where the UAV takes off, the search leg runs through cell centres.

**The flight model [choice].** Climbs and descents at fixed rates, the defaults of the
firmware being conservative (:data:`PROFILES`): a multirotor climbs vertically at 2.5 m/s
(PX4 ``MPC_Z_V_AUTO_UP`` 3 m/s, ArduCopter ``WPNAV_SPEED_UP`` 2.5 m/s) and descends at
1 m/s (PX4 ``MPC_Z_V_AUTO_DN`` 1 m/s, ArduCopter ``WPNAV_SPEED_DN`` 1.5 m/s); a fixed-wing
climbs at 3 m/s and sinks at 2 m/s at its cruise speed (below the TECS limits of both, 5 m/s
climb) with a 15° minimum take-off pitch. A fixed-wing climbs out along the line from its
launch point towards the sighting to its take-off waypoint, where it reaches its layer; a
landing (``finish = "land"``) is an approach from the side of the last search cell: a loiter
down to :data:`APPROACH_ALT_M` above home, :data:`GLIDE` metres out per metre of height from
the landing point, then the glide to it. A fixed-wing's ``rtl`` ends loitering over home (both
firmwares without a landing sequence); its budget counts the descent from its layer there.

**One clock.** The search leg starts for every UAV at the same time ``T0`` after the launch:
the time the slowest of them (the top layer, the longest way to its first cell) needs to get
there (:func:`search_start`). A multirotor that gets there earlier holds at its first
waypoint (the waypoint's hold time), so the search is flown as planned; a fixed-wing cannot
hold and is early by the difference of its climbs (a few seconds per layer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hmapsearch.field.dubins import shortest
from hmapsearch.field.separation import (
    least_separation,
    pads,
    separated,
    takeoff_delays,
    with_holds,
)

#: Metres above home at which a fixed-wing's landing approach begins, and the glide's length
#: per metre of height (a 1:10 slope, 5.7°).
APPROACH_ALT_M, GLIDE = 30.0, 10.0
#: Bank angle of a fixed-wing's loiters (degrees) and the acceleration of gravity.
LOITER_BANK_DEG, G = 30.0, 9.80665


@dataclass(frozen=True)
class Profile:
    """How a vehicle type climbs and descends (see the module docstring)."""

    climb_ms: float
    sink_ms: float
    takeoff_pitch_deg: float


PROFILES = {"multirotor": Profile(2.5, 1.0, 0.0), "fixedwing": Profile(3.0, 2.0, 15.0)}


@dataclass(frozen=True, kw_only=True)
class Sortie:
    """One UAV's sortie.

    Attributes:
        uav: Its index (0-based).
        layer: Its altitude layer; ``altitude`` its altitude above home (m).
        takeoff_at_s: Its take-off after the launch (s; later at a shared launch point:
            :mod:`hmapsearch.field.separation`).
        takeoff_s, takeoff_m: From its take-off to the start of the search leg (at ``T0``
            after the launch, the same for all UAVs; a hold included) and the path flown.
        search_s, search_m: The search leg, from its first cell to its last.
        return_s, return_m: From the last search cell to the ground at home (a landing
            hold included).
        land_hold_s: Its hold over a shared launch point before it lands (s).
        reserve_s: The reserve.
        endurance_s: The endurance.
        hold_s: A multirotor's hold at its first waypoint (0 for a fixed-wing).
        takeoff_xy: Where a fixed-wing's climb-out ends (grid CRS m), else the launch point.
        approach_xy: Where a fixed-wing's landing approach begins (``finish = "land"``).
        track: ``(n, 4)`` times after launch (s), grid CRS x, y and height above home (m),
            from its take-off to its touch-down.
    """

    uav: int
    layer: int
    altitude: float
    takeoff_s: float
    takeoff_m: float
    search_s: float
    search_m: float
    return_s: float
    return_m: float
    reserve_s: float
    endurance_s: float
    hold_s: float
    takeoff_xy: tuple[float, float]
    approach_xy: tuple[float, float] | None
    track: np.ndarray
    takeoff_at_s: float = 0.0
    land_hold_s: float = 0.0

    @property
    def total_s(self) -> float:
        """Take-off + search + return + reserve."""
        return self.takeoff_s + self.search_s + self.return_s + self.reserve_s

    def as_dict(self) -> dict:
        """The budget as plain data (``plan.json``)."""
        r = 1
        return {"uav": self.uav + 1, "altitude_m": self.altitude,
                "takeoff_s": round(self.takeoff_s, r), "takeoff_m": round(self.takeoff_m, r),
                "search_s": round(self.search_s, r), "search_m": round(self.search_m, r),
                "return_s": round(self.return_s, r), "return_m": round(self.return_m, r),
                "reserve_s": round(self.reserve_s, r), "total_s": round(self.total_s, r),
                "endurance_s": round(self.endurance_s, r), "hold_s": round(self.hold_s, r),
                "takeoff_at_s": round(self.takeoff_at_s, r),
                "land_hold_s": round(self.land_hold_s, r),
                "fits": bool(self.total_s <= self.endurance_s + 1e-6)}

    def line(self) -> str:
        """One line of the printed budget."""
        km = (self.takeoff_m + self.search_m + self.return_m) / 1000.0
        turn = ""
        if self.takeoff_at_s > 0.0 or self.land_hold_s > 0.0:
            turn = (f" (off at +{self.takeoff_at_s:.0f} s from a shared launch point, a "
                    f"{self.land_hold_s:.0f} s hold over it before landing)")
        return (f"UAV {self.uav + 1} at {self.altitude:g} m{turn}: take-off "
                f"{self.takeoff_s / 60:.1f} "
                f"+ search {self.search_s / 60:.1f} + return {self.return_s / 60:.1f} + reserve "
                f"{self.reserve_s / 60:.1f} = {self.total_s / 60:.1f} min of "
                f"{self.endurance_s / 60:g} ({100 * self.total_s / self.endurance_s:.0f} %); "
                f"{self.takeoff_m / 1000:.2f} + {self.search_m / 1000:.2f} + "
                f"{self.return_m / 1000:.2f} = {km:.2f} km")


@dataclass(frozen=True, kw_only=True)
class Geometry:
    """What the sorties of a team need of the mission and its map, in grid CRS metres.

    Attributes:
        launch: ``(m, 2)`` launch points.
        first: ``(m, 2)`` the centres of their cells (each search leg's first cell).
        heading: ``(m, 2)`` unit vectors from each launch point towards the sighting.
        speeds: Each UAV's cruise speed (m/s).
        vehicles: Each UAV's ``multirotor`` or ``fixedwing``; ``finish``: ``rtl`` or ``land``.
        altitudes: The altitude of each layer (m above home).
        reserves: Each UAV's reserve; ``endurances``: each UAV's endurance (s).
        pad: Each UAV's launch pad (the first UAV sharing its launch point); ``delays``: its
            take-off after the launch (s); ``interval``: ``uavs.takeoff_interval_s``.
        radii: Each UAV's turn radius (m; 0: a multirotor's sharp turns).
    """

    launch: np.ndarray
    first: np.ndarray
    heading: np.ndarray
    speeds: tuple[float, ...]
    vehicles: tuple[str, ...]
    finish: str
    altitudes: tuple[float, ...]
    reserves: tuple[float, ...]
    endurances: tuple[float, ...]
    pad: tuple[int, ...] = ()
    delays: tuple[float, ...] = ()
    interval: float = 0.0
    radii: tuple[float, ...] = ()

    def radius(self, v: int) -> float:
        """UAV ``v``'s turn radius (m): the curves it flies from its take-off to home."""
        return self.radii[v] if self.radii and self.fixed(v) else 0.0

    def delay(self, v: int) -> float:
        """UAV ``v``'s take-off after the launch (s)."""
        return self.delays[v] if self.delays else 0.0

    def pads(self) -> tuple[int, ...]:
        return self.pad if self.pad else tuple(range(len(self.launch)))

    def profile(self, v: int) -> Profile:
        return PROFILES[self.vehicles[v]]

    def fixed(self, v: int) -> bool:
        """Whether UAV ``v`` is a fixed-wing."""
        return self.vehicles[v] == "fixedwing"

    def climb_out(self, v: int, alt: float) -> np.ndarray:
        """Where UAV ``v`` reaches altitude ``alt`` (a fixed-wing's take-off waypoint)."""
        if not self.fixed(v):
            return self.launch[v]
        return self.launch[v] + self.heading[v] * self.speeds[v] * alt / self.profile(v).climb_ms


def geometry(mission, fm) -> Geometry:
    """The :class:`Geometry` of a mission on its map."""
    u = mission.uavs
    fleet = u.fleet()
    cell = fm.cell
    pts = np.array([fm.tm.lonlat_to_cell(*a.launch) for a in fleet], dtype=np.float64) * cell
    seen = np.array(fm.tm.lonlat_to_cell(*mission.sighting.lonlat), dtype=np.float64) * cell
    d = seen - pts
    n = np.hypot(d[:, 0], d[:, 1])[:, None]
    heading = np.where(n > 1e-9, d / np.maximum(n, 1e-9), np.array([0.0, 1.0]))
    base = min(a.altitude_m for a in fleet)
    alts = tuple(base + i * float(u.altitude_step_m) for i in range(len(fleet)))
    first = np.floor(pts / cell) * cell + cell / 2.0
    pad = pads(pts, u.min_separation_m)
    return Geometry(pad=pad, delays=takeoff_delays(pad, u.takeoff_interval_s),
                    interval=float(u.takeoff_interval_s), launch=pts, first=first, heading=heading,
                    speeds=tuple(float(a.speed_ms) for a in fleet),
                    vehicles=tuple(a.vehicle for a in fleet), finish=u.finish, altitudes=alts,
                    reserves=tuple(a.reserve_s for a in fleet),
                    endurances=tuple(60.0 * float(a.endurance_min) for a in fleet),
                    radii=tuple(a.turn_radius for a in fleet))


def move_lengths(paths: np.ndarray) -> np.ndarray:
    """``(steps - 1, m)`` flight length of each move in footprints (1, or √2 diagonally)."""
    d = np.abs(np.diff(paths, axis=0)).sum(axis=2)
    return np.where(d == 2, math.sqrt(2.0), d.astype(np.float64))


def cell_xy(cells: np.ndarray, cell: float) -> np.ndarray:
    """``(n, 2)`` grid-CRS ``x, y`` (from the map's corner) of the centres of ``(row, col)``
    cells."""
    cells = np.asarray(cells, dtype=np.float64)
    return np.c_[cells[:, 1] + 0.5, cells[:, 0] + 0.5] * cell


@dataclass(frozen=True)
class Flown:
    """A fixed-wing's search leg as flown: its heading at the first cell and at the last
    (radians) and its length along the curves (m)."""

    psi0: float
    psi_end: float
    metres: float


def flown_of(flight) -> Flown | None:
    """The :class:`Flown` of a :class:`~hmapsearch.field.flight.Flight` (``None``: a
    multirotor, whose legs are straight)."""
    if flight.psi is None or flight.radius <= 0.0:
        return None
    return Flown(float(flight.psi[0]), float(flight.psi[-1]), flight.search_metres())


#: Headings tried for the end of a curve to a point (any heading): every 5°.
FREE_HEADINGS = np.radians(np.arange(0.0, 360.0, 5.0))


def to_point(start: tuple[float, float, float], goal: np.ndarray, r: float) -> float:
    """The length (m) of the shortest curve of radius ``r`` from pose ``start`` to the point
    ``goal``, arriving on any heading (the best of :data:`FREE_HEADINGS`)."""
    gx, gy = float(goal[0]), float(goal[1])
    if math.hypot(gx - start[0], gy - start[1]) < 1e-9:
        return 0.0
    return min(shortest(start, (gx, gy, float(h)), r).length for h in FREE_HEADINGS)


def _arrival(g: Geometry, v: int, alt: float, first: np.ndarray,
             psi0: float | None = None) -> tuple[float, float]:
    """``(seconds, metres)`` from UAV ``v``'s take-off to its first search cell at ``alt``:
    a fixed-wing flies the Dubins curve from its climb-out to the first cell's pose
    (``psi0``, the heading its search leg starts on)."""
    p = g.profile(v)
    top = g.climb_out(v, alt)
    climb = alt / p.climb_ms
    horiz = float(np.hypot(*(top - g.launch[v])))
    if g.radius(v) > 0.0 and psi0 is not None:
        out = (float(top[0]), float(top[1]), math.atan2(g.heading[v][1], g.heading[v][0]))
        on = shortest(out, (float(first[0]), float(first[1]), psi0), g.radius(v)).length
    else:
        on = float(np.hypot(*(first - top)))
    return climb + on / g.speeds[v], math.hypot(horiz, alt) + on


def search_start(g: Geometry) -> float:
    """``T0``: seconds from the launch until every UAV, in any layer, can be at its first
    search cell (the centre of its launch cell) after its take-off, in whole seconds; for a
    fixed-wing on the worst heading its search leg may start on (a multiple of 22.5°)."""
    top = max(g.altitudes)
    psis = [None] if not g.radii else [k * math.pi / 8 for k in range(16)]
    return float(math.ceil(max(g.delay(v) + _arrival(g, v, top, g.first[v], psi)[0] - 1e-9
                               for v in range(len(g.first))
                               for psi in (psis if g.radius(v) > 0.0 else [None]))))


def _home_legs(g: Geometry, v: int, alt: float, last: np.ndarray, hold: float = 0.0,
               psi: float | None = None
               ) -> tuple[list[tuple[float, float, float, float]], tuple[float, float] | None]:
    """The way home from ``last`` as ``(dt, x, y, z)`` steps (a ``hold`` over the pad, or the
    approach, before the descent), and a landing approach's start; a fixed-wing leaving its
    last cell on heading ``psi`` flies the curve (:func:`to_point`)."""
    p, home, speed = g.profile(v), g.launch[v], g.speeds[v]
    legs = []

    def fly(to: np.ndarray) -> float:
        if g.radius(v) > 0.0 and psi is not None:
            return to_point((float(last[0]), float(last[1]), psi), to, g.radius(v)) / speed
        return float(np.hypot(*(to - last))) / speed

    if g.fixed(v) and g.finish == "land":
        away = last - home
        n = float(np.hypot(*away))
        u = away / n if n > 1e-9 else -g.heading[v]
        low = min(APPROACH_ALT_M, alt)
        app = home + u * GLIDE * low
        legs.append((fly(app), *app, alt))
        if hold > 0.0:
            legs.append((hold, *app, alt))
        legs.append(((alt - low) / p.sink_ms, *app, low))  # loiter down
        legs.append((GLIDE * low / speed, *home, 0.0))
        return legs, (float(app[0]), float(app[1]))
    legs.append((fly(home), *home, alt))
    if hold > 0.0:
        legs.append((hold, *home, alt))
    legs.append((alt / p.sink_ms, *home, 0.0))  # descend (a fixed-wing loiters down)
    return legs, None


def sortie(g: Geometry, v: int, layer: int, xy: np.ndarray, secs: np.ndarray,
           t0: float, land_hold: float = 0.0, flown: Flown | None = None) -> Sortie:
    """UAV ``v``'s sortie in ``layer``: search cells ``xy`` (``(n, 2)`` grid CRS m) reached
    ``secs`` after the search starts at ``t0`` (after the launch), a ``land_hold`` over its
    pad before it lands; a fixed-wing's search leg ``flown`` along its curves (its take-off
    and its way home then flown as curves too: the budget's times and distances are those of
    the flown curve)."""
    alt, p = g.altitudes[layer], g.profile(v)
    top = g.climb_out(v, alt)
    off = g.delay(v)
    arrive, takeoff_m = _arrival(g, v, alt, xy[0], None if flown is None else flown.psi0)
    arrive += off
    hold = max(t0 - arrive, 0.0) if not g.fixed(v) else 0.0
    early = 0.0 if not g.fixed(v) else max(t0 - arrive, 0.0)
    climb = alt / p.climb_ms
    pts = [(off, *g.launch[v], 0.0), (off + climb, *top, alt), (arrive, *xy[0], alt)]
    if hold > 0.0:
        pts.append((t0, *xy[0], alt))
    pts += [(t0 - early + float(s), *c, alt) for s, c in zip(secs[1:], xy[1:], strict=True)]
    legs, approach = _home_legs(g, v, alt, xy[-1], land_hold,
                                None if flown is None else flown.psi_end)
    ret_s = ret_m = 0.0
    for dt, x, y, z in legs:
        t, x0, y0, z0 = pts[-1]
        # a fixed-wing flies on over one point (a loiter, a hold): its speed times the time;
        # a leg between points: along its curve (its time at the speed) or straight
        curved = g.radius(v) > 0.0 and flown is not None
        if (g.fixed(v) and x == x0 and y == y0) or (curved and z == z0):
            ret_m += g.speeds[v] * dt
        else:
            ret_m += math.hypot(math.hypot(x - x0, y - y0), z - z0)
        ret_s += dt
        pts.append((t + dt, x, y, z))
    if flown is not None:
        search_m = flown.metres
    else:
        search_m = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    return Sortie(uav=v, layer=layer, altitude=alt, takeoff_s=t0 - off, takeoff_m=takeoff_m,
                  search_s=float(secs[-1]), search_m=search_m, return_s=ret_s,
                  return_m=ret_m, reserve_s=g.reserves[v], endurance_s=g.endurances[v],
                  hold_s=hold, takeoff_xy=(float(top[0]), float(top[1])),
                  approach_xy=approach, track=np.array(pts, dtype=np.float64),
                  takeoff_at_s=off, land_hold_s=float(land_hold))


def overshoots(g: Geometry, xys: list[np.ndarray], secs: list[np.ndarray],
               t0: float, flown: list[Flown | None] | None = None) -> np.ndarray:
    """Each UAV's ``total_s`` less its endurance in the top layer (the longest descent, so in
    any layer order), a hold over a shared pad included: what its search leg is cut to fit
    (``secs[v]``: its flown times; ``flown[v]``: a fixed-wing's curves)."""
    top = int(np.argmax(g.altitudes))
    flown = flown or [None] * len(xys)
    team = with_holds(lambda v, layer, h: sortie(g, v, layer, xys[v], secs[v], t0, h, flown[v]),
                      [top] * len(xys), g.pads(), g.interval)
    return np.array([s.total_s - s.endurance_s for s in team])


def separated_sorties(g: Geometry, xys: list[np.ndarray], secs: list[np.ndarray], t0: float,
                      min_sep: float, where, flown: list[Flown | None] | None = None
                      ) -> list[Sortie]:
    """The team's sorties in the first layer order (UAV ``i`` in layer ``i`` first) that keeps
    every pair ``min_sep`` apart (:func:`hmapsearch.field.separation.separated`).

    Raises:
        HmapsearchError: no order tried keeps them apart (one line: the closest pair of the
            first order, when and where, ``where(x, y)`` giving the place as text).
    """
    cache: dict[tuple[int, int, float], Sortie] = {}
    flown = flown or [None] * len(xys)

    def make(v: int, layer: int, hold: float) -> Sortie:
        if (v, layer, hold) not in cache:
            cache[(v, layer, hold)] = sortie(g, v, layer, xys[v], secs[v], t0, hold, flown[v])
        return cache[(v, layer, hold)]

    return separated(make, len(xys), g.pads(), g.interval, min_sep, where)


def budget_lines(sorties, min_sep: float) -> list[str]:
    """The printed budget: a line per UAV, and the least separation."""
    if not sorties:
        return []
    lines = ["budget (take-off + search + return + reserve, of the endurance):",
             *("  " + s.line() for s in sorties)]
    if len(sorties) > 1:
        lines.append(f"separation: {least_separation(list(sorties)):.1f} m at least in 3-D "
                     f"along the flown times (uavs.min_separation_m = {min_sep:g})")
    return lines


