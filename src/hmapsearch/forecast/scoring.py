r"""Scoring target densities against the true target's cells (pure numpy).

A density ``p`` on the grid is a forecast of the cell the target is in. Over many trials, each
with its density and its true cell ``t``, three standard measures of probabilistic
forecasting say how honest the densities are:

- **Coverage** of the highest-density regions. The region of mass ``q`` is made of the cells of
  highest density, taken until they hold a share ``q`` of the mass; a calibrated forecast has
  the target inside it in a share ``q`` of the trials. It is read through the randomised
  probability integral transform (PIT)

  .. math:: u = \mathrm{mass}(p > p_t) + U \cdot \mathrm{mass}(p = p_t),

  ``U`` uniform on ``[0, 1)``: the cells tied with the true cell's value (common in a binned
  cloud, where many cells hold the same number of particles) join the region in random
  order. The target is inside the region of mass ``q`` when ``u <= q``, so
  ``coverage(q) = share(u <= q)``; a calibrated forecast gives ``u`` uniform and
  ``coverage(q) ≈ q``. Below ``q`` the forecast is over-confident, above it too wide.
  A cell with ``p_t = 0`` has ``u = 1``: never covered.
- **The log score** ``mean log((1 - λ) p_t + λ / n_H)``, ``λ = 0.01`` (:data:`FLOOR`) and
  ``n_H`` the cells with ``H > 0``: a proper score (higher is better) which 1 % of the uniform
  density mixed in keeps finite when ``p_t = 0``. It is reported with its standard error and
  with the share of trials in which ``p_t = 0``.
- **Sharpness**: the mean area (cells) of the region of mass 0.9 (:data:`SHARP`), the last
  cell counted by the share of its mass the region needs (so a uniform density on ``n``
  cells gives ``0.9 n``).

The reference forecast is :func:`uniform`, the uniform density on ``H > 0``: its ``p_t`` is
``1 / n_H``, its log score ``log(1 / n_H)`` exactly, its PIT ``u = U``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hmapsearch.errors import HmapsearchError

#: ``λ``: the share of the uniform density mixed into the log score.
FLOOR = 0.01
#: The coverage levels reported.
LEVELS = (0.5, 0.9)
#: The mass of the region whose area is the sharpness.
SHARP = 0.9
#: The levels of a reliability curve (coverage against ``q``).
RELIABILITY = tuple(round(0.05 * i, 2) for i in range(1, 20))
#: Densities within this relative distance of ``p_t`` count as tied with it.
TIE = 1e-9
#: At most this many density values are worked on at once.
BLOCK = 1 << 22


@dataclass(frozen=True, kw_only=True, slots=True, eq=False)
class Terms:
    """What each trial contributes: its PIT value ``u``, its ``p_t`` and the area of its
    region of mass :data:`SHARP` (one entry per trial)."""

    u: np.ndarray
    p_true: np.ndarray
    area: np.ndarray

    @staticmethod
    def concat(parts: Sequence[Terms]) -> Terms:
        """The terms of several groups of trials, in order."""
        if not parts:
            return Terms(u=np.zeros(0), p_true=np.zeros(0), area=np.zeros(0))
        return Terms(u=np.concatenate([t.u for t in parts]),
                     p_true=np.concatenate([t.p_true for t in parts]),
                     area=np.concatenate([t.area for t in parts]))


@dataclass(frozen=True, kw_only=True, slots=True, eq=False)
class Scores:
    """The scores of a set of densities against their true cells.

    Attributes:
        n: The trials scored (the values below are ``nan`` when there are none).
        coverage: ``{q: share of trials with u <= q}`` for each level asked for.
        log_score: ``mean log((1 - λ) p_t + λ / n_H)``.
        log_score_se: Its standard error (``std / sqrt(n)``, 0 for one trial).
        zero_share: The share of trials with ``p_t = 0``.
        area: The mean area (cells) of the region of mass :data:`SHARP`.
        pit: Each trial's PIT value ``u``.
    """

    n: int
    coverage: dict[float, float]
    log_score: float
    log_score_se: float
    zero_share: float
    area: float
    pit: np.ndarray

    def reliability(self, levels: Sequence[float] = RELIABILITY) -> np.ndarray:
        """Coverage at each of ``levels``: the reliability curve (``nan`` with no trials)."""
        q = np.asarray(levels, dtype=np.float64)
        if self.n == 0:
            return np.full(q.shape, np.nan)
        return (self.pit[None, :] <= q[:, None]).mean(axis=1)

    def as_dict(self) -> dict[str, object]:
        """The figures as JSON-ready values (``None`` for ``nan``)."""
        def num(v: float) -> float | None:
            return None if math.isnan(v) else float(v)

        return {"trials": self.n, "coverage": {f"{q:g}": num(v) for q, v in
                                               self.coverage.items()},
                "log_score": num(self.log_score), "log_score_se": num(self.log_score_se),
                "zero_share": num(self.zero_share), "area90": num(self.area)}


def uniform(hmap: np.ndarray) -> np.ndarray:
    """The reference forecast: the uniform density on the cells with ``H > 0``.

    Raises:
        HmapsearchError: no cell has ``H > 0``.
    """
    mask = np.asarray(hmap) > 0
    n = int(mask.sum())
    if n == 0:
        raise HmapsearchError("the map has no cell with H > 0 to spread a forecast over")
    return mask / n


def _region_area(rows: np.ndarray, q: float) -> np.ndarray:
    """The area of each row's region of mass ``q`` (rows normalised): the cells above the
    level ``v`` at which the region closes, plus the share of a cell at ``v`` it still
    needs."""
    desc = -np.sort(-rows, axis=1)
    cum = np.cumsum(desc, axis=1)
    need = q * cum[:, -1:] * (1.0 - 1e-12)  # rounding must not push the level one cell on
    k = np.minimum((cum < need).sum(axis=1), rows.shape[1] - 1)
    level = desc[np.arange(rows.shape[0]), k]
    above = rows > level[:, None]
    return above.sum(axis=1) + (q - np.where(above, rows, 0.0).sum(axis=1)) / level


def terms(rows: np.ndarray, true_index: np.ndarray, ties: np.ndarray) -> Terms:
    """Each trial's terms from densities flattened to rows.

    Args:
        rows: ``(n, cells)`` densities, each with mass (normalised here).
        true_index: ``(n,)`` the true cell's index in each row.
        ties: ``(n,)`` the ``U`` of each trial's PIT, in ``[0, 1)``.

    Raises:
        HmapsearchError: a row without mass, or negative or non-finite values.
    """
    rows = np.asarray(rows, dtype=np.float64)
    n = rows.shape[0]
    step = max(1, BLOCK // max(rows.shape[1], 1))
    parts = []
    for a in range(0, n, step):
        block = rows[a:a + step]
        if not np.isfinite(block).all() or (block < 0).any():
            raise HmapsearchError("a density to score has negative or non-finite values")
        total = block.sum(axis=1)
        if not (total > 0).all():
            raise HmapsearchError("a density to score has no mass")
        block = block / total[:, None]
        pt = block[np.arange(block.shape[0]), true_index[a:a + step]]
        tol = TIE * pt[:, None]
        above = block > pt[:, None] + tol
        tied = ~above & (block >= pt[:, None] - tol)
        u = (np.where(above, block, 0.0).sum(axis=1)
             + ties[a:a + step] * np.where(tied, block, 0.0).sum(axis=1))
        parts.append(Terms(u=np.minimum(u, 1.0), p_true=pt, area=_region_area(block, SHARP)))
    return Terms.concat(parts)


class FixedForecast:
    """One density scored against many true cells (the uniform reference): each cell's PIT
    parts and the region's area worked out once, so that a trial costs two look-ups. Gives
    :func:`terms` of the density repeated, to rounding.

    Args:
        density: The density (any shape; flattened, normalised here).
    """

    def __init__(self, density: np.ndarray) -> None:
        p = np.asarray(density, dtype=np.float64).reshape(-1)
        total = p.sum()
        if not np.isfinite(p).all() or (p < 0).any() or not total > 0:
            raise HmapsearchError("a density to score has no mass, or negative values")
        p = p / total
        order = np.sort(p)
        cum = np.concatenate([[0.0], np.cumsum(order)])  # cum[j]: mass of the j lowest
        top = cum[-1]
        above = top - cum[np.searchsorted(order, p * (1 + TIE), side="right")]
        at_least = top - cum[np.searchsorted(order, p * (1 - TIE), side="left")]
        self.p = p
        self.above = above
        self.tied = at_least - above
        self.area = float(_region_area(p.reshape(1, -1), SHARP)[0])

    def terms(self, true_index: np.ndarray, ties: np.ndarray) -> Terms:
        """The terms of trials whose true cells are ``true_index`` (flat), PIT draws ``ties``."""
        idx = np.asarray(true_index, dtype=np.int64)
        u = self.above[idx] + np.asarray(ties) * self.tied[idx]
        return Terms(u=np.minimum(u, 1.0), p_true=self.p[idx],
                     area=np.full(idx.shape, self.area))


def summarise(t: Terms, n_hospitable: int, *, levels: Sequence[float] = LEVELS,
              floor: float = FLOOR) -> Scores:
    """The :class:`Scores` of a set of trials' terms (``n_hospitable``: ``n_H``)."""
    n = int(t.u.shape[0])
    if n == 0:
        nan = float("nan")
        return Scores(n=0, coverage={float(q): nan for q in levels}, log_score=nan,
                      log_score_se=nan, zero_share=nan, area=nan, pit=t.u)
    logs = np.log((1.0 - floor) * t.p_true + floor / n_hospitable)
    se = float(logs.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0
    return Scores(n=n, coverage={float(q): float((t.u <= q).mean()) for q in levels},
                  log_score=float(logs.mean()), log_score_se=se,
                  zero_share=float((t.p_true == 0.0).mean()), area=float(t.area.mean()),
                  pit=t.u)


def _ties(ties: np.random.Generator | np.ndarray, n: int) -> np.ndarray:
    if isinstance(ties, np.random.Generator):
        return ties.random(n)
    u = np.asarray(ties, dtype=np.float64).reshape(-1)
    if u.shape[0] != n or not ((u >= 0) & (u < 1)).all():
        raise HmapsearchError(f"ties: expected {n} values in [0, 1), got {u.shape[0]}")
    return u


def score(densities, cells, hmap: np.ndarray, *, ties: np.random.Generator | np.ndarray,
          levels: Sequence[float] = LEVELS, floor: float = FLOOR) -> Scores:
    """Score densities against the true cells.

    Args:
        densities: ``(n, ny, nx)``: trial ``i``'s density (normalised here).
        cells: ``(n, 2)``: trial ``i``'s true cell ``(row, col)``.
        hmap: ``(ny, nx)`` the map: ``n_H`` is the number of cells with ``H > 0``.
        ties: The ``U`` of each trial's PIT: a Generator to draw them from, or ``n`` values
            in ``[0, 1)`` (the same values score two forecasts of the same trials paired).
        levels: The coverage levels ``q``.
        floor: ``λ`` of the log score.

    Raises:
        HmapsearchError: shapes that do not match, a cell off the grid, a density without
            mass.
    """
    h = np.asarray(hmap)
    d = np.asarray(densities, dtype=np.float64)
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if d.ndim != 3 or d.shape[1:] != h.shape or d.shape[0] != c.shape[0]:
        raise HmapsearchError(f"score: densities {d.shape} do not match cells {c.shape} and "
                              f"the map {h.shape}")
    ny, nx = h.shape
    if ((c < 0) | (c >= (ny, nx))).any():
        raise HmapsearchError(f"score: a true cell lies off the {nx} x {ny} grid")
    n_h = int((h > 0).sum())
    if n_h == 0:
        raise HmapsearchError("score: the map has no cell with H > 0")
    u = _ties(ties, d.shape[0])
    t = terms(d.reshape(d.shape[0], -1), c[:, 0] * nx + c[:, 1], u)
    return summarise(t, n_h, levels=levels, floor=floor)
