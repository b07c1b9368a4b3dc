"""A compiled planner is one class: a planner defined in this file, with its kernel and typed
parameters, runs compiled in ``mc`` on one and two workers and agrees with the Python loop,
with nothing of the package edited; a parameter class belongs to one kernel."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
import pytest
from numba import njit

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.experiments.checks import check_planner
from hmapsearch.planners import Planner
from hmapsearch.planners.base import PlannerKernel
from hmapsearch.planners.compiled import no_state, register_kernel
from hmapsearch.planners.kernels import steer
from hmapsearch.sim import run_trial, trial_seed

HomeParams = namedtuple("HomeParams", ["row", "col"])


@njit
def _plan_home(kp, ks, P, S, rng, out):
    ny, nx = S.mp.shape
    for q in range(P.planner.conv_idx.shape[0]):
        v = P.planner.conv_idx[q]
        out[q] = steer(S.pos[v, 0], S.pos[v, 1], S.head[v], kp.row, kp.col, ny, nx)


class HomePlanner(Planner, name="test-home"):
    """Every converging vehicle steers for the last-known cell."""

    compiled = PlannerKernel(no_state, _plan_home)

    def plan(self, state):
        ny, nx = state.hmap.shape
        row, col = state.last_known
        return {v: int(steer(state.positions[v, 0], state.positions[v, 1], state.headings[v],
                             row, col, ny, nx)) for v in state.controlled}

    def kernel_params(self, setup):
        return HomeParams(*setup.last_known_cell)


def _scenario() -> Scenario:
    return Scenario(name="home").override({
        "map.n": 17, "map.width": 1, "vehicles.converging": 2, "run.max_steps": 25,
        "planner.name": "test-home"})


def test_the_planner_runs_compiled_and_equals_the_python_loop(engines_agree):
    setup = build_setup(_scenario())
    assert setup.planner_kind is HomePlanner.compiled
    engines_agree(setup, 4, target_path=True)
    check_planner(HomePlanner())
    r = run_trial(setup, trial_seed(0, 0), record=True, engine="compiled")
    lk = np.array(setup.last_known_cell)
    conv = np.flatnonzero(setup.converging)
    # the converging vehicles close in on the last-known cell (Chebyshev distance)
    d = np.abs(r.paths[:4, conv] - lk).max(axis=2)
    assert (d[3] < d[0]).all() and (np.diff(d[1:], axis=0) <= 0).all()


def test_the_planner_runs_in_mc_on_one_and_two_workers(mc_on_one_and_two_workers):
    mc_on_one_and_two_workers(_scenario(), engine="python")


def test_a_parameter_class_belongs_to_one_kernel():
    register_kernel(HomeParams, HomePlanner.compiled)  # the same again: fine
    with pytest.raises(TypeError, match="another planner's kernel"):
        register_kernel(HomeParams, PlannerKernel(no_state, steer))
    with pytest.raises(TypeError, match="named tuple"):
        register_kernel(tuple, HomePlanner.compiled)
