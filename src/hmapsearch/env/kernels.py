"""Compiled parts of the environment: one agent step on the trial's own compiled halves.

:class:`EnvCore` holds a trial's bundles, state and generators in one compiled object, built
once per episode, so a step unboxes one object instead of two NumPy generators (whose unboxing
costs more than the step itself on the paper's maps). :func:`env_step` is the step of
:mod:`hmapsearch.sim.steps` with the agents' actions as the converging vehicles' turns:
``move_target`` (step ``k`` ends), then ``sense_advance`` and ``plan_drive`` of step ``k + 1``,
up to where a Python planner would be asked; the reward is read just before the looks and the
observations just after them (the agents' own in :func:`observe`, the belief windows of a view
in :func:`observe_window`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.experimental import structref

from hmapsearch.common import jitcache
from hmapsearch.planners.kernels import NTURN
from hmapsearch.sim import steps as st
from hmapsearch.vehicle import TURNS, footprint_bounds, next_cell

# the episode's status after a reset or a step
RUNNING = 0
DETECTED = 1  # the trial ended with the detection (terminated)
HORIZON = 2  # the trial ended at the scenario's horizon (truncated)
NO_MASS = 3  # the density lost its mass (an error, as in run_trial)

#: Window channels: the belief (density or search map), ``H / max H`` (-1 off the map), the
#: other vehicles (1 where one stands).
N_CHANNELS = 3


@structref.register
class EnvCoreType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(t)) for name, t in fields)


class EnvCore(structref.StructRefProxy):
    """A trial as the environment steps it: ``P, S, trng, rng`` of
    :attr:`hmapsearch.sim.Trial.compiled_parts`, the agents' vehicle ids, ``H / max H`` (for
    the windows of :func:`observe_window`), the detection bonus and a scratch count of
    footprints per cell."""


structref.define_proxy(EnvCore, EnvCoreType,
                       ["P", "S", "trng", "rng", "agents", "hnorm", "bonus", "count"])


@njit(cache=True, nogil=True)
def new_core(P, S, trng, rng, agents, hnorm, bonus):  # pragma: no cover
    """An :class:`EnvCore` over a trial's parts (shared, not copied)."""
    ny, nx = S.mp.shape
    return EnvCore(P, S, trng, rng, agents, hnorm, bonus, np.zeros((ny, nx), dtype=np.int64))


@njit(cache=True, nogil=True)
def nearest_turn(row, col, head, want, ny, nx):  # pragma: no cover - compiled
    """The admissible turn closest to ``want`` (ties in the order of ``TURNS``: the smaller
    turn, then right before left); ``want`` itself when it is admissible."""
    best = 0
    bd = 99
    for t in range(NTURN):
        turn = TURNS[t]
        if next_cell(row, col, head, turn, ny, nx)[3] and abs(turn - want) < bd:
            bd = abs(turn - want)
            best = turn
    return best


@njit(cache=True, nogil=True)
def share_rewards(p, pos, ag, r, pd, cnt, out):  # pragma: no cover - compiled
    r"""``out[a] = pd · Σ p`` over the footprint (half-side ``r``) of agent ``a``'s vehicle
    ``ag[a]`` at ``pos``, a cell that several agents cover shared equally between them.
    ``cnt`` is zero scratch of the map's shape (left zero)."""
    ny, nx = p.shape
    for a in range(ag.shape[0]):
        r0, r1, c0, c1 = footprint_bounds(pos[ag[a], 0], pos[ag[a], 1], r, ny, nx)
        for i in range(r0, r1):
            for j in range(c0, c1):
                cnt[i, j] += 1
    for a in range(ag.shape[0]):
        r0, r1, c0, c1 = footprint_bounds(pos[ag[a], 0], pos[ag[a], 1], r, ny, nx)
        s = 0.0
        for i in range(r0, r1):
            for j in range(c0, c1):
                s += p[i, j] / cnt[i, j]
        out[a] = pd * s
    for a in range(ag.shape[0]):
        r0, r1, c0, c1 = footprint_bounds(pos[ag[a], 0], pos[ag[a], 1], r, ny, nx)
        for i in range(r0, r1):
            for j in range(c0, c1):
                cnt[i, j] = 0


@njit(cache=True, nogil=True)
def look_rewards(P, S, ag, cnt, out):  # pragma: no cover - compiled
    r"""``out[a] = Pd · Σ p(k)`` over agent ``a``'s footprint, a cell that several agents cover
    shared equally between them (so the agents' sum is ``Pd`` times the mass under their
    footprints' union): the probability that the looks about to be made find the target, under
    the model, given that every earlier look missed (:func:`share_rewards` on the trial's
    density). ``cnt`` is zero scratch of the map's shape (left zero)."""
    share_rewards(S.ds.buf[S.ds.cur[0]], S.pos, ag, P.sensing.r, P.sensing.pd, cnt, out)


@njit(cache=True, nogil=True)
def observe(S, ag, where, head, mask):  # pragma: no cover - compiled
    """Each agent's own observation (``ag[a]`` the vehicle of agent ``a``): ``where[a]`` its
    ``(row, col) / (ny - 1, nx - 1)``, ``head[a]`` its heading, ``mask[a, t]`` whether action
    ``t`` (turn ``t - 3``) stays on the map."""
    ny, nx = S.mp.shape
    pos = S.pos
    for a in range(ag.shape[0]):
        v = ag[a]
        rv, cv = pos[v, 0], pos[v, 1]
        where[a, 0] = rv / max(ny - 1, 1)
        where[a, 1] = cv / max(nx - 1, 1)
        head[a] = S.head[v]
        for t in range(NTURN):
            mask[a, t] = 1 if next_cell(rv, cv, S.head[v], t - 3, ny, nx)[3] else 0


@njit(cache=True, nogil=True)
def window_at(belief, hn, rv, cv, cells, skip, half, win):  # pragma: no cover - compiled
    """One ``(3, w, w)`` window centred on cell ``(rv, cv)`` (``win[:, half + di, half + dj]``
    is cell ``(rv + di, cv + dj)``): ``belief``, ``hn`` (-1 off the map), and 1 at each of
    ``cells`` (the other vehicles) but row ``skip`` (the agent's own; -1: none)."""
    ny, nx = hn.shape
    w = 2 * half + 1
    for di in range(w):
        i = rv - half + di
        for dj in range(w):
            j = cv - half + dj
            if 0 <= i < ny and 0 <= j < nx:
                win[0, di, dj] = belief[i, j]
                win[1, di, dj] = hn[i, j]
            else:
                win[0, di, dj] = 0.0
                win[1, di, dj] = -1.0
            win[2, di, dj] = 0.0
    for u in range(cells.shape[0]):
        di = cells[u, 0] - rv + half
        dj = cells[u, 1] - cv + half
        if u != skip and 0 <= di < w and 0 <= dj < w:
            win[2, di, dj] = 1.0


@njit(cache=True, nogil=True)
def observe_window(core, search, half, win):  # pragma: no cover - compiled
    """Each agent's ``(3, w, w)`` window centred on its cell (:func:`window_at`): the belief
    (``search``: the search map, else the density), ``H / max H`` (-1 off the map), the other
    vehicles (1 where one stands)."""
    S, ag = core.S, core.agents
    belief = S.msm if search else S.ds.buf[S.ds.cur[0]]
    for a in range(ag.shape[0]):
        v = ag[a]
        window_at(belief, core.hnorm, S.pos[v, 0], S.pos[v, 1], S.pos, v, half, win[a])


@njit(cache=True, nogil=True)
def status(P, S):  # pragma: no cover - compiled
    """:data:`RUNNING`, :data:`DETECTED`, :data:`HORIZON` or :data:`NO_MASS`."""
    c = S.counters
    if c[st.DONE] == 0:
        return RUNNING
    if c[st.STATUS] == st.NO_MASS:
        return NO_MASS
    if c[st.FOUND] and P.clock.stop:
        return DETECTED
    return HORIZON


@njit(cache=True, nogil=True)
def env_begin(core, where, head, mask):  # pragma: no cover - compiled
    """Step 0 up to the converging vehicles' turns (the episode's first observation)."""
    P, S = core.P, core.S
    if st.sense_advance(P, S, core.rng):
        st.plan_drive(P, S)
    observe(S, core.agents, where, head, mask)
    return status(P, S)


@njit(cache=True, nogil=True)
def take_turns(core, actions, turns):  # pragma: no cover - compiled
    """Actions ``0..6`` become the agents' turns ``-3..3`` (an inadmissible one replaced by
    :func:`nearest_turn`; ``turns`` gets the turns taken) and step ``k`` ends
    (:func:`hmapsearch.sim.steps.move_target`; False when the trial ended)."""
    P, S = core.P, core.S
    ny, nx = S.mp.shape
    ag = core.agents
    for a in range(ag.shape[0]):
        v = ag[a]
        t = nearest_turn(S.pos[v, 0], S.pos[v, 1], S.head[v], actions[a] - 3, ny, nx)
        turns[a] = t
        S.turns[v] = t
    return st.move_target(P, S, core.trng)


@njit(cache=True, nogil=True)
def env_step(core, actions, turns, rewards, where, head, mask):  # pragma: no cover
    """One agent step: actions ``0..6`` become turns ``-3..3`` (an inadmissible one replaced by
    :func:`nearest_turn`; ``turns`` gets the turns taken), step ``k`` ends, step ``k + 1``
    runs up to the converging vehicles' next turns. ``rewards`` gets :func:`look_rewards`
    plus the bonus at the first detection. Returns :func:`status`."""
    P, S = core.P, core.S
    ag = core.agents
    if not take_turns(core, actions, turns):
        return status(P, S)
    look_rewards(P, S, ag, core.count, rewards)
    before = S.counters[st.FOUND]
    if st.sense_advance(P, S, core.rng):
        st.plan_drive(P, S)
    if S.counters[st.FOUND] and not before:
        for a in range(ag.shape[0]):
            rewards[a] += core.bonus
    observe(S, ag, where, head, mask)
    return status(P, S)


jitcache.package_only(globals())  # a model or planner of the user's is compiled, not cached
