"""The random-walk floor and the two readings of the paper's exhaustive search."""

from __future__ import annotations

import math

import numpy as np

from hmapsearch.planners import compiled as pc
from hmapsearch.planners import kernels
from hmapsearch.planners.base import Planner, SimState


class RandomPlanner(Planner, name="random"):
    """A uniformly random admissible move each step: the floor any planner must beat."""

    compiled = pc.RANDOM

    def plan(self, state: SimState) -> dict[int, int]:
        order = np.asarray(state.controlled, dtype=np.int64)
        out = np.zeros(order.size, dtype=np.int64)
        ny, nx = state.density.shape
        kernels.plan_random(state.positions, state.headings, order, ny, nx, state.rng, out)
        return {int(v): int(t) for v, t in zip(order, out, strict=True)}

    def kernel_params(self, setup) -> pc.RandomParams:
        return pc.RandomParams()


class _GoalPlanner(Planner):
    """Follows per-vehicle goal lists (:func:`kernels.plan_goals`); ignores the density."""

    def goal_lists(self, setup) -> list[np.ndarray]:
        raise NotImplementedError

    _built_for: object = None

    def _build(self, setup) -> None:
        """The goal lists of a setup, built once per setup (not once per trial)."""
        if self._built_for is setup:
            return
        lists = self.goal_lists(setup)
        self._offsets = np.zeros(len(lists) + 1, dtype=np.int64)
        self._offsets[1:] = np.cumsum([len(g) for g in lists])
        self._goals = (np.concatenate(lists).astype(np.int64) if self._offsets[-1]
                       else np.zeros((0, 2), dtype=np.int64))
        self._built_for = setup

    def reset(self, setup, rng) -> None:
        self._build(setup)
        self._cursor = self._offsets[:-1].copy()
        self._own_seen = np.zeros((len(self._offsets) - 1, *setup.hmap.shape), dtype=np.bool_)

    def plan(self, state: SimState) -> dict[int, int]:
        order = np.asarray(state.controlled, dtype=np.int64)
        out = np.zeros(order.size, dtype=np.int64)
        ny, nx = state.density.shape
        kernels.plan_goals(state.positions, state.headings, order, self._goals, self._offsets,
                           self._cursor, self._own_seen, state.footprint, ny, nx, out)
        return {int(v): int(t) for v, t in zip(order, out, strict=True)}

    def kernel_params(self, setup) -> pc.GoalParams:
        self._build(setup)
        return pc.GoalParams(self._goals, self._offsets)


def _lanes(values: np.ndarray, spacing: int) -> np.ndarray:
    return np.floor(values / spacing + 0.5).astype(np.int64)


def road_arms(setup) -> list[np.ndarray]:
    """The hospitable cells grouped into the road arms leaving the last-known position.

    Each arm's cells are ordered as a boustrophedon sweep outward: lanes parallel to the arm,
    ``r`` cells apart, the first lane outward, the next back, and so on. Arms come in pairs of
    opposite directions, so that a vehicle at the end of one sweep crosses the junction into
    the next. Without a road network the arms are eight 45° sectors. Lanes are ``r`` cells
    apart, ``r`` the footprint side.
    """
    h = setup.hmap
    rows, cols = np.nonzero(h > 0)
    jr, jc = setup.last_known_cell
    dy = rows - jr
    dx = cols - jc
    angles = setup.road_angles or tuple(np.arange(8) * 45.0)
    arms_rad = np.radians(np.asarray(angles, dtype=float))
    ang = np.arctan2(dy, dx)
    diff = np.abs(np.angle(np.exp(1j * (ang[:, None] - arms_rad[None, :]))))
    owner = np.argmin(diff, axis=1)
    # pair opposite arms: a, a+180, b, b+180, ...
    order: list[int] = []
    for i, a in enumerate(angles):
        if i in order:
            continue
        order.append(i)
        opp = [j for j, b in enumerate(angles)
               if j not in order and abs(math.remainder(b - a - 180.0, 360.0)) < 1e-6]
        if opp:
            order.append(opp[0])
    arms = []
    for i in order:
        sel = owner == i
        if not sel.any():
            continue
        u = np.array([math.cos(arms_rad[i]), math.sin(arms_rad[i])])
        along = dx[sel] * u[0] + dy[sel] * u[1]
        perp = -dx[sel] * u[1] + dy[sel] * u[0]
        lane = _lanes(perp, max(setup.footprint, 1))
        # lanes from one side of the road to the other, the direction alternating
        rank = np.unique(lane, return_inverse=True)[1].ravel()
        key_along = np.where(rank % 2 == 0, along, -along)
        idx = np.lexsort((key_along, rank))
        arms.append(np.stack([rows[sel][idx], cols[sel][idx]], axis=1))
    return arms


class ExhaustiveRoadPlanner(_GoalPlanner, name="exhaustive-road"):
    """The paper's baseline, first reading: fly to the last-known position, then sweep the
    hospitable cells outward along the roads. Arms are dealt to the converging vehicles
    round-robin; each vehicle skips only what it has sensed itself."""

    compiled = pc.GOALS

    def goal_lists(self, setup) -> list[np.ndarray]:
        conv = [v for v in range(setup.n_vehicles) if setup.converging[v]]
        arms = road_arms(setup)
        lists = [np.zeros((0, 2), dtype=np.int64) for _ in range(setup.n_vehicles)]
        start = np.array([setup.last_known_cell], dtype=np.int64)
        for i, v in enumerate(conv):
            mine = [arms[a] for a in range(i, len(arms), len(conv))] if arms else []
            lists[v] = np.concatenate([start, *mine]) if mine else start
        return lists


def expanding_rings(setup, arms: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """The rings of the expanding search: each ring the arms' cells within radius ``R``.

    ``R`` is 4, 8, 16, ... footprints (straight-line distance of a cell's centre from the
    last-known cell, in cells), doubled until a ring holds every hospitable cell. Each ring
    keeps the arms' sweep order (:func:`road_arms`): out along one arm's lanes to ``R``, across
    the junction into the opposite arm, and so on.
    """
    arms = road_arms(setup) if arms is None else arms
    if not arms:
        return []
    jr, jc = setup.last_known_cell
    dist = [np.hypot(a[:, 0] - jr, a[:, 1] - jc) for a in arms]
    far = max(float(d.max()) for d in dist)
    radius = 4.0 * max(setup.footprint, 1)
    rings = []
    while True:
        rings.append(np.concatenate([a[d <= radius] for a, d in zip(arms, dist, strict=True)]))
        if radius >= far:
            return rings
        radius *= 2.0


class ExhaustiveExpandingPlanner(_GoalPlanner, name="exhaustive-expanding"):
    """The paper's baseline, a second reading: an expanding search, uncoordinated.

    Every converging vehicle does the whole pattern on its own, sharing nothing: fly to the
    last-known position, sweep every road arm out to radius 4 footprints
    (:func:`expanding_rings`), come back to the last-known position, sweep out to 8, then 16,
    ... footprints. Before each return it forgets what it has seen (:data:`kernels.FORGET`), so
    every ring sweeps its inner part again: the target may have driven back into it.
    """

    compiled = pc.GOALS

    def goal_lists(self, setup) -> list[np.ndarray]:
        start = np.array([setup.last_known_cell], dtype=np.int64)
        forget = np.array([kernels.FORGET], dtype=np.int64)
        parts: list[np.ndarray] = []
        for i, ring in enumerate(expanding_rings(setup)):
            parts += ([forget] if i else []) + [start, ring.astype(np.int64)]
        pattern = np.concatenate(parts) if parts else start
        return [pattern if setup.converging[v] else np.zeros((0, 2), dtype=np.int64)
                for v in range(setup.n_vehicles)]


class LawnmowerPlanner(_GoalPlanner, name="lawnmower"):
    """The paper's baseline, second reading: the classical boustrophedon sweep of the whole
    map, one horizontal strip per converging vehicle, lanes ``r`` cells apart."""

    compiled = pc.GOALS

    def goal_lists(self, setup) -> list[np.ndarray]:
        ny, nx = setup.hmap.shape
        conv = [v for v in range(setup.n_vehicles) if setup.converging[v]]
        lists = [np.zeros((0, 2), dtype=np.int64) for _ in range(setup.n_vehicles)]
        r = max(setup.footprint, 1)
        bounds = np.linspace(0, ny, len(conv) + 1).round().astype(int) if conv else []
        for i, v in enumerate(conv):
            lo, hi = bounds[i], bounds[i + 1]
            lane_rows = list(range(lo + r // 2, hi, r)) or [lo]
            # start the sweep from the strip's side nearest the vehicle
            if abs(setup.starts[v].row - lo) > abs(setup.starts[v].row - (hi - 1)):
                lane_rows = lane_rows[::-1]
            left_first = setup.starts[v].col < nx / 2
            cells = []
            for k, row in enumerate(lane_rows):
                cs = range(nx) if (k % 2 == 0) == left_first else range(nx - 1, -1, -1)
                cells.extend((row, c) for c in cs)
            lists[v] = np.array(cells, dtype=np.int64)
        return lists
