"""PPP (past, present and predicted future) and greedy one-step planners."""

from __future__ import annotations

import math

import numpy as np

from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import kernels
from hmapsearch.planners.base import Planner, SimState


class _Scratch:
    """Scratch arrays of the lookahead kernel, kept between steps of one trial."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.blocked = np.zeros(shape, dtype=np.int64)
        self.seen = np.zeros(shape, dtype=np.int64)
        self.stamp = np.zeros(1, dtype=np.int64)


class PPPPlanner(Planner, name="ppp"):
    """PPP via surrogate optimisation (SPEC §8), planning on the target density.

    Args:
        lookahead: Steps ``h`` of the look-ahead path (default 3).
        flat_tol: A best score at most ``flat_tol`` times the map's largest value counts as
            flat: the vehicle then steers toward the highest-probability cell.
        map: ``"search"`` plans on the search map of eq. 12 (a look resets a cell, which then
            gathers density again: PPP's *past*); ``"density"`` on the current density alone.
    """

    compiled = kernels.LOOKAHEAD
    share_future = True

    MAPS = ("search", "density")

    def __init__(self, lookahead: int = 3, flat_tol: float = 1e-9, map: str = "search") -> None:
        if isinstance(lookahead, bool) or not isinstance(lookahead, int) or not 1 <= lookahead <= 6:
            raise HmapsearchError(f"planner.lookahead must be an integer 1..6, got {lookahead!r}")
        if not isinstance(flat_tol, (int, float)) or not (
            math.isfinite(flat_tol) and flat_tol >= 0
        ):
            raise HmapsearchError(f"planner.flat_tol must be a number >= 0, got {flat_tol!r}")
        if map not in self.MAPS:
            raise HmapsearchError(f"planner.map must be one of {', '.join(self.MAPS)}; got {map!r}")
        self.lookahead = lookahead
        self.flat_tol = float(flat_tol)
        self.map = map
        self._scratch: _Scratch | None = None

    def reset(self, setup, rng) -> None:
        self._scratch = _Scratch(setup.hmap.shape)

    def plan(self, state: SimState) -> dict[int, int]:
        if self._scratch is None or self._scratch.blocked.shape != state.density.shape:
            self._scratch = _Scratch(state.density.shape)
        s = self._scratch
        order = np.asarray(state.controlled, dtype=np.int64)
        out = np.zeros(order.size, dtype=np.int64)
        m = state.search_map if self.map == "search" else state.density
        kernels.plan_lookahead(m, state.positions, state.headings, order,
                               self.lookahead, state.footprint, self.flat_tol, self.share_future,
                               s.blocked, s.seen, s.stamp, out)
        return {int(v): int(t) for v, t in zip(order, out, strict=True)}

    def kernel_args(self, setup) -> dict[str, object]:
        return {"lookahead": self.lookahead, "flat_tol": self.flat_tol,
                "share_future": self.share_future, "plan_map": self.MAPS.index(self.map)}

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lookahead={self.lookahead}, flat_tol={self.flat_tol:g}, "
                f"map={self.map!r})")


class GreedyPlanner(PPPPlanner, name="greedy"):
    """One-step greedy: the move whose next footprint holds the most density; vehicles only
    avoid each other's present cells (no shared future)."""

    compiled = kernels.LOOKAHEAD
    share_future = False

    def __init__(self, flat_tol: float = 1e-9, map: str = "search") -> None:
        super().__init__(lookahead=1, flat_tol=flat_tol, map=map)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(flat_tol={self.flat_tol:g}, map={self.map!r})"
