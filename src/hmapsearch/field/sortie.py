"""The plan's clock as flown: each aircraft reaches its next cell when its flight gets there.

**The clock [choice].** A step lasts the time the team's fastest aircraft needs to fly one
cell straight (``cell / max speed``). Each aircraft flies its moves at its own speed along the
flown curve (:mod:`hmapsearch.field.flight`: a straight line for a multirotor, a Dubins path
for a fixed-wing), and reaches its next cell at the step nearest that flight time
(``floor(seconds / step + 1/2)``); in between it is on its way and looks at nothing new. A
diagonal move thus takes 1 or 2 steps (1.41 on average), a slower aircraft moves less often,
and a wide turn takes as many steps as its curve is long; every arrival is at most half a
step from its flown time, and a fixed-wing's re-timing (below) adds at most
``(FLYABLE - 1) · √2`` steps (0.35): the drift the plan prints, within one step. A move
never takes less than a step, so
an aircraft reaches at most one cell per step.

Within step ``k``, as in a trial (:mod:`hmapsearch.sim.steps`): every aircraft that reaches a
cell at ``k`` (all of them at the launch) looks at its footprint (its own side in cells:
:meth:`hmapsearch.field.team.Aircraft.cells`); ``q_k = Pd · (mass of p_k looked at)``; the
density advances with those looks (eq. 13); the planner is asked for the next move of the
aircraft that arrived (grouped by footprint, each group with its own ``footprint`` in the
:class:`~hmapsearch.planners.base.SimState`; the others' committed next cells are their present
cells); a fixed-wing takes the flyable turn nearest the one asked for
(:func:`hmapsearch.field.flight.fixed_wing_turn`), and its arrival at its present cell is
re-timed along the curve through the bisector that move sets (its step stays; the drift
printed includes the difference). An aircraft whose next arrival would come after its
endurance, or after the sortie, stops where it is.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from hmapsearch.common import usercode
from hmapsearch.errors import ZeroMassError
from hmapsearch.field.flight import Flight, fixed_wing_turn, move_seconds, next_pose


@dataclass(frozen=True, kw_only=True)
class Sortie:
    """What the flown clock gives.

    Attributes:
        paths: ``(steps, m, 2)`` the last cell each aircraft reached by each step.
        q: ``(steps,)`` probability of a detection at each step given none before.
        kept: The density at the kept steps, before that step's looks.
        flights: Each aircraft's :class:`~hmapsearch.field.flight.Flight`.
    """

    paths: np.ndarray
    q: np.ndarray
    kept: dict[int, np.ndarray]
    flights: tuple[Flight, ...]


def arrival_step(seconds: float, step_s: float) -> int:
    """The plan step at which a flight time falls (half steps round up)."""
    return math.floor(seconds / step_s + 0.5 + 1e-9)


def _looked(cells: list[tuple[int, int, int]], shape: tuple[int, int]) -> np.ndarray:
    """``(n, 2)`` the distinct cells under footprints ``(row, col, side)``."""
    ny, nx = shape
    out = set()
    for row, col, r in cells:
        h = r // 2
        for i in range(max(row - h, 0), min(row + h + 1, ny)):
            for j in range(max(col - h, 0), min(col + h + 1, nx)):
                out.add((i, j))
    return np.array(sorted(out), dtype=np.int64).reshape(-1, 2)


class _Aircraft:
    """The flown state of one aircraft during the sortie."""

    def __init__(self, a, start: tuple[int, int, int], cell_m: float,
                 limit: float | None = None, shape: tuple[int, int] = (0, 0)) -> None:
        self.a = a
        self.limit = a.endurance_min * 60.0 if limit is None else float(limit)
        self.cell, self.head = (start[0], start[1]), start[2]
        self.cells, self.heads, self.seconds, self.steps = [self.cell], [self.head], [0.0], [0]
        self.next_step = 0  # the step it reaches its committed cell (the start: 0)
        self.active = True
        self.radius = a.turn_radius
        self.size = cell_m
        self.shape = shape
        self.psi = [self.head * math.pi / 4]  # a fixed-wing's flown headings

    def commit(self, turn: int, step_s: float, steps: int) -> bool:
        """Take ``turn`` (a fixed-wing: the flyable turn nearest it,
        :func:`~hmapsearch.field.flight.fixed_wing_turn`): the next cell, its flight time and
        step; False (it stops) when that comes after its limit (its endurance, or its search
        leg's cut) or the sortie."""
        speed = self.a.speed_ms
        if self.radius > 0.0:
            mv = fixed_wing_turn(turn, self.cells, self.heads, self.psi, self.size,
                                 self.radius, self.shape)
            new, nh = mv.cell, mv.head
            # the move into the present cell flown to the heading this move sets there
            here = self.seconds[-1] if mv.back is None else self.seconds[-2] + mv.back / speed
            t = here + mv.ahead / speed
        else:
            new, nh = next_pose(self.cell, self.head, turn)
            here = self.seconds[-1]
            t = here + move_seconds(self.cell, self.head, new, nh, self.size, speed, 0.0)
        k = max(arrival_step(t, step_s), self.steps[-1] + 1)
        if t > self.limit + 1e-9 or k >= steps:
            self.active = False
            return False
        if self.radius > 0.0:
            self.seconds[-1] = here
            self.psi[-1] = mv.psi
            self.psi.append(nh * math.pi / 4)
        self.cell, self.head = new, nh
        self.cells.append(new)
        self.heads.append(nh)
        self.seconds.append(t)
        self.steps.append(k)
        self.next_step = k
        return True

    def flight(self) -> Flight:
        return Flight(cells=np.array(self.cells, dtype=np.int64).reshape(-1, 2),
                      heads=np.array(self.heads, dtype=np.int64),
                      seconds=np.array(self.seconds), steps=np.array(self.steps),
                      size=self.size, speed=self.a.speed_ms, radius=self.radius,
                      psi=np.array(self.psi) if self.radius > 0.0 else None)


def fly(setup, fleet, starts, cell_m: float, step_s: float, steps: int, pd: float,
        keep, limits=None) -> Sortie:
    """Run the sortie on the flown clock (see the module docstring).

    Args:
        setup: The plan's trial (:func:`hmapsearch.field.plan.plan_setup`), its footprint the
            largest of the team's (room for every look).
        fleet: The aircraft (:meth:`hmapsearch.field.mission.UavsConfig.fleet`).
        starts: ``(row, col, heading)`` of each at the launch.
        cell_m: The cell side (m).
        step_s: Seconds per step.
        steps: Steps of the sortie.
        pd: Probability of detection of a look.
        keep: Steps at which the density is kept.
        limits: Each aircraft's last flown second (default: its endurance).
    """
    from hmapsearch.density.model import advance
    from hmapsearch.sim import steps as st
    from hmapsearch.sim.engine import Trial

    trial = Trial(setup, 0, engine="python")
    P, S, _, rng = trial.compiled_parts
    planner = trial.planner
    shape = setup.hmap.shape
    limits = [None] * len(fleet) if limits is None else list(limits)
    crafts = [_Aircraft(a, s, cell_m, lim, setup.hmap.shape)
              for a, s, lim in zip(fleet, starts, limits, strict=True)]
    sides = [a.cells(cell_m) for a in fleet]
    keep = {int(k) for k in keep}
    paths = np.empty((steps, len(crafts), 2), dtype=np.int64)
    q = np.zeros(steps)
    kept: dict[int, np.ndarray] = {}
    for k in range(steps):
        S.counters[st.K] = k
        arrived = [v for v, c in enumerate(crafts) if c.active and c.next_step == k]
        paths[k] = [c.cells[-1] if c.next_step <= k else c.cells[-2] for c in crafts]
        p = trial.density
        looked = _looked([(*crafts[v].cell, sides[v]) for v in arrived], shape)
        q[k] = pd * min(float(p[looked[:, 0], looked[:, 1]].sum()), 1.0) if len(looked) else 0.0
        if k in keep:
            kept[k] = np.array(p)
        n = len(looked)
        S.sensed[:n] = looked
        if not advance(P.density, S.ds, S.sensed, n, S.msm, rng):
            raise ZeroMassError("the density lost all its mass on hospitable cells during the "
                                "sortie")
        if arrived and k < steps - 1:
            _plan(trial, planner, arrived, crafts, sides, step_s, steps, P, S, rng)
    return Sortie(paths=paths, q=q, kept=kept, flights=tuple(c.flight() for c in crafts))


def _plan(trial, planner, arrived, crafts, sides, step_s, steps, P, S, rng) -> None:
    """Ask the planner for the next moves of the aircraft that arrived, one footprint group
    at a time; commit them (the aircraft's next cell becomes its present cell)."""
    from hmapsearch.sim import steps as st

    st.predict_ahead(P, S, rng)
    ny, nx = trial.setup.hmap.shape
    for side in sorted({sides[v] for v in arrived}):
        group = tuple(v for v in arrived if sides[v] == side)
        state = dataclasses.replace(trial.sim_state(), controlled=group, footprint=side)
        moves = usercode.planner_turns(planner, usercode.call_planner(planner, state), group,
                                     S.pos, S.head, ny, nx)
        for v in group:
            if crafts[v].commit(moves[v], step_s, steps):
                S.pos[v, 0], S.pos[v, 1] = crafts[v].cell
                S.head[v] = crafts[v].head


def drift_seconds(flights, step_s: float) -> float:
    """The largest gap between an arrival's flown time and its plan step's time (s)."""
    gaps = [np.abs(f.steps * step_s - f.seconds).max() for f in flights if len(f.seconds)]
    return float(max(gaps)) if gaps else 0.0


def flight_lines(fleet, flights, step_s: float, cell_m: float) -> list[str]:
    """The summary's lines on the team, the flown clock and the turns."""
    from hmapsearch.field.flight import tightest_radius, waypoints_xy

    lines = []
    if len({(a.speed_ms, a.footprint_m, a.endurance_min, a.vehicle, a.firmware)
            for a in fleet}) > 1:
        lines.append("team: " + "; ".join(
            f"UAV {a.index + 1} {a.vehicle} ({a.firmware}) {a.speed_ms:g} m/s, footprint "
            f"{a.footprint_m:.4g} m = {a.cells(cell_m)} cell(s), {a.endurance_min:g} min"
            for a in fleet))
    drift = drift_seconds(flights, step_s)
    lines.append(f"clock: a step is {step_s:.3g} s (one {cell_m:.4g} m cell at the fastest "
                 f"UAV's {max(a.speed_ms for a in fleet):g} m/s); each UAV reaches its cells at "
                 f"the step nearest its flown time: drift at most {drift:.2f} s "
                 f"({drift / step_s:.2f} step)")
    for a, f in zip(fleet, flights, strict=True):
        if not a.fixed_wing:
            continue
        xy = waypoints_xy(f)[:, :2]
        tight = tightest_radius(xy)
        straight = np.hypot(*np.diff(f.cells, axis=0).T) * cell_m / a.speed_ms
        extra = np.diff(f.seconds) - straight
        loops = int(np.sum(extra > 0.5 * cell_m / a.speed_ms))
        shown = "none (a straight route)" if math.isinf(tight) else f"{tight:.1f} m"
        lines.append(f"turns: UAV {a.index + 1} (fixed-wing, {a.speed_ms:g} m/s at "
                     f"{a.bank_deg:g} deg bank): turn radius {a.turn_radius:.1f} m; minimum "
                     f"turn radius flown {shown}; {loops} of {len(extra)} moves fly wider than "
                     f"their cells (+{extra.sum():.0f} s of flight), {len(xy)} waypoints")
    return lines


def team_notes(mission, fm) -> tuple[str, ...]:
    """A note for each footprint the grid holds only in part."""
    out = []
    for a in mission.uavs.fleet():
        n = a.cells(fm.cell)
        if a.footprint_m > (n + 0.01) * fm.cell:
            out.append(f"note: UAV {a.index + 1}'s footprint ({a.footprint_m:.4g} m) is "
                       f"counted as {n} x {n} cells of {fm.cell:.4g} m (the largest odd square "
                       "it holds whole); the rest of it is not claimed as looked at")
    return tuple(out)


def look_paths(flights, sides, steps: int) -> np.ndarray:
    """``(steps, width, 2)`` the cells the arrivals of each step look at (each aircraft's
    footprint of ``sides[v]`` cells about the cell it reaches), padded with cells off the map
    (which cover nothing): the plan's own looks, for the walkers of the whole target."""
    per = [[] for _ in range(steps)]
    for f, side in zip(flights, sides, strict=True):
        h = side // 2
        for (r, c), k in zip(f.cells, f.steps, strict=True):
            if k < steps:
                per[k] += [(r + i, c + j) for i in range(-h, h + 1) for j in range(-h, h + 1)]
    out = np.full((steps, max(1, *(len(c) for c in per)), 2), -(10**6), dtype=np.int64)
    for k, c in enumerate(per):
        if c:
            out[k, :len(c)] = c
    return out
