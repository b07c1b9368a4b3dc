"""Time-indexed PPP and the beam planner: step ``j`` of a look-ahead path is scored on the map
``j - 1`` steps ahead (step 1 on today's map, which already describes the target's next
position), against a plain-Python enumeration of every path; the beam against PPP and greedy;
both engines alike."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario, scenario_from_dict
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners import BeamPlanner, GreedyPlanner, Planner, PPPPlanner, SimState
from hmapsearch.sim import run_trial, trial_seed
from hmapsearch.vehicle import TURNS, footprint_bounds, next_cell

N = 13


def _state(m, pos, head, *, density=None, predicted=None, hmap=None, r=1) -> SimState:
    pos = np.asarray(pos, dtype=np.int64).reshape(-1, 2)
    h = np.ones(m.shape) if hmap is None else hmap
    return SimState(k=0, density=m if density is None else density, search_map=m, hmap=h,
                    prior=np.zeros(m.shape), positions=pos,
                    headings=np.asarray(head, dtype=np.int64),
                    converging=np.ones(len(pos), dtype=bool), controlled=tuple(range(len(pos))),
                    last_known=(6, 6), footprint=r, rng=np.random.default_rng(0),
                    predicted=predicted)


def _paths(row, col, hd, h, shape):
    """Every path of ``h`` admissible moves, in PPP's order: ``(first turn, cells)``."""
    for digits in itertools.product(range(7), repeat=h):
        rr, cc, hh, cells, ok = row, col, hd, [], True
        for d in digits:
            rr, cc, hh, ok = next_cell(rr, cc, hh, TURNS[d], *shape)
            if not ok:
                break
            cells.append((rr, cc))
        if ok:
            yield int(TURNS[digits[0]]), cells


def _score(maps, cells, r, blocked):
    """The mass step ``s`` of the path covers on ``maps[s]``, each cell once, blocked ones
    excluded."""
    seen, total = set(), 0.0
    for s, (rr, cc) in enumerate(cells):
        r0, r1, c0, c1 = footprint_bounds(rr, cc, r, *maps[0].shape)
        for i in range(r0, r1):
            for j in range(c0, c1):
                if (i, j) not in seen and (i, j) not in blocked:
                    seen.add((i, j))
                    total += maps[s][i, j]
    return total


def _best_by_first_turn(maps, row, col, hd, r):
    """``{first turn: best score of a path starting with it}`` (the vehicle's cell blocked)."""
    best: dict[int, float] = {}
    for t, cells in _paths(row, col, hd, len(maps), maps[0].shape):
        best[t] = max(best.get(t, -1.0), _score(maps, cells, r, {(row, col)}))
    return best


def _reference_turn(maps, row, col, hd, r):
    """PPP's choice, by enumeration: the first best path in PPP's order."""
    best, turn = -1.0, None
    for t, cells in _paths(row, col, hd, len(maps), maps[0].shape):
        s = _score(maps, cells, r, {(row, col)})
        if s > best:
            best, turn = s, t
    return turn


def _scene(rng, h):
    m = rng.random((N, N)) ** 4  # a few strong cells
    pred = rng.random((h - 1, N, N)) ** 4
    hmap = rng.choice([0.5, 1.0, 2.0], size=(N, N))
    pos = (int(rng.integers(2, N - 2)), int(rng.integers(2, N - 2)))
    return m, pred, hmap, pos, int(rng.integers(8))


@pytest.mark.parametrize("map_", ["density", "search"])
def test_time_indexed_ppp_scores_step_j_on_the_map_j_minus_1_steps_ahead(map_):
    rng = np.random.default_rng(3)
    differs = 0
    for trial in range(24):
        h, r = 2 + trial % 3, 1 + 2 * (trial % 2)
        m, pred, hmap, pos, hd = _scene(rng, h)
        if map_ == "density":
            maps = [m, *pred]
        else:  # eq. 12 advanced without looks on the predicted densities
            maps = [m]
            for q in pred:
                maps.append(maps[-1] + q * hmap / hmap.max())
        state = _state(m, [pos], [hd], predicted=pred, hmap=hmap, r=r)
        got = PPPPlanner(lookahead=h, map=map_, time_indexed=True).plan(state)[0]
        assert got == _reference_turn(maps, *pos, hd, r)
        plain = PPPPlanner(lookahead=h, map=map_).plan(state)[0]
        assert plain == _reference_turn([m] * h, *pos, hd, r)
        differs += got != plain
    assert differs >= 5  # the scenes tell the two apart


def _drifting_road(cols):
    """A road along row 8 with a bump of mass at column ``cols[s]`` for step ``s``."""
    x = np.arange(N)
    out = np.zeros((len(cols), N, N))
    for s, c in enumerate(cols):
        out[s, 8] = np.exp(-((x - c) ** 2) / 0.5)
        out[s] /= out[s].sum()
    return out


def test_time_indexed_ppp_goes_where_the_mass_will_be():
    """The mass drives east along a road: today it lies north-west of the vehicle, in three
    steps north-east. Plain PPP heads for today's mass, time-indexed PPP for the future's."""
    p = _drifting_road([2, 5, 8])  # today, one and two steps ahead
    pos, hd = (5, 5), 2  # heading north, three rows below the road
    state = _state(p[0], [pos], [hd], predicted=p[1:])
    plain = PPPPlanner(lookahead=3, map="density").plan(state)[0]
    timed = PPPPlanner(lookahead=3, map="density", time_indexed=True).plan(state)[0]
    assert next_cell(*pos, hd, plain, N, N)[1] == 4  # north-west, toward column 2
    assert next_cell(*pos, hd, timed, N, N)[1] == 6  # north-east, toward column 8
    # on the search map (eq. 12 advanced) mass that passed a cell stays there until the cell is
    # looked at: with a light past the vehicle heads where the mass passes one step ahead
    # (column 5, straight on); with a heavy past, for the past (column 2), as plain PPP
    search = PPPPlanner(lookahead=3, map="search", time_indexed=True)
    assert search.plan(_state(p[0] * 0.5, [pos], [hd], predicted=p[1:]))[0] == 0
    assert search.plan(_state(p[0] * 2.0, [pos], [hd], predicted=p[1:]))[0] == plain


def test_time_indexed_ppp_refuses_a_state_without_predictions():
    m = np.ones((N, N))
    with pytest.raises(HmapsearchError, match=r"predicted 1\.\.2 steps ahead"):
        PPPPlanner(time_indexed=True).plan(_state(m, [(5, 5)], [0]))
    # one step of look-ahead reads only today's map: nothing to predict
    assert PPPPlanner(lookahead=1, time_indexed=True).prediction_steps == 0


@pytest.mark.parametrize("timed", [False, True])
@pytest.mark.parametrize("map_", ["density", "search"])
def test_a_beam_that_prunes_nothing_chooses_as_ppp(timed, map_):
    """With ``7**(h-1)`` paths kept no path is pruned: the beam's turns equal PPP's, for
    several vehicles sharing present and future, ties broken alike."""
    rng = np.random.default_rng(8)
    for trial in range(12):
        h = 2 + trial % 3
        m = np.round(rng.random((N, N)) ** 3, 1)  # rounded: many ties
        pred = np.round(rng.random((h - 1, N, N)) ** 3, 1)
        pos = rng.integers(1, N - 1, size=(3, 2))
        head = rng.integers(0, 8, size=3)
        state = _state(m, pos, head, predicted=pred, r=1 + 2 * (trial % 2))
        kw = {"lookahead": h, "map": map_, "time_indexed": timed}
        want = PPPPlanner(**kw).plan(state)
        assert BeamPlanner(beam_width=7 ** (h - 1), **kw).plan(state) == want
        if trial < 4:
            assert BeamPlanner(beam_width=7**h, **kw).plan(state) == want


def test_a_beam_of_width_one_takes_the_greedy_move():
    rng = np.random.default_rng(4)
    for _ in range(20):
        m, _, _, pos, hd = _scene(rng, 2)
        state = _state(m, [pos], [hd])
        greedy = GreedyPlanner(map="density").plan(state)
        assert BeamPlanner(lookahead=6, beam_width=1, map="density",
                           time_indexed=False).plan(state) == greedy


def test_a_wider_beam_finds_the_better_branch():
    """A strong cell south-east, a chain of weaker ones north-east: width 1 takes the strong
    cell and cannot reach the chain in time; width 7 commits to the chain and scores more."""
    m = np.zeros((N, N))
    m[4, 6] = 1.0
    for s in range(1, 5):
        m[5 + s, 5 + s] = 0.6
    pos, hd = (5, 5), 0  # heading east
    state = _state(m, [pos], [hd])
    kw = {"lookahead": 4, "map": "density", "time_indexed": False}
    narrow = BeamPlanner(beam_width=1, **kw).plan(state)[0]
    wide = BeamPlanner(beam_width=7, **kw).plan(state)[0]
    best = _best_by_first_turn([m] * 4, *pos, hd, 1)
    assert narrow == GreedyPlanner(map="density").plan(state)[0] == -1  # south-east
    assert wide == PPPPlanner(lookahead=4, map="density").plan(state)[0] == 1  # north-east
    assert best[wide] == pytest.approx(2.4) and best[narrow] == pytest.approx(2.2)


def test_bad_beam_and_time_indexed_parameters():
    with pytest.raises(HmapsearchError, match=r"planner\.lookahead must be an integer 1\.\.8"):
        BeamPlanner(lookahead=9)
    with pytest.raises(HmapsearchError, match=r"planner\.beam_width must be >= 1, got 0"):
        BeamPlanner(beam_width=0)
    with pytest.raises(HmapsearchError, match=r"planner\.beam_width must be an integer"):
        BeamPlanner(beam_width=2.5)
    with pytest.raises(HmapsearchError, match=r"planner\.time_indexed must be true or false"):
        PPPPlanner(time_indexed="yes")
    with pytest.raises(HmapsearchError, match=r"planner\.lookahead must be an integer 1\.\.6"):
        PPPPlanner(lookahead=7, time_indexed=True)
    with pytest.raises(HmapsearchError, match=r"planner\.beam_width must be <= 4096"):
        scenario_from_dict({"planner": {"name": "beam", "beam_width": 5000}})


def test_scenario_keys_reach_the_planners_and_leave_old_digests_alone():
    sc = scenario_from_dict({"planner": {"name": "beam", "lookahead": 7, "beam_width": 32}})
    p = build_setup(sc).planner_factory()
    assert (p.lookahead, p.beam_width, p.time_indexed) == (7, 32, True)
    sc = scenario_from_dict({"planner": {"name": "ppp", "time_indexed": True}})
    assert build_setup(sc).planner_factory().time_indexed is True
    assert build_setup(Scenario()).planner_factory().time_indexed is False
    d = Scenario().to_dict()["planner"]
    assert "time_indexed" not in d and "beam_width" not in d  # unset: digests unchanged
    assert Scenario().digest() != sc.digest()


class _Recorder(Planner, name="test-prediction-recorder"):
    """A Python planner that reads two steps ahead and keeps what it was given."""

    def reset(self, setup, rng):
        self.dp, self.model, self.seen = setup.density_params(), setup.model, []

    @property
    def prediction_steps(self) -> int:
        return 2

    def plan(self, state):
        self.seen.append((state.density.copy(), state.predicted.copy()))
        return {v: GreedyPlanner().plan(state)[v] for v in state.controlled}


@pytest.mark.parametrize("mode", ["barrier", "multiply"])
def test_the_engine_predicts_from_the_density_the_planner_sees(mode):
    sc = Scenario().override({"planner.name": "test-prediction-recorder", "run.max_steps": 15,
                              "density.hmap_mode": mode})
    setup = build_setup(sc)
    rec = setup.planner_factory()
    run_trial(setup, trial_seed(2, 0), planner=rec)
    assert len(rec.seen) > 10
    for density, predicted in rec.seen:
        np.testing.assert_array_equal(predicted, rec.model.predict(rec.dp, density, 2))
    # a planner that reads no prediction gets none made
    plain = build_setup(Scenario())
    assert plain.params_for(True).planner.npred == 0


ENGINE_CASES = [
    ("ppp", {"planner.time_indexed": True}),
    ("ppp", {"planner.time_indexed": True, "planner.map": "density", "planner.lookahead": 4}),
    ("beam", {"planner.lookahead": 6, "planner.beam_width": 8}),
    ("beam", {"planner.lookahead": 5, "planner.beam_width": 3, "planner.map": "density"}),
]


#: Each case on the barrier walk; the time-indexed PPP ones on the multiply diffusion too (the
#: predictions differ; the beam reads them as PPP does, and a beam loop of its own on the
#: multiply diffusion would be compiled for this test alone).
MODE_CASES = [(n, s, "barrier") for n, s in ENGINE_CASES] + [
    (n, s, "multiply") for n, s in ENGINE_CASES if n == "ppp"]


@pytest.mark.parametrize("name, sets, mode", MODE_CASES)
def test_compiled_trial_equals_python_loop(name, sets, mode, engines_agree):
    sc = Scenario().override({"planner.name": name, "vehicles.converging": 2, "map.width": 4,
                              "run.max_steps": 120, "density.hmap_mode": mode, **sets})
    engines_agree(build_setup(sc), 3)


def test_the_example_scenario_builds_every_variant_as_named():
    from pathlib import Path

    from hmapsearch.config.scenario import load_scenario

    sc = load_scenario(Path(__file__).parents[2] / "scenarios" / "examples" / "time_indexed.toml")
    assert len(sc.variant_names()) == 21
    for name in sc.variant_names():
        p = build_setup(sc.resolve(name)).planner_factory()
        kind = name.split("/")[0]
        assert p.name == kind.split("-")[0]
        timed = "-ti" in kind or (p.name == "beam" and "today" not in kind)
        assert p.time_indexed == timed
        assert p.map == ("density" if kind.endswith("density") else "search")
        assert p.lookahead == (6 if p.name == "beam" else 3)
