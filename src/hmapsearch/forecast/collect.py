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


def forecast(setup: TrialSetup, *, seed: int, trials: int, steps: Sequence[int],
             levels: Sequence[float] = LEVELS, looks: bool = True) -> Forecast:
    """Score trials ``0 .. trials - 1`` of ``setup`` (root seed ``seed``) at ``steps``;
    with ``looks`` False only the model advanced alone (no trial is run: the rows with looks
    score no trial).

    Raises:
        HmapsearchError: ``trials < 1`` or a bad step (:func:`check_steps`).
    """
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise HmapsearchError(f"--trials: expected an integer >= 1, got {trials!r}")
    steps = check_steps(setup, steps)
    t0 = time.perf_counter()
    nx = setup.hmap.shape[1]
    ref = FixedForecast(uniform(setup.hmap))
    dp = setup.density_params()
    n_h = int((setup.hmap > 0).sum())
    n = len(steps)
    planner = setup.planner_factory() if looks else None  # one for all the trials
    got = {kind: np.full((3, trials, n), np.nan) for kind in
           ("alone", "alone_uniform", "looks", "looks_uniform")}
    labels = tuple(getattr(setup.model, "labels", tuple)())
    wsum = np.zeros((n, len(labels)))  # summed over the trials running: rows[j].looks.n

    def put(kind: str, i: int, rows: np.ndarray, index: np.ndarray, u: np.ndarray) -> None:
        m = rows.shape[0]
        for name, t in ((kind, terms(rows, index[:m], u[:m])),
                        (kind + "_uniform", ref.terms(index[:m], u[:m]))):
            got[name][:, i, :m] = (t.u, t.p_true, t.area)

    for i in range(trials):
        seed_i = trial_seed(seed, i)
        ws: list[np.ndarray] = []
        alone, cells, own = trial_densities(setup, seed_i, steps, looks=looks, dp=dp,
                                            planner=planner, weights=ws if labels else None)
        for j, w in enumerate(ws):
            wsum[j] += w
        index = cells[:, 0] * nx + cells[:, 1]
        u = _tie_draws(seed, i, steps)
        put("alone", i, alone.reshape(n, -1), index, u[:, 0])
        if own:
            put("looks", i, np.array(own).reshape(len(own), -1), index, u[:, 1])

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
