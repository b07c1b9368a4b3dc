r"""Vehicle cell kinematics (paper eq. 8, Fig. 2c) and sensor footprints.

A vehicle's state is ``(row, col, heading)`` with the heading one of eight directions
``0..7`` (``heading · 45°``, counter-clockwise from ``+x1``). Each step it turns by
``δ ∈ {-3, ..., 3}`` (``δ · 45°``: seven choices, never straight back) and moves one cell in
the new heading. Diagonal and straight steps count alike. A move off the map is not admissible.

The footprint is a square of ``r x r`` cells centred on the vehicle (``r`` odd, default 1: the
vehicle's own cell).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from hmapsearch.errors import HmapsearchError
from hmapsearch.grid import Grid

#: ``(drow, dcol)`` of the eight headings, heading ``k`` at ``k · 45°`` from ``+x1``.
HEADING_STEPS = np.array(
    [(0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1)], dtype=np.int64
)
#: The seven admissible turns, in units of 45°.
TURNS = np.array([0, -1, 1, -2, 2, -3, 3], dtype=np.int64)  # tie-break order: straight first


@njit(cache=True, nogil=True)
def next_cell(row, col, heading, turn, ny, nx):  # pragma: no cover - compiled
    """The ``(row, col, heading, ok)`` after turning by ``turn`` and moving one cell."""
    h = (heading + turn) % 8
    r = row + HEADING_STEPS[h, 0]
    c = col + HEADING_STEPS[h, 1]
    ok = 0 <= r < ny and 0 <= c < nx
    return r, c, h, ok


def admissible_turns(row: int, col: int, heading: int, grid: Grid) -> list[int]:
    """The turns ``δ`` whose move stays on the map, in the tie-break order of :data:`TURNS`."""
    return [int(t) for t in TURNS if next_cell(row, col, heading, t, grid.ny, grid.nx)[3]]


@njit(cache=True, nogil=True)
def footprint_bounds(row, col, r, ny, nx):  # pragma: no cover - compiled
    """Row and column ranges ``(r0, r1, c0, c1)`` (half-open) of the footprint, clipped."""
    half = r // 2
    return (max(row - half, 0), min(row + half + 1, ny), max(col - half, 0),
            min(col + half + 1, nx))


def heading_towards(row: int, col: int, target: tuple[float, float]) -> int:
    """The heading (0..7) closest to the direction from cell ``(row, col)`` to ``(trow, tcol)``."""
    ang = np.degrees(np.arctan2(target[0] - row, target[1] - col))
    return round(float(ang) / 45.0) % 8


@dataclass(frozen=True, kw_only=True, slots=True)
class VehicleStart:
    """A vehicle's starting cell and heading (0..7)."""

    row: int
    col: int
    heading: int

    def check(self, grid: Grid, name: str = "vehicles.starts") -> None:
        if not grid.in_bounds(self.row, self.col):
            raise HmapsearchError(
                f"{name}: start (row {self.row}, col {self.col}) lies off the "
                f"{grid.ny} x {grid.nx} map"
            )
        if not 0 <= self.heading < 8:
            raise HmapsearchError(f"{name}: heading must be 0..7, got {self.heading!r}")


def corner_starts(grid: Grid, count: int) -> list[VehicleStart]:
    """The paper's default: vehicles at the corners, each heading toward the centre.

    Corners are taken in the order lower-left, lower-right, upper-right, upper-left; more than
    four vehicles continue round the corners again, one cell further in along the diagonal.
    """
    centre = ((grid.ny - 1) / 2, (grid.nx - 1) / 2)
    corners = [(0, 0), (0, grid.nx - 1), (grid.ny - 1, grid.nx - 1), (grid.ny - 1, 0)]
    starts = []
    for v in range(count):
        r, c = corners[v % 4]
        ring = v // 4
        r = r + ring if r == 0 else r - ring
        c = c + ring if c == 0 else c - ring
        if not grid.in_bounds(r, c):
            raise HmapsearchError(f"vehicles.count={count} is too many for corner starts")
        starts.append(VehicleStart(row=r, col=c, heading=heading_towards(r, c, centre)))
    return starts
