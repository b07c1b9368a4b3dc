r"""The routes as flown: turn radius, the flown curve between planned cells, its times and
the waypoints that make an autopilot fly it.

**Poses.** An aircraft reaches each planned cell at the cell's centre (a multirotor along its
grid heading, ``heading · 45°``, as the planners' moves: :mod:`hmapsearch.vehicle`; a
fixed-wing on its flown heading, below); positions are
in metres from the map's south-west corner (``x`` along the columns, ``y`` along the rows).

**Multirotors** turn on the spot: a move is the straight line between cell centres (one
footprint, or √2 diagonally) and the waypoints are the cell centres where the route turns.

**Fixed-wing aircraft** turn no tighter than :math:`r = v^2 / (g \tan\varphi)` at speed
:math:`v` and bank angle :math:`\varphi` (``uavs.bank_deg``, default 30°; a coordinated level
turn). A move is the shortest Dubins path (:mod:`hmapsearch.field.dubins`) from the pose at one
cell centre to the pose at the next. **The flown heading at a cell [choice]** is the bisector
of the moves into and out of it (the first cell's "move in" is the take-off's heading): the
curve turns *through* the cell rather than arriving on the grid heading of its move. Arriving
on the move's own heading, every 45° turn from a diagonal to a straight move is a sideways step
of one cell, which a 20 m/s aircraft at 30° bank (r = 71 m) flies between 100 m cells only with
a loop, 5.4 times the move's straight length (as is a 90° turn, 5.2 times: the loops of earlier
plans); through the bisector it is an arc of at most 1.11 times. **The moves a fixed-wing can
make [choice]**: a turn whose move, or the move into the cell with the bisector it sets, would
fly more than :data:`FLYABLE` times its straight length (a loop) is not taken: the planner's
choice is replaced by the nearest turn that is flyable (the straighter one on a tie), and only
when none is (heading into a map edge) by the shortest, a loop, the cell keeping the heading it
was reached on. The flown curve passes through every planned cell's
centre, so the footprint covers each planned cell as planned, and a move takes the curve's
length at the aircraft's speed. The waypoints are the vertices of the polygon circumscribed
about each arc (pieces of at most 45°): flown with turns of radius ``r`` tangent to its legs,
that polygon gives back
the Dubins curve exactly, so every pair of consecutive legs is flyable at ``r``
(:func:`tightest_radius`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from hmapsearch.field.dubins import DubinsPath, shortest
from hmapsearch.vehicle import HEADING_STEPS

#: Standard gravity (m/s²).
G = 9.80665
#: The largest heading change between two waypoints on an arc (radians).
ARC_PIECE = math.pi / 4
#: A fixed-wing's move is flyable when its curve is at most this many times its straight
#: length (the curves of the turns it can make are within 1.11 of it; a loop is 3.7 or more).
FLYABLE = 1.25


def turn_radius(speed_ms: float, bank_deg: float) -> float:
    """The radius of a coordinated level turn, ``v² / (g tan φ)`` (m)."""
    return speed_ms * speed_ms / (G * math.tan(math.radians(bank_deg)))


def pose(cell: tuple[int, int], heading: int, size: float) -> tuple[float, float, float]:
    """``(x, y, θ)`` at the centre of ``cell = (row, col)`` flying along ``heading``."""
    return ((cell[1] + 0.5) * size, (cell[0] + 0.5) * size, heading * math.pi / 4)


@dataclass(frozen=True, kw_only=True)
class Flight:
    """One aircraft's route as flown.

    Attributes:
        cells: ``(n, 2)`` the planned cells ``(row, col)`` in the order reached (0: start).
        heads: ``(n,)`` the headings (0..7) on reaching them.
        seconds: ``(n,)`` when each is reached, flown at the aircraft's speed (s after launch).
        steps: ``(n,)`` the plan step at which each is reached (``round(seconds / step)``).
        size: Cell side (m).
        speed: Ground speed (m/s).
        radius: Turn radius (m); 0 for a multirotor (sharp turns).
        psi: ``(n,)`` a fixed-wing's flown heading at each cell (radians; the bisector of
            its moves in and out), ``None``: the grid headings.
    """

    cells: np.ndarray
    heads: np.ndarray
    seconds: np.ndarray
    steps: np.ndarray
    size: float
    speed: float
    radius: float
    psi: np.ndarray | None = None

    def poses(self) -> list[tuple[float, float, float]]:
        """``(x, y, θ)`` at each cell as flown."""
        ps = [pose(tuple(c), int(h), self.size) for c, h in zip(self.cells, self.heads,
                                                                 strict=True)]
        if self.psi is None:
            return ps
        return [(x, y, float(th)) for (x, y, _), th in zip(ps, self.psi, strict=True)]

    def moves(self) -> list[DubinsPath | None]:
        """The flown curve of each move (``None``: a multirotor's straight line)."""
        if self.radius <= 0.0:
            return [None] * (len(self.cells) - 1)
        return [shortest(a, b, self.radius) for a, b in itertools.pairwise(self.poses())]

    def search_metres(self) -> float:
        """The length of the search leg as flown (m): the curves, or the straight lines."""
        if len(self.cells) < 2:
            return 0.0
        if self.radius <= 0.0:
            return float(np.hypot(*np.diff(self.cells, axis=0).T).sum() * self.size)
        return float(sum(m.length for m in self.moves()))


def move_seconds(cell: tuple[int, int], heading: int, new: tuple[int, int], new_heading: int,
                 size: float, speed: float, radius: float) -> float:
    """The flight time of one move (straight for a multirotor, Dubins for a fixed-wing)."""
    if radius <= 0.0:
        return math.hypot(new[0] - cell[0], new[1] - cell[1]) * size / speed
    path = shortest(pose(cell, heading, size), pose(new, new_heading, size), radius)
    return path.length / speed


def bisector(a: float, b: float) -> float:
    """The heading halfway between headings ``a`` and ``b`` (radians; ``a`` for a U-turn)."""
    d = (b - a + math.pi) % (2 * math.pi) - math.pi
    return a + d / 2 if abs(abs(d) - math.pi) > 1e-9 else a


def curve_length(c0: tuple[int, int], psi0: float, c1: tuple[int, int], psi1: float,
                 size: float, radius: float) -> float:
    """The Dubins length (m) from cell ``c0`` flying ``psi0`` to cell ``c1`` flying ``psi1``."""
    a = ((c0[1] + 0.5) * size, (c0[0] + 0.5) * size, psi0)
    b = ((c1[1] + 0.5) * size, (c1[0] + 0.5) * size, psi1)
    return shortest(a, b, radius).length


@dataclass(frozen=True)
class Turn:
    """A fixed-wing's next move: the ``turn``, the next cell and grid heading, the flown
    heading it sets at the present cell (``psi``), the corrected length of the move into the
    present cell (``back``, m; ``None`` at the first cell) and the move's length (``ahead``,
    m, arriving on the move's heading until the move after it is known)."""

    turn: int
    cell: tuple[int, int]
    head: int
    psi: float
    back: float | None
    ahead: float


def fixed_wing_turn(want: int, cells: list, heads: list, psi: list, size: float,
                    radius: float, shape: tuple[int, int]) -> Turn:
    """The move a fixed-wing at ``cells[-1]`` makes when the planner asks for ``want`` (see
    the module docstring): ``want`` when it is flyable, else the nearest flyable turn on the
    map, else the shortest."""
    ny, nx = shape
    here, head = tuple(cells[-1]), int(heads[-1])
    options = []
    for t in range(-3, 4):
        new, nh = next_pose(here, head, t)
        if not (0 <= new[0] < ny and 0 <= new[1] < nx):
            continue
        # the move in runs along the present grid heading (at the first cell: the take-off's)
        out = nh * math.pi / 4
        mid = bisector(head * math.pi / 4, out)
        back = None if len(cells) == 1 else curve_length(tuple(cells[-2]), psi[-2], here, mid,
                                                         size, radius)
        ahead = curve_length(here, mid, new, out, size, radius)
        ok = ahead <= FLYABLE * math.hypot(new[0] - here[0], new[1] - here[1]) * size
        if back is not None:
            ok = ok and back <= FLYABLE * math.hypot(here[0] - cells[-2][0],
                                                     here[1] - cells[-2][1]) * size
        options.append((Turn(t, new, nh, mid, back, ahead), ok))
    flyable = [o for o, ok in options if ok]
    if flyable:
        return min(flyable, key=lambda o: (abs(o.turn - want), abs(o.turn)))
    # none: the present cell keeps the heading it was reached on (its time stands) and the
    # shortest move out is flown, a loop
    into = head * math.pi / 4
    loops = []
    for o, _ in options:
        ahead = curve_length(here, into, o.cell, o.head * math.pi / 4, size, radius)
        loops.append(Turn(o.turn, o.cell, o.head, into, None, ahead))
    return min(loops, key=lambda o: (o.ahead, abs(o.turn)))


def _arc_vertices(path: DubinsPath, t0: float, speed: float) -> list[tuple[float, float, float]]:
    """``(x, y, seconds)`` of the circumscribed polygon's vertices of each arc of ``path``."""
    out = []
    r = path.r
    for kind, s0, length, start in path.arcs():
        alpha = length / r
        n = max(1, math.ceil(alpha / ARC_PIECE - 1e-9))
        piece = alpha / n
        sign = 1.0 if kind == "L" else -1.0
        x, y, th = start
        cx, cy = x - sign * r * math.sin(th), y + sign * r * math.cos(th)
        grow = 1.0 / math.cos(piece / 2)
        for j in range(n):
            s = s0 + (j + 0.5) * piece * r
            px, py, _ = path.pose_at(s)
            out.append((cx + (px - cx) * grow, cy + (py - cy) * grow, t0 + s / speed))
    return out


def waypoints_xy(f: Flight) -> np.ndarray:
    """``(n, 3)`` waypoints ``(x, y, seconds)``: a multirotor's cell centres where it starts,
    turns or ends; a fixed-wing's start, arc-polygon vertices and end (see the module
    docstring)."""
    c = (f.cells[:, ::-1] + 0.5) * f.size  # (x, y)
    if f.radius <= 0.0:
        keep = [0]
        for i in range(1, len(c) - 1):
            if np.any(f.cells[i + 1] - f.cells[i] != f.cells[i] - f.cells[i - 1]):
                keep.append(i)
        if len(c) > 1:
            keep.append(len(c) - 1)
        return np.c_[c[keep], f.seconds[keep]]
    pts = [(c[0, 0], c[0, 1], f.seconds[0])]
    for k, path in enumerate(f.moves()):
        pts += _arc_vertices(path, float(f.seconds[k]), f.speed)
    if len(c) > 1:
        pts.append((c[-1, 0], c[-1, 1], f.seconds[-1]))
    return np.asarray(pts, dtype=np.float64)


def turn_angles(xy: np.ndarray) -> np.ndarray:
    """``(n,)`` the heading change at each vertex of a polyline (0 at its ends), radians."""
    out = np.zeros(len(xy))
    if len(xy) < 3:
        return out
    d = np.diff(xy, axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    out[1:-1] = np.abs((a[1:] - a[:-1] + math.pi) % (2 * math.pi) - math.pi)
    return out


def tightest_radius(xy: np.ndarray) -> float:
    """The largest radius at which every pair of consecutive legs of the polyline ``xy`` is
    flyable: turns tangent to both legs whose tangent points, ``R tan(θ / 2)`` from each
    vertex, fit on every leg (``inf`` for a straight route)."""
    th = np.tan(turn_angles(xy) / 2)
    need = th[:-1] + th[1:]
    legs = np.hypot(*np.diff(xy, axis=0).T)
    ok = need > 1e-12
    return float(np.min(legs[ok] / need[ok])) if ok.any() else math.inf


def fillet_curve(xy: np.ndarray, r: float, spacing: float) -> np.ndarray:
    """``(n, 2)`` points of the curve an aircraft flies along the polyline ``xy`` turning at
    radius ``r`` tangent to the legs (the legs must be flyable: :func:`tightest_radius`)."""
    th = turn_angles(xy)
    out = [xy[0]]
    for i in range(1, len(xy)):
        a, b = xy[i - 1], xy[i]
        u = (b - a) / max(np.hypot(*(b - a)), 1e-12)
        t_in = r * math.tan(th[i] / 2) if i < len(xy) - 1 else 0.0
        t_out = r * math.tan(th[i - 1] / 2) if i > 1 else 0.0
        p0, p1 = a + u * t_out, b - u * t_in
        n = max(2, math.ceil(np.hypot(*(p1 - p0)) / spacing) + 1)
        out.extend(p0 + (p1 - p0) * s for s in np.linspace(0.0, 1.0, n))
        if i < len(xy) - 1 and th[i] > 1e-12:
            w = xy[i + 1] - b
            w = w / max(np.hypot(*w), 1e-12)
            cross = u[0] * w[1] - u[1] * w[0]
            normal = np.array([-u[1], u[0]]) * (1.0 if cross > 0 else -1.0)
            centre = p1 + normal * r
            a0 = math.atan2(*(p1 - centre)[::-1])
            sweep = th[i] * (1.0 if cross > 0 else -1.0)
            m = max(2, math.ceil(r * th[i] / spacing) + 1)
            for s in np.linspace(0.0, 1.0, m):
                ang = a0 + sweep * s
                out.append(centre + r * np.array([math.cos(ang), math.sin(ang)]))
    return np.asarray(out)


def next_pose(cell: tuple[int, int], heading: int, turn: int) -> tuple[tuple[int, int], int]:
    """The cell and heading after turning by ``turn`` (× 45°) and moving one cell."""
    h = (heading + turn) % 8
    return (cell[0] + int(HEADING_STEPS[h, 0]), cell[1] + int(HEADING_STEPS[h, 1])), h
