import numpy as np
import pytest

from hmapsearch.assemble import build_setup
from hmapsearch.checks import CheckError, check_planner
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import Planner, PPPPlanner, get_planner, planner_names
from hmapsearch.scenario import Scenario
from hmapsearch.sim import run_trial, trial_seed
from hmapsearch.vehicle import next_cell

BUILT_IN = ["exhaustive-road", "greedy", "lawnmower", "ppp", "random"]


def test_registry_has_the_built_ins():
    assert set(BUILT_IN) <= set(planner_names())


@pytest.mark.parametrize("name", BUILT_IN)
def test_every_built_in_planner_passes_check_planner(name):
    check_planner(name)


def test_unknown_planner_lists_the_known_ones():
    with pytest.raises(HmapsearchError, match=r"unknown planner 'pp'; known: .*ppp.*random"):
        get_planner("pp")


def test_bad_planner_parameters():
    with pytest.raises(HmapsearchError, match=r"planner\.lookahead"):
        PPPPlanner(lookahead=0)


class _OffTheMap(Planner, name="test-off-the-map"):
    def plan(self, state):
        return {v: 0 for v in state.controlled}  # straight on, into the wall


class _Nondeterministic(Planner, name="test-nondeterministic"):
    def __init__(self):
        self.calls = 0

    def plan(self, state):
        self.calls += 1
        out = {}
        for v in state.controlled:
            r, c, h = state.positions[v][0], state.positions[v][1], state.headings[v]
            ny, nx = state.density.shape
            ok = [t for t in range(-3, 4) if next_cell(r, c, h, t, ny, nx)[3]]
            out[v] = ok[self.calls % len(ok)]
        return out


class _Forgetful(Planner, name="test-forgetful"):
    def plan(self, state):
        return {}


class _RngWalk(Planner, name="test-rng-walk"):
    """A correct Python-only planner that draws from the trial's generator."""

    def plan(self, state):
        ny, nx = state.density.shape
        out = {}
        for v in state.controlled:
            r, c, h = state.positions[v][0], state.positions[v][1], state.headings[v]
            ok = [t for t in range(-3, 4) if next_cell(r, c, h, t, ny, nx)[3]]
            out[v] = ok[int(state.rng.integers(len(ok)))]
        return out


def test_check_planner_catches_broken_planners():
    with pytest.raises(CheckError, match="not admissible"):
        check_planner(_OffTheMap())
    with pytest.raises(CheckError, match="not deterministic"):
        check_planner(_Nondeterministic())
    with pytest.raises(CheckError, match="must return a turn for vehicles"):
        check_planner(_Forgetful())
    check_planner(_RngWalk())


@pytest.mark.parametrize("name", BUILT_IN)
@pytest.mark.parametrize("width", [1, 4])
def test_compiled_trial_equals_python_loop(name, width):
    sc = Scenario().override({"planner.name": name, "vehicles.converging": 2, "map.width": width,
                              "run.max_steps": 120, "density.hmap_mode": "barrier"})
    setup = build_setup(sc)
    for i in range(5):
        a = run_trial(setup, trial_seed(7, i), record=True, engine="compiled")
        b = run_trial(setup, trial_seed(7, i), record=True, engine="python")
        assert a.record() == b.record()
        np.testing.assert_array_equal(a.paths, b.paths)
        np.testing.assert_array_equal(a.target_path, b.target_path)


def test_ppp_avoids_cells_claimed_by_earlier_vehicles():
    from hmapsearch.planners import kernels

    m = np.zeros((9, 9))
    m[4, 5:] = 1.0  # one row of mass to the east
    pos = np.array([[4, 4], [4, 3]], dtype=np.int64)
    head = np.array([0, 0], dtype=np.int64)
    order = np.array([0, 1], dtype=np.int64)
    out = np.zeros(2, dtype=np.int64)
    scratch = [np.zeros((9, 9), np.int64), np.zeros((9, 9), np.int64), np.zeros(1, np.int64)]
    kernels.plan_lookahead(m, pos, head, order, 3, 1, 1e-9, True, *scratch, out)
    assert out[0] == 0  # the first takes the row
    # the second finds it claimed: nothing left to score, so it steers to the highest cell,
    # which is claimed too; without sharing it would follow straight behind
    out2 = np.zeros(2, dtype=np.int64)
    kernels.plan_lookahead(m, pos, head, order, 3, 1, 1e-9, False, *scratch, out2)
    assert out2[1] == 0
