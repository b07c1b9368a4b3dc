"""The belief views (:mod:`hmapsearch.env.views`): each agent's window of the density or of
the search map over the one core, its channels and padding, and the belief in the state."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # the rl extra is part of the dev install; skip without it

from gymnasium.utils.env_checker import data_equivalence

from hmapsearch.config.assemble import build_setup
from hmapsearch.env import VIEWS, DensityWindow, SearchCore, SearchMapWindow, search_v0
from hmapsearch.env.search import BELIEFS
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.runs.runner import prepare

TABLE1 = paper_scenario("table1")


def _setup(variant: str = "ppp/2", **sets):
    sc = prepare(TABLE1, variant=variant)
    return build_setup(sc.override(sets) if sets else sc)


def _windows(env, belief: np.ndarray, w: int) -> dict[str, np.ndarray]:
    """Every agent's window, cut from the padded maps by hand."""
    t, setup = env.unwrapped.trial, env.unwrapped.setup
    half = w // 2
    ny, nx = setup.hmap.shape
    bel = np.pad(belief, half, constant_values=0.0)
    hn = np.pad(setup.hmap / setup.hmap.max(), half, constant_values=-1.0)
    occ = np.zeros((ny + 2 * half, nx + 2 * half))
    for r, c in t.positions:
        occ[r + half, c + half] += 1
    out = {}
    for agent in env.possible_agents:
        r, c = t.positions[env.unwrapped.vehicle_of(agent)]
        mine = occ[r:r + w, c:c + w].copy()
        mine[half, half] -= 1  # not itself
        out[agent] = np.stack([bel[r:r + w, c:c + w], hn[r:r + w, c:c + w],
                               (mine > 0).astype(float)])
    return out


def _check(env, obs, belief, w):
    want = _windows(env, belief, w)
    for agent, o in obs.items():
        win = o["observation"]["window"]
        assert win.dtype == np.float32 and win.shape == (3, w, w)
        np.testing.assert_allclose(win[0], want[agent][0], rtol=1e-6, atol=1e-37)
        np.testing.assert_allclose(win[1:], want[agent][1:], rtol=1e-6)
        assert o in env.observation_space(agent)
    return want


@pytest.mark.parametrize("belief", BELIEFS)
def test_the_window_of_each_belief_channels_and_padding(belief):
    setup = _setup(**{"vehicles.footprint": 1})
    env = search_v0.parallel_env(setup, window=7, belief=belief)
    assert type(env) is VIEWS[belief] and env.unwrapped.setup is setup
    obs, _ = env.reset(seed=1)
    t = env.unwrapped.trial
    bel = (lambda: t.density) if belief == "density" else (lambda: t.search_map)
    want = _check(env, obs, bel(), 7)
    assert all((w[1] == -1).any() for w in want.values()), "a corner start sees off the map"
    held = {a: o["observation"]["window"].copy() for a, o in obs.items()}
    seen = 0.0
    for _ in range(25):
        obs, *_ = env.step(dict.fromkeys(env.agents, 3))
        _check(env, obs, bel(), 7)
        seen = max(seen, *(o["observation"]["window"][0].max() for o in obs.values()))
    assert seen > 0, "a window with belief in it"
    assert any(not np.array_equal(held[a], obs[a]["observation"]["window"]) for a in obs)
    state = env.state()
    assert state.shape == (3, *setup.hmap.shape) and state in env.state_space
    np.testing.assert_allclose(state[0], bel(), rtol=1e-6, atol=1e-37)
    assert state[2].sum() == setup.n_vehicles


def test_the_two_beliefs_differ_once_the_looks_reset_the_search_map():
    setup = _setup()
    dens, srch = (search_v0.parallel_env(setup, window=9, belief=b) for b in BELIEFS)
    o1, _ = dens.reset(seed=4)
    o2, _ = srch.reset(seed=4)
    for _ in range(5):
        o1, *_ = dens.step(dict.fromkeys(dens.agents, 3))
        o2, *_ = srch.step(dict.fromkeys(srch.agents, 3))
    a = dens.possible_agents[0]
    w1, w2 = o1[a]["observation"]["window"], o2[a]["observation"]["window"]
    np.testing.assert_array_equal(w1[1:], w2[1:])  # the same map and vehicles
    s1, s2 = dens.state(), srch.state()
    np.testing.assert_array_equal(s1[1:], s2[1:])
    assert not np.array_equal(s1[0], s2[0])  # the search map is not the density
    assert srch.state_space.high[0].max() == np.inf == srch.observation_space(a)[
        "observation"]["window"].high[0].max()
    assert dens.state_space.high[0].max() == 1.0


def test_a_view_wraps_the_core_as_parallel_env_composes_them():
    setup = _setup()
    core = SearchCore(setup, detection_bonus=2.0)
    obs, _ = core.reset(seed=2)
    assert set(obs["uav_0"]) == {"observation", "action_mask"}
    assert set(obs["uav_0"]["observation"]) == {"position", "heading"}  # the core: no window
    by_hand = SearchMapWindow(SearchCore(setup, detection_bonus=2.0), window=5)
    made = search_v0.parallel_env(setup, window=5, belief="search", detection_bonus=2.0)
    for env in (by_hand, made):
        env.reset(seed=2)
    acts = dict.fromkeys(made.agents, 2)
    assert data_equivalence(by_hand.step(acts), made.step(acts), exact=True)
    assert DensityWindow(core).window == 11  # the default window
    with pytest.raises(HmapsearchError, match=r"env\.window must be odd, got 4"):
        DensityWindow(core, window=4)
    with pytest.raises(HmapsearchError, match="no episode yet: call reset"):
        SearchCore(setup).core  # noqa: B018
