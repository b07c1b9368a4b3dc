"""A density model of the user's that is broken is one line naming its class and method (the
planners' promise, for models), and the shipped check catches a step that goes negative even
when later steps smooth it out."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
import pytest
from numba import njit

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.density.model import DensityModel, grid_stepper
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.checks import CheckError, check_propagator

OvershootParams = namedtuple("OvershootParams", ["h", "a", "eps", "cinv"])


@njit
def _walk(dp, src, out):
    """Each cell sends ``a`` of its mass to each of its 8 neighbours (``8 a > 1``: the mass
    left behind goes negative, and the next steps smooth it out again)."""
    ny, nx = src.shape
    out[:, :] = 0.0
    for i in range(ny):
        for j in range(nx):
            m = src[i, j]
            stay = m
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    ii, jj = i + di, j + dj
                    if (di or dj) and 0 <= ii < ny and 0 <= jj < nx:
                        out[ii, jj] += m * dp.a
                        stay -= m * dp.a
            out[i, j] += stay
    return out.sum()


class Overshoot(DensityModel):
    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None):
        return OvershootParams(np.ascontiguousarray(h, np.float64), (cx + cy) / 3.0,
                               float(eps), 1.0 / c)

    def stepper(self):
        return grid_stepper(_walk)


def test_check_propagator_refuses_a_step_that_goes_negative():
    with pytest.raises(CheckError, match="negative density after step 1"):
        check_propagator(Overshoot())


class RaisingParams(Overshoot, name="test-errors-raising-params"):
    def params(self, h, **context):
        raise RuntimeError("boom in params")


class PlainTupleParams(Overshoot, name="test-errors-plain-tuple"):
    def params(self, h, **context):
        return (np.asarray(h), 0.1)


class NoStepper(Overshoot, name="test-errors-no-stepper"):
    def stepper(self):
        return None


PlainParams = namedtuple("PlainParams", OvershootParams._fields)


class PlainStepper(Overshoot, name="test-errors-plain-stepper"):
    def params(self, h, **context):
        return PlainParams(*super().params(h, **context))

    def stepper(self):
        st = grid_stepper(_walk)
        return st._replace(advance=st.advance.py_func)  # not compiled: the loop cannot call it


class RaisingStepper(Overshoot, name="test-errors-raising-stepper"):
    def stepper(self):
        raise KeyError("boom in stepper")


def _setup(model: str):
    return build_setup(Scenario(name="errors").override({
        "map.n": 9, "map.width": 1, "run.max_steps": 5, "density.model": model}))


@pytest.mark.parametrize(("model", "message"), [
    ("test-errors-raising-params", r"density model 'test-errors-raising-params' "
     r"\(RaisingParams\.params\) raised RuntimeError: boom in params \(at test_model_errors"),
    ("test-errors-plain-tuple", r"\(PlainTupleParams\.params\) returned tuple: a density "
     "model's parameters must be a named tuple of its own"),
    ("test-errors-no-stepper", r"\(NoStepper\.stepper\) returned None: .* must be a Stepper"),
    ("test-errors-raising-stepper", r"\(RaisingStepper\.stepper\) raised KeyError"),
    ("test-errors-plain-stepper", r"\(PlainStepper\.stepper\) returned Stepper: its advance "
     r"must be compiled \(numba\.njit\)"),
])
def test_a_broken_model_is_one_line_naming_its_class_and_method(model, message):
    with pytest.raises(HmapsearchError, match=message) as info:
        _setup(model)
    assert "\n" not in str(info.value)


NanParams = namedtuple("NanParams", ["h", "eps", "cinv"])


@njit
def _nan_move(dp, src, out):
    out[:, :] = np.nan
    return np.nan


class NanDensity(DensityModel, name="test-errors-nan"):
    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None):
        return NanParams(np.ascontiguousarray(h, np.float64), float(eps), 1.0 / c)

    def stepper(self):
        return grid_stepper(_nan_move)


def test_a_model_that_leaves_no_finite_mass_is_named():
    from hmapsearch.errors import ZeroMassError
    from hmapsearch.sim import run_trial, trial_seed

    with pytest.raises(ZeroMassError, match=r"density model 'test-errors-nan' \(NanDensity\)"
                       r".*NaN, negative or zero"):
        run_trial(_setup("test-errors-nan"), trial_seed(1, 0))

RaisingMoveParams = namedtuple("RaisingMoveParams", ["h", "eps", "cinv", "moves", "after"])


@njit
def _raising_move(dp, src, out):
    """Keeps the density; raises at its move ``after + 1``."""
    out[:, :] = src
    dp.moves[0] += 1
    if dp.moves[0] > dp.after:
        raise ValueError("move went wrong")
    return 1.0


class RaisingMove(DensityModel, name="test-errors-raising-move"):
    after = 0

    def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None):
        return RaisingMoveParams(np.ascontiguousarray(h, np.float64), float(eps), 1.0 / c,
                                 np.zeros(1, np.int64), self.after)

    def stepper(self):
        return grid_stepper(_raising_move)


class RaisingLater(RaisingMove, name="test-errors-raising-later"):
    after = 3


RAISED = (r"density model 'test-errors-raising-(move|later)' \(Raising(Move|Later)\.stepper\) "
          r"raised ValueError: move went wrong \(at test_model_errors\.py:\d+\)$")


@pytest.mark.parametrize("how", ["compiled", "python", "trials", "predict", "env"])
def test_a_raise_in_the_models_compiled_code_is_one_line_naming_it(how):
    from hmapsearch.sim import run_trial, run_trials, trial_seed

    setup = _setup("test-errors-raising-move")
    with pytest.raises(HmapsearchError, match=RAISED) as info:
        if how == "trials":
            run_trials(setup, [trial_seed(1, 0), trial_seed(1, 1)])
        elif how == "env":
            from hmapsearch.env import search_v0

            env = search_v0.parallel_env(_setup("test-errors-raising-later"))
            env.reset(seed=1)  # its first moves pass: the raise comes in a step
            while env.agents:
                env.step(dict.fromkeys(env.agents, 3))
        elif how == "predict":
            setup.model.predict(setup.density_params(), setup.p0, 3)
        else:
            run_trial(setup, trial_seed(1, 0), engine=how)
    assert "\n" not in str(info.value)


def test_a_raise_in_other_code_of_the_users_is_left_as_it_is():
    """Raised in another file of the user's (their planner, say), or with a built-in model,
    the exception goes on as it was: it is not the model's."""
    from hmapsearch.common.usercode import own_model_raised
    from hmapsearch.density.diffusion import MultiplyDiffusion

    ns: dict = {}
    exec(compile("def plan():\n    raise ValueError('x')\n", "my_planner.py", "exec"), ns)
    with pytest.raises(ValueError) as info:
        ns["plan"]()
    own_model_raised(RaisingMove(), info.value)  # returns: not raised in the model's file
    with pytest.raises(ValueError) as info:
        _raising_move(RaisingMoveParams(None, 0.0, 1.0, np.zeros(1, np.int64), 0),
                      np.ones((2, 2)), np.ones((2, 2)))
    own_model_raised(MultiplyDiffusion(), info.value)  # returns: a built-in model
    with pytest.raises(HmapsearchError, match="RaisingMove"):
        own_model_raised(RaisingMove(), info.value)


def test_grid_stepper_gives_one_stepper_per_move_so_a_model_is_bundled_twice():
    """A model's ``stepper()`` may call ``grid_stepper`` each time: bundling it again (the
    forecast builds a trial's parameters twice) keeps its parameter class's stepper."""
    assert grid_stepper(_walk) is grid_stepper(_walk)
    h = np.ones((4, 4))
    for _ in range(2):
        Overshoot().bundle(h, cx=0.1, cy=0.1, nsub=1, absorbing=False, eps=0.5, c=1.0)
