import numpy as np
import pytest

from hmapsearch.assemble import build_setup
from hmapsearch.checks import CheckError, check_planner
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import Planner, PPPPlanner, get_planner, planner_names
from hmapsearch.scenario import Scenario
from hmapsearch.sim import run_trial, trial_seed
from hmapsearch.vehicle import next_cell

BUILT_IN = ["beam", "exhaustive-road", "greedy", "lawnmower", "ppp", "random"]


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


class _MyPPP(PPPPlanner, name="test-my-ppp"):
    """A subclass of a built-in that overrides plan: it must run, not the compiled PPP."""

    calls = 0

    def plan(self, state):
        type(self).calls += 1
        return {v: 0 if next_cell(*state.positions[v], state.headings[v], 0,
                                  *state.density.shape)[3] else 1 for v in state.controlled}


def test_a_subclass_of_a_built_in_runs_its_own_plan():
    from hmapsearch.planners import compiled_kind

    sc = Scenario().override({"planner.name": "test-my-ppp", "run.max_steps": 30})
    setup = build_setup(sc)
    assert compiled_kind(setup.planner) is None
    _MyPPP.calls = 0
    r = run_trial(setup, trial_seed(1, 0))
    assert _MyPPP.calls == r.steps - 1 > 0  # asked at every step but the last
    with pytest.raises(HmapsearchError, match="has no compiled form"):
        run_trial(setup, trial_seed(1, 0), engine="compiled")


class _Tunable(Planner, name="test-tunable"):
    def __init__(self, turn: int = 0, lookahead: int = 3) -> None:
        if turn not in (-1, 0, 1):
            raise HmapsearchError(f"planner.params.turn must be -1, 0 or 1, got {turn!r}")
        self.turn, self.lookahead = turn, lookahead

    def plan(self, state):
        return {v: self.turn for v in state.controlled}


def test_planner_params_reach_your_planner_and_are_checked_by_its_class():
    from hmapsearch.scenario import scenario_from_dict

    sc = scenario_from_dict({"planner": {"name": "test-tunable", "lookahead": 5,
                                         "params": {"turn": 1}}})
    p = build_setup(sc).planner
    assert (p.turn, p.lookahead) == (1, 5)
    with pytest.raises(HmapsearchError, match=r"planner\.params\.turn must be -1, 0 or 1, got 7"):
        scenario_from_dict({"planner": {"name": "test-tunable", "params": {"turn": 7}}})
    with pytest.raises(HmapsearchError, match=r"'speed'.*planner\.params"):
        scenario_from_dict({"planner": {"name": "test-tunable", "params": {"speed": 7}}})
    with pytest.raises(HmapsearchError, match=r"planner\.lookahead must be an integer 1\.\.6"):
        scenario_from_dict({"planner": {"name": "ppp", "lookahead": 9}})
