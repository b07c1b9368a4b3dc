"""Grid geometry: shape, cell size, cell centres and world <-> cell conversion.

Arrays are indexed ``[row, col]``: the row index follows the axis ``x2`` (upwards, "y"), the
column index follows ``x1`` ("x"). The origin is the lower-left corner of the map, so cell
``(row, col)`` covers ``[col*dx, (col+1)*dx) x [row*dy, (row+1)*dy)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hmapsearch.errors import HmapsearchError


@dataclass(frozen=True, kw_only=True, slots=True)
class Grid:
    """A rectangular grid of ``ny x nx`` cells of size ``dx x dy``.

    Args:
        nx: Number of columns (cells along ``x1``).
        ny: Number of rows (cells along ``x2``).
        dx: Cell width along ``x1`` (world units).
        dy: Cell height along ``x2`` (world units).
    """

    nx: int
    ny: int
    dx: float = 1.0
    dy: float = 1.0

    def __post_init__(self) -> None:
        for name in ("nx", "ny"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 2:
                raise HmapsearchError(f"grid.{name} must be an integer >= 2, got {value!r}")
        for name in ("dx", "dy"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise HmapsearchError(f"grid.{name} must be a finite number > 0, got {value!r}")

    @classmethod
    def square(cls, n: int, cell: float = 1.0) -> Grid:
        """An ``n x n`` grid of square cells."""
        return cls(nx=n, ny=n, dx=cell, dy=cell)

    @property
    def shape(self) -> tuple[int, int]:
        """Array shape ``(ny, nx)``."""
        return (self.ny, self.nx)

    @property
    def size(self) -> int:
        return self.nx * self.ny

    @property
    def spacing(self) -> tuple[float, float]:
        """``(dx, dy)``, as :func:`hmapsearch.density.propagate` takes it."""
        return (float(self.dx), float(self.dy))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` in world units, as matplotlib's ``imshow`` takes it."""
        return (0.0, self.nx * self.dx, 0.0, self.ny * self.dy)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates of the cell centres as two ``(ny, nx)`` arrays ``(x, y)``."""
        x = (np.arange(self.nx) + 0.5) * self.dx
        y = (np.arange(self.ny) + 0.5) * self.dy
        return np.meshgrid(x, y)

    def centre_of(self, row: int, col: int) -> tuple[float, float]:
        """World ``(x, y)`` of the centre of cell ``(row, col)``."""
        return ((col + 0.5) * self.dx, (row + 0.5) * self.dy)

    def contains(self, x: float, y: float) -> bool:
        """Whether the world point ``(x, y)`` lies on the map."""
        return 0.0 <= x < self.nx * self.dx and 0.0 <= y < self.ny * self.dy

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The ``(row, col)`` of the cell holding world point ``(x, y)``.

        Raises:
            HmapsearchError: the point lies off the map.
        """
        if not (math.isfinite(x) and math.isfinite(y)) or not self.contains(x, y):
            raise HmapsearchError(
                f"point ({x!r}, {y!r}) lies off the map, whose extent is "
                f"x in [0, {self.nx * self.dx:g}), y in [0, {self.ny * self.dy:g})"
            )
        return (int(y // self.dy), int(x // self.dx))

    def in_bounds(self, row: int, col: int) -> bool:
        return 0 <= row < self.ny and 0 <= col < self.nx
