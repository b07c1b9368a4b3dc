"""PPP (past, present and predicted future), time-indexed or not, and greedy one-step
planners."""

from __future__ import annotations

import math

import numpy as np

from hmapsearch.common.validate import boolean
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import compiled as pc
from hmapsearch.planners import kernels
from hmapsearch.planners.base import Planner, SimState


def _map_and_cinv(setup) -> tuple[np.ndarray, float]:
    """``H`` and ``1 / c`` of a setup, for eq. 12's search map advanced on the predictions."""
    return np.ascontiguousarray(setup.hmap, dtype=np.float64), 1.0 / float(setup.hmap_obj.c)


class _Scratch:
    """Scratch arrays of the lookahead kernels, kept between steps of one trial: the stamps,
    and ``n`` maps ahead (eq. 12's search map advanced on the predicted densities)."""

    def __init__(self, shape: tuple[int, int], n: int) -> None:
        self.blocked = np.zeros(shape, dtype=np.int64)
        self.seen = np.zeros(shape, dtype=np.int64)
        self.stamp = np.zeros(1, dtype=np.int64)
        self.ahead = np.zeros((n, *shape))


class PPPPlanner(Planner, name="ppp"):
    """PPP via surrogate optimisation (SPEC §8), planning on the target density.

    Args:
        lookahead: Steps ``h`` of the look-ahead path (default 3).
        flat_tol: A best score at most ``flat_tol`` times the map's largest value counts as
            flat: the vehicle then steers toward the highest-probability cell.
        map: ``"search"`` plans on the search map of eq. 12 (a look resets a cell, which then
            gathers density again: PPP's *past*); ``"density"`` on the current density alone.
        time_indexed: Score step ``j`` of a path on the map as it will be when that step is
            looked at, ``j - 1`` steps ahead (:attr:`SimState.predicted`: the density model
            advanced without looks), instead of on today's map for every step. On
            ``map = "density"`` that is the predicted density; on ``"search"``, eq. 12's map
            advanced on the predicted densities (cells looked at keep their lowered values,
            every cell gathers the density predicted for it). Step 1 is today's map either
            way: the vehicles look at their next cells after the target's next move, which
            today's density already describes.
    """

    compiled = pc.LOOKAHEAD
    share_future = True
    max_lookahead = 6

    MAPS = ("search", "density")

    def __init__(self, lookahead: int = 3, flat_tol: float = 1e-9, map: str = "search",
                 time_indexed: bool = False) -> None:
        top = self.max_lookahead
        if isinstance(lookahead, bool) or not isinstance(lookahead, int) or not (
                1 <= lookahead <= top):
            raise HmapsearchError(f"planner.lookahead must be an integer 1..{top}, got "
                                  f"{lookahead!r}")
        if isinstance(flat_tol, bool) or not isinstance(flat_tol, (int, float)) or not (
            math.isfinite(flat_tol) and flat_tol >= 0
        ):
            raise HmapsearchError(f"planner.flat_tol must be a number >= 0, got {flat_tol!r}")
        if map not in self.MAPS:
            raise HmapsearchError(f"planner.map must be one of {', '.join(self.MAPS)}; got {map!r}")
        self.lookahead = lookahead
        self.flat_tol = float(flat_tol)
        self.map = map
        self.time_indexed = boolean(time_indexed, "planner.time_indexed")
        self._scratch: _Scratch | None = None

    @property
    def prediction_steps(self) -> int:
        """Step 1 is scored on today's map, so a path of ``h`` steps needs ``h - 1`` ahead."""
        return self.lookahead - 1 if self.time_indexed else 0

    def reset(self, setup, rng) -> None:
        self._scratch = _Scratch(setup.hmap.shape, self.prediction_steps)

    def _maps(self, state: SimState) -> tuple[np.ndarray, np.ndarray, _Scratch]:
        """Today's map, the maps ahead (``(0, ny, nx)`` unless time-indexed) and the scratch."""
        n = self.prediction_steps
        shape = state.density.shape
        s = self._scratch
        if s is None or s.blocked.shape != shape or s.ahead.shape[0] != n:
            s = self._scratch = _Scratch(shape, n)
        m = state.search_map if self.map == "search" else state.density
        if n == 0:
            return m, s.ahead, s
        pred = state.predicted
        if pred is None or pred.shape[0] < n or pred.shape[1:] != shape:
            got = None if pred is None else pred.shape
            raise HmapsearchError(f"planner {self.name!r} with time_indexed needs the density "
                                  f"predicted 1..{n} steps ahead (SimState.predicted), got {got}")
        if self.map == "density":
            return m, pred, s
        hmax = float(state.hmap.max())
        kernels.search_ahead(state.search_map, state.hmap, 1.0 / hmax if hmax > 0 else 0.0,
                             pred, n, s.ahead)
        return m, s.ahead, s

    def plan(self, state: SimState) -> dict[int, int]:
        m, ahead, s = self._maps(state)
        order = np.asarray(state.controlled, dtype=np.int64)
        out = np.zeros(order.size, dtype=np.int64)
        kernels.plan_lookahead(m, ahead, state.positions, state.headings, order,
                               self.lookahead, state.footprint, self.flat_tol, self.share_future,
                               s.blocked, s.seen, s.stamp, out)
        return {int(v): int(t) for v, t in zip(order, out, strict=True)}

    def kernel_params(self, setup) -> pc.LookaheadParams:
        return pc.LookaheadParams(self.MAPS.index(self.map), self.lookahead, self.flat_tol,
                                  self.share_future, *_map_and_cinv(setup))

    def __repr__(self) -> str:
        ti = ", time_indexed=True" if self.time_indexed else ""
        return (f"{type(self).__name__}(lookahead={self.lookahead}, flat_tol={self.flat_tol:g}, "
                f"map={self.map!r}{ti})")


class GreedyPlanner(PPPPlanner, name="greedy"):
    """One-step greedy: the move whose next footprint holds the most density; vehicles only
    avoid each other's present cells (no shared future)."""

    compiled = pc.LOOKAHEAD
    share_future = False

    def __init__(self, flat_tol: float = 1e-9, map: str = "search") -> None:
        super().__init__(lookahead=1, flat_tol=flat_tol, map=map)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(flat_tol={self.flat_tol:g}, map={self.map!r})"
