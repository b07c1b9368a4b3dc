"""A density model is one subclass: a model defined in this file (a uniform spread) runs
through ``mc`` on one and two workers, both engines and the environment, with nothing of the
package edited."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
import pytest
from numba import njit

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.density.model import (
    DensityModel,
    Stepper,
    grid_stepper,
    look_normalise_accumulate,
    start_grid,
)
from hmapsearch.experiments.checks import check_propagator
from hmapsearch.sim import Trial, trial_seed
from hmapsearch.vehicle import footprint_bounds

SHARE = 0.25  # the share of the mass spread evenly over the hospitable cells each step

SpreadParams = namedtuple("SpreadParams", ["h", "u", "share", "eps", "cinv"])


@njit
def _spread(dp, src, out):
    """``out = (1 - share) src + share · u`` (``u`` uniform on ``H > 0``); returns its mass."""
    total = 0.0
    ny, nx = src.shape
    for i in range(ny):
        for j in range(nx):
            v = (1.0 - dp.share) * src[i, j] + dp.share * dp.u[i, j]
            out[i, j] = v
            total += v
    return total


@njit
def _advance(dp, ds, sensed, nsensed, msm, rng):
    cur = ds.cur[0]
    total = _spread(dp, ds.buf[cur], ds.buf[1 - cur])
    ds.cur[0] = 1 - cur
    return look_normalise_accumulate(ds.buf[1 - cur], total, dp.h, dp.eps, dp.cinv, sensed,
                                     nsensed, msm)


@njit
def _predict(dp, ds, horizon, out, rng):
    for k in range(horizon):
        total = _spread(dp, ds.buf[ds.cur[0]] if k == 0 else out[k - 1], out[k])
        out[k] /= total


class UniformSpread(DensityModel, name="test-uniform-spread"):
    """Each step a quarter of the mass spreads evenly over the hospitable cells."""

    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None):
        h = np.ascontiguousarray(h, dtype=np.float64)
        return SpreadParams(h, (h > 0) / np.count_nonzero(h > 0), SHARE, float(eps), 1.0 / c)

    def stepper(self):
        return Stepper(start_grid, _advance, _predict)


def _scenario(**sets) -> Scenario:
    return Scenario(name="spread").override({
        "map.n": 17, "map.width": 1, "vehicles.converging": 2, "run.max_steps": 30,
        "density.model": "test-uniform-spread", **sets})


def test_one_step_by_hand_and_the_shipped_check():
    h = np.array([[1.0, 1.0], [1.0, 0.0]])
    model = UniformSpread()
    dp = model.bundle(h, cx=0.1, cy=0.1, nsub=1, absorbing=False, eps=0.5, c=1.0)
    p = np.array([[1.0, 0.0], [0.0, 0.0]])
    # 3/4 stays, 1/4 spreads as 1/12 a hospitable cell: 0.75 + 1/12, 1/12, 1/12, 0
    np.testing.assert_allclose(model.step(dp, p)[0], [[10 / 12, 1 / 12], [1 / 12, 0.0]])
    # a look at (0, 0) multiplies it by eps / H = 0.5, then the mass is normalised
    seen = model.step(dp, p, np.array([[0, 0]]))[0]
    np.testing.assert_allclose(seen, np.array([[5 / 12, 1 / 12], [1 / 12, 0.0]]) / (7 / 12))
    np.testing.assert_allclose(model.predict(dp, p, 2)[1],
                               [[0.75 * 10 / 12 + 1 / 12, 0.75 / 12 + 1 / 12],
                                [0.75 / 12 + 1 / 12, 0.0]])
    check_propagator(model)


HalfParams = namedtuple("HalfParams", ["h", "eps", "cinv"])


@njit
def _half(dp, src, out):
    """Half of every cell's mass is lost (a move that does not keep the mass); returns it."""
    out[:, :] = 0.5 * src
    return out.sum()


class Half(DensityModel, name="test-grid-half"):
    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None):
        return HalfParams(np.ascontiguousarray(h, dtype=np.float64), float(eps), 1.0 / c)

    def stepper(self):
        return grid_stepper(_half)


def test_grid_stepper_by_hand():
    """``grid_stepper(move)``: the look on the moved grid, normalised by the mass ``move``
    returned, and predictions normalised step by step."""
    model = Half()
    dp = model.bundle(np.array([[1.0, 1.0], [1.0, 0.0]]), cx=0.1, cy=0.1, nsub=1,
                      absorbing=False, eps=0.5, c=1.0)
    p = np.array([[0.5, 0.5], [0.0, 0.0]])
    # moved: 0.25, 0.25 (mass 0.5); the look at (0, 0) halves it: 0.125, 0.25 of 0.375
    seen = model.step(dp, p, np.array([[0, 0]]))[0]
    np.testing.assert_allclose(seen, [[1 / 3, 2 / 3], [0.0, 0.0]])
    np.testing.assert_allclose(model.predict(dp, p, 2), [p, p])  # each step renormalised


def test_the_model_runs_in_mc_on_one_and_two_workers(mc_on_one_and_two_workers):
    mc_on_one_and_two_workers(_scenario())


def test_both_engines_agree_and_the_python_trial_steps_the_model(engines_agree):
    setup = build_setup(_scenario())
    assert isinstance(setup.model, UniformSpread)
    engines_agree(setup, 4, target_path=True)
    t = Trial(setup, trial_seed(1, 0), engine="python")
    p0 = t.density.copy()
    t.run_until(1)
    dp = setup.density_params()
    sensed = _looked_at(setup)
    if not t.done:
        np.testing.assert_array_equal(t.density, setup.model.step(dp, p0, sensed)[0])


def _looked_at(setup):
    """The cells step 0 looked at without a find, in the order the trial lists them."""
    cells, seen = [], set()
    ny, nx = setup.hmap.shape
    for s, conv in zip(setup.starts, setup.converging, strict=True):
        if not conv:  # a drive-search vehicle's look does not touch the density
            continue
        r0, r1, c0, c1 = footprint_bounds(s.row, s.col, setup.footprint, ny, nx)
        for cell in ((i, j) for i in range(r0, r1) for j in range(c0, c1)):
            if cell not in seen:
                seen.add(cell)
                cells.append(cell)
    return np.array(cells, dtype=np.int64).reshape(-1, 2)


def test_the_environment_steps_the_model():
    pytest.importorskip("pettingzoo")
    from hmapsearch.env import search_v0

    setup = build_setup(_scenario())
    env = search_v0.parallel_env(setup)
    env.reset(seed=3)
    p = env.trial.density.copy()
    free = setup.model.step(setup.density_params(), setup.p0, _looked_at(setup))[0]
    np.testing.assert_array_equal(p, free)  # step 0's looks missed (no detection at once)
    while env.agents:
        env.step(dict.fromkeys(env.agents, 3))
    assert env.result().steps > 1
