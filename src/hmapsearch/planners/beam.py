"""Beam search over look-ahead paths, on the densities predicted for each step."""

from __future__ import annotations

import numpy as np

from hmapsearch.common.validate import integer
from hmapsearch.planners import compiled as pc
from hmapsearch.planners import kernels
from hmapsearch.planners.base import SimState
from hmapsearch.planners.lookahead import PPPPlanner


class BeamPlanner(PPPPlanner, name="beam"):
    """PPP's vehicles, order, *present* and shared *predicted future*, with the exhaustive
    ``7**h`` paths replaced by a beam search, so that look-aheads up to 8 stay cheap.

    Each vehicle in turn grows its paths one move at a time and keeps the ``beam_width`` best
    partial paths at every depth (the mass their footprints cover, each cell once, step ``j``
    scored on the map ``j - 1`` steps ahead as in time-indexed PPP); it takes the first move
    of the best whole path. A beam of width 1 follows the best next cell step by step (greedy
    along the path); a beam of ``7**(h - 1)`` or more prunes nothing and chooses as PPP does.
    Vehicles are planned one after the other in PPP's order, not jointly: a joint beam grows
    by ``7**m`` per depth for ``m`` vehicles, and the order with the shared future is how PPP
    keeps vehicles apart.

    Args:
        lookahead: Steps ``h`` of the look-ahead path, 1..8 (default 3, as the scenario key
            ``planner.lookahead``; the beam pays off from about 5).
        beam_width: Partial paths kept at every depth, 1..4096 (default 16).
        flat_tol: As for PPP: a best score at most this fraction of today's highest value
            steers toward the highest cell.
        map: As for PPP: ``"search"`` (eq. 12) or ``"density"``.
        time_indexed: Score each step on the map predicted for it (default True); False scores
            every step on today's map.
    """

    compiled = pc.BEAM
    share_future = True
    max_lookahead = 8
    max_width = 4096

    def __init__(self, lookahead: int = 3, beam_width: int = 16, flat_tol: float = 1e-9,
                 map: str = "search", time_indexed: bool = True) -> None:
        super().__init__(lookahead=lookahead, flat_tol=flat_tol, map=map,
                         time_indexed=time_indexed)
        self.beam_width = integer(beam_width, "planner.beam_width", lo=1, hi=self.max_width)

    def plan(self, state: SimState) -> dict[int, int]:
        m, ahead, s = self._maps(state)
        order = np.asarray(state.controlled, dtype=np.int64)
        out = np.zeros(order.size, dtype=np.int64)
        kernels.plan_beam(m, ahead, state.positions, state.headings, order, self.lookahead,
                          self.beam_width, state.footprint, self.flat_tol, self.share_future,
                          s.blocked, s.stamp, out)
        return {int(v): int(t) for v, t in zip(order, out, strict=True)}

    def kernel_params(self, setup) -> pc.BeamParams:
        la = super().kernel_params(setup)
        return pc.BeamParams(la.plan_map, la.lookahead, self.beam_width, la.flat_tol,
                             la.share_future, la.h, la.cinv)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(lookahead={self.lookahead}, "
                f"beam_width={self.beam_width}, flat_tol={self.flat_tol:g}, map={self.map!r}, "
                f"time_indexed={self.time_indexed})")
