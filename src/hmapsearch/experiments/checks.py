"""Checks shipped with the package, for propagators and planners users write themselves.

In the manner of Gymnasium's ``check_env``: call them in your own tests.
"""

from __future__ import annotations

import numpy as np


class CheckError(AssertionError):
    """A shipped check found a broken contract; the message says which."""


def check_propagator(fn, *, shape: tuple[int, int] = (24, 20), steps: int = 200,
                     rng: np.random.Generator | int | None = 0, atol: float = 1e-12) -> None:
    """Check a propagator ``fn(p, steps) -> new p``, or a trial's density model (a
    :class:`hmapsearch.density.model.DensityModel`, stepped on an all-hospitable map).

    Checks: the total mass is conserved within ``atol``; no value is negative; two calls give
    identical results; the input array is not modified; the result has the input's shape. A
    density model must also apply a look (eq. 13): a looked-at cell loses mass, the others
    gain it, and the result is normalised.

    Raises:
        CheckError: naming the contract that failed.
    """
    from hmapsearch.density.model import DensityModel

    rng = np.random.default_rng(rng)
    if isinstance(fn, DensityModel):
        fn = _model_propagator(fn, shape)
    p = rng.random(shape)
    p[rng.random(shape) < 0.5] = 0.0
    p /= p.sum()
    before = p.copy()
    a = np.asarray(fn(p, steps))
    if not np.array_equal(p, before):
        raise CheckError("propagator modified its input array")
    if a.shape != p.shape:
        raise CheckError(f"propagator changed the shape from {p.shape} to {a.shape}")
    if not np.isfinite(a).all():
        raise CheckError("propagator produced NaN or infinite values")
    if abs(a.sum() - 1.0) > atol:
        raise CheckError(f"mass not conserved: sum is {a.sum()!r} after {steps} steps")
    if a.min() < 0:
        raise CheckError(f"negative density: min is {a.min()!r}")
    b = np.asarray(fn(p, steps))
    if not np.array_equal(a, b):
        raise CheckError("propagator is not deterministic: two calls differ")
    looks = getattr(fn, "look", None)
    if looks is not None:
        looks(p)


def _model_propagator(model, shape: tuple[int, int]):
    """``fn(p, steps)`` stepping ``model`` with no looks; ``fn.look(p)`` checks one look."""
    h = np.ones(shape)
    dp = model.params(h, cx=0.2, cy=0.2, nsub=1, absorbing=False, eps=1e-3, c=1.0)

    def fn(p: np.ndarray, steps: int) -> np.ndarray:
        q = p
        for k in range(steps):
            q = model.step(dp, q, rng=np.random.default_rng(k))[0]
            if not np.isfinite(q).all():  # each step's: later steps may smooth a bad one out
                raise CheckError(f"NaN or infinite density after step {k + 1}")
            if q.min() < 0:
                raise CheckError(f"negative density after step {k + 1}: min is {q.min()!r}")
        return q

    def look(p: np.ndarray) -> None:
        cell = np.unravel_index(int(np.argmax(p)), p.shape)
        free = model.step(dp, p, rng=np.random.default_rng(0))[0]
        seen = model.step(dp, p, np.array([cell]), rng=np.random.default_rng(0))[0]
        if not seen[cell] < free[cell]:
            raise CheckError(f"a look at cell {cell} did not lower its density")
        if abs(seen.sum() - 1.0) > 1e-12 or not (np.delete(seen, np.ravel_multi_index(
                cell, p.shape)) >= np.delete(free, np.ravel_multi_index(cell, p.shape))).all():
            raise CheckError("after a look the density is not renormalised onto the other cells")

    fn.look = look  # type: ignore[attr-defined]
    return fn


def check_planner(planner: object, *, seeds: tuple[int, ...] = (0, 1, 2), steps: int = 80,
                  n: int = 17) -> None:
    """Check a planner (an instance or a registered name) in short searches.

    The searches run on a small map of three roads with four vehicles started at the corners
    heading off the map, so the walls are met at once, and all four converging. Checks: every
    turn is one of the seven admissible ones and keeps the vehicle on the map; the planner
    answers for exactly the vehicles it controls; the same seed gives the same paths; and a
    planner with a compiled form gives the same trial compiled and in the Python loop.

    Raises:
        CheckError: naming the contract that failed.
    """
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.scenario import Scenario
    from hmapsearch.errors import HmapsearchError
    from hmapsearch.planners import Planner, compiled_kind, get_planner
    from hmapsearch.sim import run_trial, trial_seed

    if isinstance(planner, str):
        planner = get_planner(planner)
    if not isinstance(planner, Planner):
        raise CheckError(f"check_planner needs a Planner or a planner's name, got {planner!r}")
    starts = [[0, 0, 5], [0, n - 1, 7], [n - 1, n - 1, 1], [n - 1, 0, 3]]
    sc = Scenario(name="check_planner").override({
        "map.n": n, "map.width": 1, "vehicles.converging": 4, "vehicles.starts": starts,
        "run.max_steps": steps, "run.clock": "launch", "run.stop_on_detection": False,
        "density.hmap_mode": "barrier",
    })
    setup = build_setup(sc, planner=planner)
    for seed in seeds:
        try:
            a = run_trial(setup, trial_seed(seed, 0), record=True, engine="python")
            b = run_trial(setup, trial_seed(seed, 0), record=True, engine="python")
        except HmapsearchError as exc:
            raise CheckError(str(exc)) from None
        if not np.array_equal(a.paths, b.paths) or a.record() != b.record():
            raise CheckError(f"planner {planner.name!r} is not deterministic for seed {seed}")
        steps_taken = np.abs(np.diff(a.paths, axis=0)).max(axis=2)
        if steps_taken.size and not (steps_taken == 1).all():
            raise CheckError(f"planner {planner.name!r}: a vehicle did not move one cell a step")
        if compiled_kind(planner) is not None:
            c = run_trial(setup, trial_seed(seed, 0), record=True, engine="compiled")
            if not np.array_equal(a.paths, c.paths) or a.record() != c.record():
                raise CheckError(
                    f"planner {planner.name!r}: the compiled trial differs from the Python loop "
                    f"for seed {seed}"
                )
