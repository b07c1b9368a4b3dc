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
