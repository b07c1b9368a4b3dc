import itertools

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.checks import CheckError, check_planner
from hmapsearch.planners import Planner, PPPPlanner, get_planner, planner_names
from hmapsearch.sim import run_trial, trial_seed
from hmapsearch.vehicle import next_cell

BUILT_IN = ["beam", "exhaustive-expanding", "exhaustive-road", "greedy", "lawnmower", "ppp",
            "random"]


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
def test_compiled_trial_equals_python_loop(name, width, engines_agree):
    sc = Scenario().override({"planner.name": name, "vehicles.converging": 2, "map.width": width,
                              "run.max_steps": 120, "density.hmap_mode": "barrier"})
    engines_agree(build_setup(sc), 5, target_path=True)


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
    assert setup.planner_kind is None and compiled_kind(setup.planner_factory()) is None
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
    from hmapsearch.config.scenario import scenario_from_dict

    sc = scenario_from_dict({"planner": {"name": "test-tunable", "lookahead": 5,
                                         "params": {"turn": 1}}})
    p = build_setup(sc).planner_factory()
    assert (p.turn, p.lookahead) == (1, 5)
    with pytest.raises(HmapsearchError, match=r"planner\.params\.turn must be -1, 0 or 1, got 7"):
        scenario_from_dict({"planner": {"name": "test-tunable", "params": {"turn": 7}}})
    with pytest.raises(HmapsearchError, match=r"'speed'.*planner\.params"):
        scenario_from_dict({"planner": {"name": "test-tunable", "params": {"speed": 7}}})
    with pytest.raises(HmapsearchError, match=r"planner\.lookahead must be an integer 1\.\.6"):
        scenario_from_dict({"planner": {"name": "ppp", "lookahead": 9}})


def _expanding_run(width, max_steps):
    sc = Scenario().override({"planner.name": "exhaustive-expanding", "vehicles.converging": 1,
                              "map.n": 80, "map.width": width, "run.max_steps": max_steps,
                              "run.stop_on_detection": False, "target.speed": 0.0})
    setup = build_setup(sc)
    res = run_trial(setup, trial_seed(3, 0), record=True)
    v = int(np.flatnonzero(setup.converging)[0])
    lr, lc = setup.last_known_cell
    path = res.paths[res.k_arrival:, v]
    return setup, np.hypot(path[:, 0] - lr, path[:, 1] - lc), path


def test_expanding_rings_double_from_four_footprints_until_all_is_covered():
    from hmapsearch.planners.simple import expanding_rings

    for footprint in (1, 3):
        sc = Scenario().override({"map.n": 80, "map.width": 4, "vehicles.footprint": footprint})
        setup = build_setup(sc)
        lr, lc = setup.last_known_cell
        rings = expanding_rings(setup)
        outer = [float(np.hypot(r[:, 0] - lr, r[:, 1] - lc).max()) for r in rings]
        for i, d in enumerate(outer):
            radius = 4 * footprint * 2**i
            assert radius / 2 < d <= radius  # ring i reaches past ring i - 1, not past its own
        on_road = {tuple(c) for c in np.argwhere(setup.hmap > 0)}
        assert {tuple(c) for c in rings[-1]} == on_road
        assert all(len({tuple(c) for c in r}) == len(r) for r in rings)  # no cell twice


def test_expanding_goal_lists_return_to_the_centre_and_forget_between_rings():
    from hmapsearch.planners import get_planner, kernels

    sc = Scenario().override({"planner.name": "exhaustive-expanding", "vehicles.converging": 2})
    setup = build_setup(sc)
    lists = get_planner("exhaustive-expanding").goal_lists(setup)
    conv = np.flatnonzero(setup.converging)
    # uncoordinated: every converging vehicle has the whole pattern, the others none
    np.testing.assert_array_equal(lists[conv[0]], lists[conv[1]])
    assert all(len(lists[v]) == 0 for v in range(setup.n_vehicles) if v not in conv)
    g = lists[conv[0]]
    marks = np.flatnonzero(g[:, 0] < 0)
    assert len(marks) == 4  # 56 x 56 map: rings of 4, 8, 16, 32 and 64 cells
    np.testing.assert_array_equal(g[marks], [kernels.FORGET] * 4)
    for i in (0, *(marks + 1)):
        assert tuple(g[i]) == setup.last_known_cell


def test_expanding_search_flies_out_to_each_radius_in_turn():
    # roads one cell wide: the vehicle comes back through the centre after every arm pair, so
    # the farthest point of each excursion from the centre is the ring's radius
    _, d, _ = _expanding_run(1, 420)
    visits = np.flatnonzero(d == 0)
    reach = [float(d[a:b].max()) for a, b in itertools.pairwise(visits)]
    radii = [min((4, 8, 16, 32), key=lambda r: abs(r - x)) for x in reach]
    assert all(abs(x - r) <= 1.5 for x, r in zip(reach, radii, strict=True))
    assert radii == sorted(radii)  # never back to a smaller ring
    assert [radii.count(r) for r in (4, 8, 16)] == [3, 3, 3]  # three arm pairs a ring


def test_expanding_search_returns_to_the_last_known_cell_before_each_wider_ring():
    # roads four cells wide: a ring's sweep ends off the centre, so only the return puts it
    # there; after the return it sweeps the inner cells again
    from hmapsearch.planners.simple import expanding_rings

    setup, d, path = _expanding_run(4, 1200)
    rings = expanding_rings(setup)
    returns = []
    for radius in (4, 8, 16):
        beyond = int(np.flatnonzero(d > radius + 1.5)[0])  # first step on the next ring's ground
        climb = int(np.flatnonzero(d[:beyond] <= 2)[-1])  # where that trip out began
        end = int(np.flatnonzero(d[:climb] >= radius - 1.5)[-1])  # this ring's last far point
        back = np.flatnonzero(d[end:climb + 1] == 0)
        assert back.size, f"no return to the last-known cell after the ring of radius {radius}"
        returns.append((end, end + int(back[-1])))
    for i in (0, 1):  # from a ring's end to the next return: the ring's cells looked at again
        seen = {tuple(c) for c in path[returns[i][0]:returns[i + 1][1] + 1]}
        assert {tuple(c) for c in rings[i]} <= seen
