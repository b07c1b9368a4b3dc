r"""The search map shared by the vehicles (paper eqs. 9, 10 and 12).

- eq. 9, the static prior: :math:`M_p(x) = \sum_i c_i \exp(-|x - x_{s,i}|^2 / v_i^2)`
  (the minus sign the print dropped restored);
- eq. 10, the real target map ``Mt``: 1 at true static-target cells, 0 elsewhere;
- the sensor matrix ``Ms(k)``: ``Mt`` on the cells sensed at ``k``, 1 elsewhere;
- eq. 12, the update :math:`M(k+1) = M(k) \odot M_s(k) + \tfrac1c M_{pd}(k+1) \odot M_v(k)`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.grid import Grid


@dataclass(frozen=True, kw_only=True, slots=True)
class StaticTarget:
    """A peak of the static prior: position ``(x, y)``, priority ``c`` and uncertainty ``v``."""

    x: float
    y: float
    c: float = 1.0
    v: float = 3.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "c", "v"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise HmapsearchError(
                    f"static target {name} must be a finite number, got {value!r}"
                )
        if self.c <= 0:
            raise HmapsearchError(f"static target c must be > 0, got {self.c!r}")
        if self.v <= 0:
            raise HmapsearchError(f"static target v must be > 0, got {self.v!r}")


def static_prior(grid: Grid, targets: Sequence[StaticTarget]) -> np.ndarray:
    """Eq. 9: the sum of Gaussian peaks ``c_i exp(-|x - xs_i|²/v_i²)`` on the cell centres."""
    x, y = grid.centres()
    m = np.zeros(grid.shape)
    for t in targets:
        grid.cell_of(t.x, t.y)
        with np.errstate(under="ignore"):
            m += t.c * np.exp(-((x - t.x) ** 2 + (y - t.y) ** 2) / (t.v * t.v))
    return m


def target_map(grid: Grid, positions: Sequence[tuple[float, float]]) -> np.ndarray:
    """Eq. 10: 1 at the cells of the true static targets, 0 elsewhere."""
    mt = np.zeros(grid.shape)
    for x, y in positions:
        mt[grid.cell_of(x, y)] = 1.0
    return mt


def sensor_matrix(mt: np.ndarray, sensed: np.ndarray) -> np.ndarray:
    """``Ms(k)``: the real target map on the sensed cells, 1 elsewhere."""
    sensed = np.asarray(sensed, dtype=bool)
    if sensed.shape != mt.shape:
        raise HmapsearchError(f"sensed mask has shape {sensed.shape}, expected {mt.shape}")
    return np.where(sensed, mt, 1.0)


def update_search_map(m: np.ndarray, ms: np.ndarray, mpd_next: np.ndarray, mv: np.ndarray,
                      c: float = 1.0) -> np.ndarray:
    r"""Eq. 12: :math:`M(k+1) = M(k) \odot M_s(k) + \tfrac1c M_{pd}(k+1) \odot M_v(k)`."""
    if not (math.isfinite(c) and c > 0):
        raise HmapsearchError(f"c must be a finite number > 0, got {c!r}")
    for name, a in (("ms", ms), ("mpd_next", mpd_next), ("mv", mv)):
        if np.shape(a) != np.shape(m):
            raise HmapsearchError(f"{name} has shape {np.shape(a)}, expected {np.shape(m)}")
    return m * ms + (mpd_next * mv) / c
