"""The densities a scenario's trials carry at a few steps, scored against their true targets.

Trial ``i`` runs with the seed ``trial_seed(root, i)`` (:func:`hmapsearch.sim.trial_seed`),
as in ``hmapsearch mc``, so it meets the same target: the target moves on its own stream
(:func:`hmapsearch.sim.generators`), whatever the vehicles do. At each step ``k`` asked for,
two densities of the trial are scored against the target's cell at step ``k``:

- **without looks**: the density model advanced alone from the last sighting, ``k`` steps
  (:meth:`hmapsearch.density.model.DensityModel.predict` from ``p(0)``; a particle cloud is
  drawn with the trial's sensor stream, as the trial draws its own first cloud), for every
  trial;
- **with looks**: the density ``p(k)`` the trial itself carries (:class:`hmapsearch.sim.Trial`),
  conditioned on the looks of steps ``0 .. k - 1`` having missed, for the trials still running
  at step ``k`` (not found, not ended): the event that density is conditioned on.

Each is scored beside the uniform density on ``H > 0`` for the same trials
(:mod:`hmapsearch.forecast.scoring`). The ``U`` of trial ``i``'s PIT at step ``k`` comes from
its own stream, ``SeedSequence(root, spawn_key=(i, 2, k))`` (the trial's own streams are the
keys ``(i, 0)`` and ``(i, 1)``), so a trial's scores do not depend on how many trials or which
other steps are scored; the model and its uniform reference share it (paired).
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from hmapsearch import target as tgt
from hmapsearch.common import guards
from hmapsearch.errors import HmapsearchError
from hmapsearch.forecast.scoring import (
    LEVELS,
    FixedForecast,
    Scores,
    Terms,
    summarise,
    terms,
    uniform,
)
from hmapsearch.sim import Trial, TrialSetup, generators, trial_seed

#: The spawn-key slot of the PIT's tie-break stream (the trial's own streams are 0 and 1).
TIES_KEY = 2


@dataclass(frozen=True, kw_only=True, slots=True)
class StepScores:
    """The scores at one step: the model and the uniform reference, without and with looks."""

    step: int
    alone: Scores
    alone_uniform: Scores
    looks: Scores
    looks_uniform: Scores


@dataclass(frozen=True, kw_only=True, slots=True)
class Forecast:
    """What :func:`forecast` measured.

    Attributes:
        model: The density model's name (``particles``, ``barrier``, ...).
        seed: The root seed of the trials.
        trials: The number of trials.
        n_hospitable: ``n_H``, the cells with ``H > 0``.
        rows: One :class:`StepScores` per step, in order.
        seconds: Wall seconds taken.
        components: A mixture's component labels (the priors' order); empty for another
            model.
        weights: For a mixture, per step the component weights with looks, averaged over the
            trials still running at that step (``None`` where none is); empty otherwise.
    """

    model: str
    seed: int
    trials: int
    n_hospitable: int
    rows: tuple[StepScores, ...]
    seconds: float
    components: tuple[str, ...] = ()
    weights: tuple[tuple[float, ...] | None, ...] = ()

    @property
    def steps(self) -> tuple[int, ...]:
        return tuple(r.step for r in self.rows)


@njit(cache=True, nogil=True)
def _target_cells(h, dirs, junction, half, jrad, roads, speed, motion, trng, steps,
                  out):  # pragma: no cover - compiled
    """The true target's cell ``(row, col)`` at each of ``steps`` (sorted), moved from its
    start on its own stream ``trng`` as a trial moves it (``new_state``, ``move_target``)."""
    ts = np.zeros(tgt.N_STATE)
    jx, jy = junction[0], junction[1]
    tgt.target_start(ts, h, dirs, jx, jy, half, roads, speed, trng, motion)
    k = 0
    for j in range(steps.shape[0]):
        while k < steps[j]:
            tgt.target_step(ts, h, dirs, jx, jy, jrad, roads, speed, trng, motion)
            k += 1
        out[j, 0] = int(ts[tgt.Y])
        out[j, 1] = int(ts[tgt.X])


def target_cells(setup: TrialSetup, seed, steps: Sequence[int]) -> np.ndarray:
    """``(len(steps), 2)``: the cell ``(row, col)`` of trial ``seed``'s true target at each
    of ``steps`` (sorted), the target ``run_trial(setup, seed)`` meets."""
    if not setup.target_present:
        raise HmapsearchError("the scenario simulates no target to score a forecast against")
    out = np.zeros((len(steps), 2), dtype=np.int64)
    _target_cells(np.ascontiguousarray(setup.hmap, dtype=np.float64), setup.dirs,
                  np.array(setup.junction, dtype=np.float64), float(setup.start_half),
                  float(setup.jrad), bool(setup.roads), float(setup.speed), int(setup.motion),
                  generators(seed)[0], np.asarray(steps, np.int64), out)
    return out


def last_step(setup: TrialSetup) -> int:
    """The last step at which a trial that has not found the target still runs."""
    return setup.cap - 1


def check_steps(setup: TrialSetup, steps: Sequence[int]) -> tuple[int, ...]:
    """``steps`` sorted, each once, each in ``1 .. last_step(setup)``.

    Raises:
        HmapsearchError: naming ``--steps`` and the value.
    """
    out = tuple(sorted({int(s) for s in steps}))
    last = last_step(setup)
    if not out:
        raise HmapsearchError("--steps: give at least one step")
    bad = [s for s in out if not 1 <= s <= last]
    if bad:
        raise HmapsearchError(f"--steps: step {bad[0]} is outside the trials' steps 1 .. {last} "
                              f"(run.max_steps = {setup.max_steps} on the {setup.clock} clock)")
    ny, nx = setup.hmap.shape
    guards.check_memory(8.0 * out[-1] * ny * nx, f"--steps: {out[-1]} steps ahead of "
                        f"{nx} x {ny} cells", "score fewer or earlier steps")
    return out


def _tie_draws(seed: int, i: int, steps: Sequence[int]) -> np.ndarray:
    """``(len(steps), 2)``: trial ``i``'s ``U`` at each step, without and with looks."""
    return np.array([np.random.default_rng(np.random.SeedSequence(
        seed, spawn_key=(i, TIES_KEY, int(k)))).random(2) for k in steps])


def trial_densities(setup: TrialSetup, seed, steps: Sequence[int], *, looks: bool = True,
                    dp=None, planner=None, weights: list | None = None
                    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Trial ``seed``'s densities at ``steps`` (checked, sorted): ``(alone, cells, looks)``,
    ``alone`` the model advanced alone ``(len(steps), ny, nx)``, ``cells`` the true cells,
    and ``looks`` the trial's own density at each step it is still running at (the first
    ``len(looks)`` steps; none, and no trial run, when ``looks`` is False). ``dp``: the
    model's parameters (``setup.density_params()``, built here when not given); ``planner``
    the trial set's (:class:`~hmapsearch.sim.Trial`); ``weights``: a list that gets a
    mixture's component weights (:attr:`hmapsearch.sim.Trial.weights`) beside each density
    of ``looks``."""
    cells = target_cells(setup, seed, steps)
    dp = setup.density_params() if dp is None else dp
    ahead = setup.model.predict(dp, setup.p0, steps[-1], generators(seed)[1])
    alone = ahead[np.asarray(steps) - 1]
    own: list[np.ndarray] = []
    t = Trial(setup, seed, planner=planner) if looks else None
    for k in steps if looks else ():
        if t.run_until(k) or t.result().found:
            break
        own.append(t.density.copy())
        if weights is not None and t.weights is not None:
            weights.append(t.weights)
    return alone, cells, own


#: The kinds of terms a trial gives: its density and the uniform one, alone and with looks.
KINDS = ("alone", "alone_uniform", "looks", "looks_uniform")
#: Chunks per worker process (smaller chunks keep both busy when trials end at different
#: steps; each chunk's tasks return a few kilobytes).
CHUNKS_PER_WORKER = 4
#: This worker process's setup and its context, by the forecast call's key (one at a time).
_SETUPS: dict[str, tuple] = {}
#: Numbers the forecast calls of this process (each call's workers key their setup by it).
_CALLS = itertools.count()


def _context(setup: TrialSetup, looks: bool) -> tuple:
    """What every trial of one forecast reuses: the density's parameters, one planner for all
    the trials, the uniform reference and the mixture's component labels."""
    return (setup.density_params(), setup.planner_factory() if looks else None,
            FixedForecast(uniform(setup.hmap)), tuple(getattr(setup.model, "labels", tuple)()))


def trial_terms(setup: TrialSetup, context: tuple, seed: int, i: int, steps: Sequence[int],
                looks: bool) -> tuple[dict[str, np.ndarray], list[np.ndarray]]:
    """Trial ``i``'s terms (root seed ``seed``): ``{kind: (3, m)}`` of ``u``, ``p_true`` and
    the 90 % region's area at its first ``m`` steps (every step alone; the steps it still runs
    at with looks, no entry when none), and a mixture's component weights at those steps."""
    dp, planner, ref, labels = context
    ws: list[np.ndarray] = []
    alone, cells, own = trial_densities(setup, trial_seed(seed, i), steps, looks=looks, dp=dp,
                                        planner=planner, weights=ws if labels else None)
    index = cells[:, 0] * setup.hmap.shape[1] + cells[:, 1]
    u = _tie_draws(seed, i, steps)
    out: dict[str, np.ndarray] = {}
    for kind, rows, col in (("alone", alone, 0), ("looks", own, 1)):
        m = len(rows)
        if m:
            flat = np.asarray(rows).reshape(m, -1)
            for name, t in ((kind, terms(flat, index[:m], u[:m, col])),
                            (kind + "_uniform", ref.terms(index[:m], u[:m, col]))):
                out[name] = np.array((t.u, t.p_true, t.area))
    return out, ws


def forecast_chunk(key: str, scenario, seed: int, indices: list[int], steps: tuple[int, ...],
                   looks: bool, allow_code: bool = False) -> list[tuple]:
    """In a worker process: trials ``indices`` of the resolved ``scenario``,
    ``[(i, terms, weights), ...]`` (:func:`trial_terms`); the setup is built once per
    process and forecast (``key``: one per :func:`forecast` call)."""
    from hmapsearch.common import jitcache
    from hmapsearch.common.consent import consent
    from hmapsearch.config.assemble import build_setup

    with consent(allow_code), jitcache.guard():
        if key not in _SETUPS:
            _SETUPS.clear()
            setup = build_setup(scenario)
            _SETUPS[key] = (setup, _context(setup, looks))
        setup, context = _SETUPS[key]
        return [(i, *trial_terms(setup, context, seed, i, steps, looks)) for i in indices]


def _in_workers(setup: TrialSetup, seed: int, trials: int, steps: tuple[int, ...], looks: bool,
                workers: int):
    """Trials ``0 .. trials - 1`` on ``workers`` processes, as ``(i, terms, weights)`` in any
    order; on Ctrl-C or SIGTERM the workers are stopped, not waited for."""
    from concurrent.futures import as_completed

    from hmapsearch.common.consent import code_allowed
    from hmapsearch.experiments.backends import LocalBackend

    size = max(1, -(-trials // (CHUNKS_PER_WORKER * workers)))
    key = f"{os.getpid()}-{next(_CALLS)}"
    backend = LocalBackend(workers)
    try:
        futures = [backend.submit(forecast_chunk, key, setup.scenario, seed,
                                  list(range(a, min(a + size, trials))), steps, looks,
                                  code_allowed())
                   for a in range(0, trials, size)]
        for fut in as_completed(futures):
            yield from fut.result()
    except BaseException:
        backend.close(cancel=True)
        raise
    backend.close()


def forecast(setup: TrialSetup, *, seed: int, trials: int, steps: Sequence[int],
             levels: Sequence[float] = LEVELS, looks: bool = True, workers: int = 1
             ) -> Forecast:
    """Score trials ``0 .. trials - 1`` of ``setup`` (root seed ``seed``) at ``steps``;
    with ``looks`` False only the model advanced alone (no trial is run: the rows with looks
    score no trial). ``workers > 1``: the trials in that many processes (each rebuilds the
    setup from ``setup.scenario``); the same scores as in one, to the last bit (each trial's
    terms are its own, and the weights are summed in trial order).

    Raises:
        HmapsearchError: ``trials < 1`` or a bad step (:func:`check_steps`).
    """
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise HmapsearchError(f"--trials: expected an integer >= 1, got {trials!r}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise HmapsearchError(f"--workers: expected an integer >= 1, got {workers!r}")
    steps = check_steps(setup, steps)
    n = len(steps)
    # the scores' arrays and a trial's weights, before any is made (a trial count far past
    # the memory is one line, not an allocation's traceback)
    guards.check_memory(float(trials) * (len(KINDS) * 3 * n * 8 + guards.TRIAL_BYTES),
                        f"--trials {trials}: the scores of {trials} trials at {n} step(s)",
                        "score fewer trials")
    t0 = time.perf_counter()
    n_h = int((setup.hmap > 0).sum())
    labels = tuple(getattr(setup.model, "labels", tuple)())
    got = {kind: np.full((3, trials, n), np.nan) for kind in KINDS}
    per_trial: list[list[np.ndarray]] = [[] for _ in range(trials)]
    if workers > 1:  # at most one per trial, within the memory and the process limit
        ny, nx = setup.hmap.shape
        workers = guards.check_workers(int(workers), int(trials), guards.trial_bytes(
            ny, nx, setup.scenario.vehicles.count) + 8 * ny * nx * (steps[-1] + 2 * n))
    if workers > 1:
        results = _in_workers(setup, int(seed), int(trials), steps, looks, workers)
    else:
        context = _context(setup, looks)
        results = ((i, *trial_terms(setup, context, seed, i, steps, looks))
                   for i in range(trials))
    for i, parts, ws in results:
        for name, arr in parts.items():
            got[name][:, i, :arr.shape[1]] = arr
        per_trial[i] = ws
    wsum = np.zeros((n, len(labels)))  # summed in trial order over the trials running
    for ws in per_trial:
        for j, w in enumerate(ws):
            wsum[j] += w

    def scores(kind: str, j: int) -> Scores:
        u, p, a = got[kind][:, :, j]
        keep = ~np.isnan(u)
        return summarise(Terms(u=u[keep], p_true=p[keep], area=a[keep]), n_h, levels=levels)

    rows = tuple(StepScores(step=k, alone=scores("alone", j),
                            alone_uniform=scores("alone_uniform", j),
                            looks=scores("looks", j), looks_uniform=scores("looks_uniform", j))
                 for j, k in enumerate(steps))
    weights = tuple(tuple(float(v) for v in wsum[j] / r.looks.n) if r.looks.n else None
                    for j, r in enumerate(rows)) if labels else ()
    return Forecast(model=setup.model.name, seed=int(seed), trials=int(trials), n_hospitable=n_h,
                    rows=rows, seconds=time.perf_counter() - t0, components=labels,
                    weights=weights)
