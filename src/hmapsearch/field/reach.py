r"""The whole target: its own motion model, walked off the map as well as on it.

**The forecast [choice].** The plan's success is computed from walkers of the mission's own
motion model (SPEC §7, :mod:`hmapsearch.target`): a start drawn from the sighting's Gaussian
(``sigma_m``, on ``H > 0``), a speed uniform in ``target.speed_kmh``, ``road`` or
``random-heading`` as the mission says, walked over the time since the sighting and the
sortie. A walker whose next position lies beyond the map's edge has left the map: it is
counted in the **rest of world** from then on (the data end there; it is not found by a look
on the map). A look lowers the on-map mass only: walker ``i`` keeps a weight
:math:`w_i = (1 - P_d)^{n_i}`, ``n_i`` the looks that covered it, and

.. math:: P(\text{found by } k) = 1 - \frac{1}{N}\sum_i w_i(k), \qquad
          \text{rest of world}(k) = \frac{\sum_{i\ \text{gone}} w_i(k)}{\sum_i w_i(k)},

so the rest-of-world share rises as the looks clear the map. This is the binned particle
density with Bayes on negative looks, evaluated walker by walker (a look is a set of cells,
so binning changes nothing).

**The densities.** The walkers on the map at a sortie step, each weighted by the looks that
missed it before that step, binned: the density the plan writes (``density.tif``) and draws
with its 50 % and 90 % regions, the whole target's given no find (not the planner's
diffusion, which is wider than the target it describes).

**The check.** :func:`hmapsearch.field.check.check` draws ``N`` further walkers from a
stated seed, flies the planned tracks open-loop over them, and detects a covered walker with
probability ``P_d`` per look: the simulated success, with its binomial standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hmapsearch.common.guards import check_memory, check_work
from hmapsearch.errors import HmapsearchError
from hmapsearch.target import (
    COS,
    N_STATE,
    RANDOM_HEADING,
    SIN,
    X,
    Y,
    direction_table,
    directions,
    motion_code,
    set_heading,
    target_step,
    turn_to,
    uniform_heading,
)

#: Walkers of the forecast, chosen on tuning seeds 7-12 (not the checks' seeds): against
#: 200 000 walkers, the worst quarter of five forecasts was off by 2.2 / 1.3 / 0.8 / 0.4 points
#: with 2 000 / 5 000 / 10 000 / 20 000 walkers on the demo-field mission, and within 0.6 points
#: from 5 000 walkers up on that mission flown for 120 minutes (0.7 to 5 s a forecast at 20 000).
FORECAST_WALKERS = 20_000
#: Walkers walked at a time (memory ``steps x CHUNK`` booleans; signals seen between chunks).
CHUNK = 4096
#: The forecast's seed (fixed: the same plan gives the same figures).
FORECAST_SEED = 20_041_219
#: Draws from the sighting's Gaussian per walker before it is drawn by cell instead
#: (:func:`_cell_draws`: a sighting far wider than the hospitable cells near it, or the map).
START_TRIES = 100


@njit(cache=True, nogil=True)
def _start_heading(state, h, dirs, speed, motion, rng):  # pragma: no cover - compiled
    if motion == RANDOM_HEADING:
        uniform_heading(state, h, speed, rng)
    elif not turn_to(state, h, dirs, speed, math.nan, rng):
        set_heading(state, math.nan)


@njit(cache=True, nogil=True)
def _covered(paths, k, x, y, r, ny, nx):  # pragma: no cover - compiled
    row, col = int(y), int(x)
    half = r // 2
    for v in range(paths.shape[1]):
        pr, pc = paths[k, v, 0], paths[k, v, 1]
        if (max(pr - half, 0) <= row < min(pr + half + 1, ny)
                and max(pc - half, 0) <= col < min(pc + half + 1, nx)):
            return True
    return False


@njit(cache=True, nogil=True)
def walk(h, dirs, x0, y0, speeds, pre, frac, paths, r, motion, rng, seen, gone, at, cell):
    # pragma: no cover - compiled
    """Walk each walker ``pre`` whole steps and a ``frac`` step before the launch, then one
    step per sortie step; ``seen[k, i]`` whether a footprint of ``paths`` covers it at sortie
    step ``k``, ``gone[i]`` the sortie step from which it is off the map (``-1``: never;
    ``0``: off at launch), ``cell[j, i]`` its cell ``row · nx + col`` at step ``at[j]``
    (ascending; ``-1``: off the map then)."""
    ny, nx = h.shape
    steps = paths.shape[0]
    state = np.empty(N_STATE)
    for i in range(x0.size):
        state[X] = x0[i]
        state[Y] = y0[i]
        _start_heading(state, h, dirs, speeds[i], motion, rng)
        gone[i] = -1
        cell[:, i] = -1
        j = 0
        for k in range(-pre - 1, steps):
            if k >= 0:
                if gone[i] < 0:
                    seen[k, i] = _covered(paths, k, state[X], state[Y], r, ny, nx)
                while j < at.size and at[j] <= k:
                    if at[j] == k and gone[i] < 0:
                        cell[j, i] = int(state[Y]) * nx + int(state[X])
                    j += 1
                if k == steps - 1:
                    break
            if gone[i] >= 0:
                continue
            sp = speeds[i] * (frac if k == -pre - 1 else 1.0)
            if sp <= 0.0:
                continue
            if state[COS] == state[COS]:  # a heading: leaving the map is leaving
                xn, yn = state[X] + sp * state[COS], state[Y] + sp * state[SIN]
                if not (xn >= 0.0 and yn >= 0.0 and xn < nx and yn < ny):
                    gone[i] = max(k + 1, 0)
                    continue
            target_step(state, h, dirs, 0.0, 0.0, 0.0, False, sp, rng, motion)


@dataclass(frozen=True, kw_only=True)
class Walk:
    """Walkers flown over: ``seen`` ``(steps, n)`` covered by a look, ``gone`` ``(n,)`` the
    step from which each is off the map (``-1`` never), ``cell`` ``(len(at), n)`` each one's
    cell (``row · nx + col``) at the steps ``at`` it was walked with (``-1``: off the map)."""

    seen: np.ndarray
    gone: np.ndarray
    cell: np.ndarray | None = None

    def off(self, k: int) -> np.ndarray:
        """Which walkers are off the map at sortie step ``k``."""
        return (self.gone >= 0) & (self.gone <= k)


def _starts(mission, fm, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` start points from the sighting's Gaussian on ``H > 0`` (cell units)."""
    col, row = fm.tm.lonlat_to_cell(*mission.sighting.lonlat)
    sigma0 = max(mission.sighting.sigma_m / fm.cell, 0.5)
    h = fm.tm.hmap.values
    ny, nx = h.shape
    x = np.full(n, float(col))
    y = np.full(n, float(row))
    todo = np.arange(n)
    for _ in range(START_TRIES):
        if todo.size == 0:
            break
        cx = col + sigma0 * rng.standard_normal(todo.size)
        cy = row + sigma0 * rng.standard_normal(todo.size)
        inside = (cx >= 0) & (cy >= 0) & (cx < nx) & (cy < ny)
        ok = np.zeros(todo.size, dtype=bool)
        ok[inside] = h[cy[inside].astype(int), cx[inside].astype(int)] > 0
        x[todo[ok]], y[todo[ok]] = cx[ok], cy[ok]
        todo = todo[~ok]
    if todo.size:
        x[todo], y[todo] = _cell_draws(h, col, row, sigma0, todo.size, rng)
    return x, y


def _cell_draws(h: np.ndarray, col: float, row: float, sigma0: float, n: int,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points from the sighting's Gaussian on the map's cells with ``H > 0``: a cell by
    the Gaussian at its centre, then a point uniform in it (what the draws of :func:`_starts`
    come to when few land on such a cell; they used to start on the sighting's cell, which may
    be off the roads)."""
    rr, cc = np.nonzero(h > 0)
    with np.errstate(over="ignore"):  # a sigma0 whose square is inf: every cell alike
        logw = -((cc + 0.5 - col) ** 2 + (rr + 0.5 - row) ** 2) / (2.0 * sigma0 * sigma0)
    w = np.exp(logw - logw.max())
    k = rng.choice(rr.size, size=n, p=w / w.sum())
    return cc[k] + rng.random(n), rr[k] + rng.random(n)


def ring_starts(mission, fm) -> tuple[np.ndarray, float] | None:
    """The rings' ``(density on the map, rest of world)`` the walkers start from
    (:func:`hmapsearch.field.rings.ring_density`), ``None`` for a mission without rings:
    made once for all of a forecast's or a check's chunks."""
    if mission.target.distance_rings_km is None:
        return None
    from hmapsearch.field.rings import ring_density

    return ring_density(mission, fm)


def _ring_starts(rings: tuple[np.ndarray, float], n: int, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` positions at launch (cell units) from the rings' ``(density, rest of world)``:
    off the map with the rest-of-world share (``away``), else in a cell drawn by the
    density, uniform inside it."""
    p, rest = rings
    away = rng.random(n) < rest
    cdf = np.cumsum(p.ravel())
    k = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), cdf.size - 1)
    nx = p.shape[1]
    x = k % nx + np.minimum(rng.random(n), 1.0 - 1e-9)
    y = k // nx + np.minimum(rng.random(n), 1.0 - 1e-9)
    return x, y, away


def walk_targets(mission, fm, t, paths: np.ndarray, n: int, rng: np.random.Generator,
                 total: int | None = None, at=(0,), rings=None) -> Walk:
    """``n`` walkers of the mission's motion model flown over by ``paths`` (see the module
    docstring), each one's cell recorded at the steps ``at`` (the sortie's launch first;
    ascending). With distance
    rings (``target.distance_rings_km``) the walkers start at the first step of ``paths``
    from the rings' density, the rings' rest of world off the map
    (:func:`_ring_starts`; ``rings`` :func:`ring_starts`'s, made here when not given), and
    move by the mission's motion model from there.

    Raises:
        HmapsearchError: more than :func:`hmapsearch.common.guards.work_limit` walker steps.
    """
    steps = paths.shape[0]
    if rings is None:
        rings = ring_starts(mission, fm)
    e = 0.0 if rings is not None else max(t.elapsed_steps, 0.0)
    pre = math.floor(e)
    many = n if total is None else total
    check_work(many * (pre + 1 + steps), f"{many} walkers over {pre + steps} steps",
               "give a later sighting or a shorter uavs.endurance_min")
    lo, hi = t.v_cells
    if rings is not None:
        x0, y0, away = _ring_starts(rings, n, rng)
    else:
        (x0, y0), away = _starts(mission, fm, n, rng), np.zeros(n, dtype=bool)
    speeds = rng.uniform(lo, hi, n) if hi > lo else np.full(n, float(lo))
    on = np.flatnonzero(~away)
    seen = np.zeros((steps, on.size), dtype=np.bool_)
    gone = np.empty(on.size, dtype=np.int64)
    at = np.asarray(at, dtype=np.int64)
    cell = np.empty((at.size, on.size), dtype=np.int64)
    dirs = direction_table(directions(None))
    walk(np.ascontiguousarray(fm.tm.hmap.values, dtype=np.float64), dirs, x0[on], y0[on],
         speeds[on], pre, e - pre, np.ascontiguousarray(paths, dtype=np.int64), 1,
         motion_code(mission.target.motion), rng, seen, gone, at, cell)
    if on.size == n:
        return Walk(seen=seen, gone=gone, cell=cell)
    all_seen = np.zeros((steps, n), dtype=np.bool_)
    all_seen[:, on] = seen
    all_gone, all_cell = np.zeros(n, dtype=np.int64), np.full((at.size, n), -1, dtype=np.int64)
    all_gone[on], all_cell[:, on] = gone, cell
    return Walk(seen=all_seen, gone=all_gone, cell=all_cell)


@dataclass(frozen=True, kw_only=True)
class LaunchWalkers:
    """The forecast's walkers at the sortie's launch, for the segments' numbers
    (:mod:`hmapsearch.field.segments`): each one's cell then (``row · nx + col``, ``-1`` off
    the map), its weight given the looks before the sortie (a re-plan's flown tracks; 1
    otherwise) and its weight after the sortie's looks (Bayes with negative looks, as
    :func:`survival`)."""

    cell: np.ndarray
    before: np.ndarray
    after: np.ndarray

    def density(self, shape: tuple[int, int]) -> np.ndarray:
        """The walkers on the map at launch, by their weights before the sortie, binned onto
        a grid of ``shape`` (sums to 1; all 0 when none is on the map)."""
        return _binned(self.cell, self.before, shape)


@dataclass(frozen=True, kw_only=True)
class Forecast:
    """The plan's success for the whole target.

    Attributes:
        q: Probability of a detection at each step given none before.
        success: ``P(found by k)`` for the whole target.
        rest: Rest-of-world share of the density at each step, given no detection so far.
        walkers: Walkers it was computed from.
        flown: A re-plan's: the probability that the tracks flown before found the target.
        launch: The walkers at the sortie's launch (:class:`LaunchWalkers`).
        densities: The walkers on the map at the sortie's steps asked for, given no find
            before each (their weights binned; each sums to 1, or is all 0 when none is on
            the map).
    """

    q: np.ndarray
    success: np.ndarray
    rest: np.ndarray
    walkers: int
    flown: float | None = None
    launch: LaunchWalkers | None = None
    densities: dict[int, np.ndarray] | None = None


def weights_before(seen: np.ndarray, pd: float, steps: list[int]) -> list[np.ndarray]:
    """Each walker's weight ``(1 - pd)^looks``, its looks those of the steps before each of
    ``steps`` (ascending; the looks counted once, step to step)."""
    looks = np.zeros(seen.shape[1], dtype=np.int64)
    out, done = [], 0
    for k in steps:
        looks += seen[done:k].sum(axis=0)
        done = k
        out.append((1.0 - pd) ** looks)
    return out


def forecast(mission, fm, t, paths: np.ndarray, n: int = FORECAST_WALKERS,
             seed: int = FORECAST_SEED, lead: int = 0, snaps=()) -> Forecast:
    """The success curve and rest-of-world share of ``paths`` from ``n`` walkers, walked
    :data:`CHUNK` at a time (the sums add up; memory stays ``steps x CHUNK``).

    ``lead``: the first ``lead`` steps of ``paths`` are looks flown before this sortie (a
    re-plan's tracks, :func:`history_paths`); the figures are those of the steps after them,
    given that those looks found nothing. ``snaps``: the sortie's steps whose density of the
    walkers (given no find before) is kept.

    Raises:
        HmapsearchError: flown looks that leave no walker unfound.
    """
    rng = np.random.default_rng(seed)
    steps = paths.shape[0]
    kept, off = np.zeros(steps), np.zeros(steps)
    cells, befores, afters = [], [], []
    snaps = sorted(set(snaps))
    at = [lead, *(lead + k for k in snaps)]
    bins = np.zeros((len(snaps), fm.shape[0] * fm.shape[1]))
    rings = ring_starts(mission, fm)
    for a in range(0, n, CHUNK):
        w = walk_targets(mission, fm, t, paths, min(CHUNK, n - a), rng, total=n, at=at,
                         rings=rings)
        k_, o_ = survival(w, mission.uavs.pd)
        kept += k_
        off += o_
        before, *at_snaps, after = weights_before(w.seen, mission.uavs.pd, [*at, steps])
        cells.append(w.cell[0])
        befores.append(before)
        afters.append(after)
        for j, weight in enumerate(at_snaps):
            on = w.cell[j + 1] >= 0
            bins[j] += np.bincount(w.cell[j + 1][on], weights=weight[on], minlength=bins.shape[1])
    launch = LaunchWalkers(cell=np.concatenate(cells), before=np.concatenate(befores),
                           after=np.concatenate(afters))
    dens = {k: _normalised(bins[j].reshape(fm.shape)) for j, k in enumerate(snaps)}
    if not lead:
        fc = forecast_of(kept, off, n)
        return Forecast(q=fc.q, success=fc.success, rest=fc.rest, walkers=n, launch=launch,
                        densities=dens)
    before = float(kept[lead - 1])
    if before <= 0.0:
        raise HmapsearchError(f"the flown tracks would have found every one of {n} walkers of "
                              "the mission's motion model: no target is left to plan for")
    fc = forecast_of(kept[lead:], off[lead:], before)
    return Forecast(q=fc.q, success=fc.success, rest=fc.rest, walkers=n,
                    flown=1.0 - before / n, launch=launch, densities=dens)


def _binned(cell: np.ndarray, weight: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The weights of the walkers on the map (``cell >= 0``) binned onto ``shape``, summing
    to 1 (all 0 when none is on the map)."""
    on = cell >= 0
    return _normalised(np.bincount(cell[on], weights=weight[on],
                                   minlength=shape[0] * shape[1]).reshape(shape))


def _normalised(p: np.ndarray) -> np.ndarray:
    total = p.sum()
    return p / total if total > 0 else p


def looks_per_step(tracks, fm, t, nsteps: int,
                   sides: list[int] | None = None) -> list[np.ndarray]:
    """The cells ``(n, 2)`` looked at in each step ``k < nsteps`` of the flown sortie: each
    track's position at the step's time, where the track was flying and on the map, when it
    has reached a cell other than at the step before (as the plan's UAVs look: on reaching a
    cell); with ``sides``, the ``side x side`` cells of each track's footprint around it.
    Refused before anything is gathered when the looks would not fit in memory (measured
    about 1 kB a step and 0.1 kB a cell looked at)."""
    cells = sum(s * s for s in (sides or [1] * len(tracks)))
    check_memory(nsteps * (1000 + 100 * cells), f"--flown: the looks of {len(tracks)} flown "
                 f"track(s) over {nsteps} steps", "give flown tracks that span a shorter time")
    t0 = t.start.timestamp()  # step 0 of the search leg
    x0, y0 = fm.tm.extent[0], fm.tm.extent[1]
    ny, nx = fm.shape
    out = [[] for _ in range(nsteps)]
    for n, (times, xy, *_) in enumerate(tracks):
        side = 1 if sides is None else sides[n]
        ks = np.arange(nsteps)
        tk = t0 + ks * t.step_s
        on = (tk >= times[0] - 1e-6) & (tk <= times[-1] + 1e-6)
        if len(times) == 1:
            x, y = np.full(ks.size, xy[0, 0]), np.full(ks.size, xy[0, 1])
        else:
            x, y = np.interp(tk, times, xy[:, 0]), np.interp(tk, times, xy[:, 1])
        col = np.floor((x - x0) / fm.cell).astype(np.int64)
        row = np.floor((y - y0) / fm.cell).astype(np.int64)
        on &= (col >= 0) & (col < nx) & (row >= 0) & (row < ny)
        moved = np.r_[True, (row[1:] != row[:-1]) | (col[1:] != col[:-1]) | ~on[:-1]]
        h = side // 2
        for k in np.flatnonzero(on & moved):
            for i in range(max(row[k] - h, 0), min(row[k] + h + 1, ny)):
                for j in range(max(col[k] - h, 0), min(col[k] + h + 1, nx)):
                    out[k].append((i, j))
    return [np.unique(np.array(c, dtype=np.int64).reshape(-1, 2), axis=0) for c in out]


def reach_note(mission, fm, t, whole: bool) -> str | None:
    """The one line saying the map does not cover the target's reach, or ``None``."""
    col, row = fm.tm.lonlat_to_cell(*mission.sighting.lonlat)
    ny, nx = fm.shape
    edge = min(col, row, nx - col, ny - row) * fm.cell
    reach = mission.target.speed_kmh[1] / 3.6 * (
        (t.start - t.sighting).total_seconds() + t.steps * t.step_s)
    if reach <= edge:
        return None
    return (f"note: the map does not cover the target's reach: at {mission.target.speed_kmh[1]:g}"
            f" km/h it could be {reach / 1000:.2f} km from the sighting by the end of the sortie,"
            f" the nearest edge is {edge / 1000:.2f} km away; "
            + ("the mass beyond is counted as rest of world" if whole else
               "this re-plan's figures assume it is still on the map"))


def whole_target(mission, fm, t, paths: np.ndarray, history=None, snaps=()):
    """The whole target's ``(forecast, (walk paths, their timing, lead), notes)`` for
    the sortie ``paths`` of timing ``t``; a re-plan's ``history`` (its flown tracks) first;
    the walkers' densities at the sortie's steps ``snaps``."""
    tw, allp, lead = (t, paths, 0) if history is None else history_paths(
        history, fm, t, paths, track_sides(mission, fm, history))
    fc = forecast(mission, fm, tw, allp, lead=lead, snaps=snaps)
    if history is None:
        return fc, (None, None, 0), ()
    note = (f"whole target: the flown tracks would have found it with probability "
            f"{100 * fc.flown:.1f} % (walkers of the mission's motion model from the sighting)")
    return fc, (allp, tw, lead), (note,)


def track_sides(mission, fm, tracks) -> list[int]:
    """Each flown track's footprint side in cells, by its ``uav`` number (1: none given)."""
    fleet = mission.uavs.fleet()
    out = []
    for tr in tracks:
        u = tr[2] if len(tr) > 2 else None
        out.append(fleet[u - 1].cells(fm.cell) if u is not None and 1 <= u <= len(fleet) else 1)
    return out


def history_paths(tracks, fm, t, paths: np.ndarray, sides: list[int] | None = None):
    """The flown ``tracks`` (``(times, xy)`` of :func:`hmapsearch.field.replan.read_flown`)
    as looks before the sortie ``paths`` of timing ``t``, on the sortie's own step grid:
    ``(timing, all_paths, lead)``, the timing's launch moved back ``lead`` steps to the first
    flown step (not before the sighting), each flown step's cells padded with cells off the
    map (which cover nothing); ``sides``: each track's footprint in cells."""
    import dataclasses
    from datetime import timedelta

    first = min(float(times[0]) for times, *_ in tracks)
    lead = math.ceil((t.start.timestamp() - first) / t.step_s - 1e-9)
    lead = max(min(lead, math.floor(t.elapsed_steps + 1e-9)), 0)
    tw = dataclasses.replace(t, launch=t.launch - timedelta(seconds=lead * t.step_s))
    looks = looks_per_step(tracks, fm, tw, lead, sides)
    width = max([paths.shape[1], *(len(c) for c in looks)])
    out = np.full((lead + paths.shape[0], width, 2), -(10**6), dtype=np.int64)
    out[lead:, :paths.shape[1]] = paths
    for k, c in enumerate(looks):
        out[k, :len(c)] = c
    return tw, out, lead


def survival(w: Walk, pd: float) -> tuple[np.ndarray, np.ndarray]:
    """Per step, the summed weight of the walkers ``w`` not found (Bayes with negative looks
    of detection probability ``pd``), and that of those among them off the map."""
    steps, n = w.seen.shape
    weight = np.ones(n)
    kept, off = np.empty(steps), np.empty(steps)
    for k in range(steps):
        weight[w.seen[k]] *= 1.0 - pd
        kept[k] = weight.sum()
        off[k] = weight[w.off(k)].sum()
    return kept, off


def forecast_of(kept: np.ndarray, off: np.ndarray, n: float) -> Forecast:
    """The :class:`Forecast` of ``n`` walkers (or their weight) from their :func:`survival`
    sums."""
    before = np.r_[float(n), kept[:-1]]
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.where(before > 0, 1.0 - kept / before, 0.0)
        rest = np.where(kept > 0, off / kept, 0.0)
    return Forecast(q=q, success=1.0 - kept / n, rest=rest, walkers=n)
