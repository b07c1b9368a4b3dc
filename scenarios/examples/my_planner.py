"""An example of a planner of your own, registered by name and used from a scenario.

``scenarios/examples/custom_planner.toml`` names this file as ``planner.module``; then
``hmapsearch run scenarios/examples/custom_planner.toml --allow-code`` or ``hmapsearch mc``
(with ``--allow-code`` too: the scenario runs this file only with your consent) use it like a
built-in planner (in the Python loop, since it has no compiled form).
"""

from __future__ import annotations

from hmapsearch.planners import Planner
from hmapsearch.vehicle import next_cell


class DensityClimber(Planner, name="density-climber"):
    """Each vehicle takes the admissible move whose next cell holds the most density, and
    breaks ties with the trial's random generator."""

    def plan(self, state):
        ny, nx = state.density.shape
        out = {}
        for v in state.controlled:
            r, c, h = (int(x) for x in (*state.positions[v], state.headings[v]))
            best, moves = -1.0, []
            for turn in range(-3, 4):
                nr, nc, _, ok = next_cell(r, c, h, turn, ny, nx)
                if not ok:
                    continue
                val = float(state.density[nr, nc])
                if val > best:
                    best, moves = val, [turn]
                elif val == best:
                    moves.append(turn)
            out[v] = int(moves[state.rng.integers(len(moves))]) if len(moves) > 1 else moves[0]
        return out


__all__ = ["DensityClimber"]
