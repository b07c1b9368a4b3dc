"""The core of the reinforcement learning environment (:mod:`hmapsearch.env.search`): the
Gymnasium API check of the single-agent env, seeding, actions, rewards, the end of an episode,
rendering and the one-line errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # the rl extra is part of the dev install; skip without it

from gymnasium.utils.env_checker import check_env

from hmapsearch.config.assemble import build_setup
from hmapsearch.env import SingleAgentSearchEnv
from hmapsearch.env.search_v0 import parallel_env
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.runs.runner import prepare
from hmapsearch.vehicle import TURNS, admissible_turns, footprint_bounds, next_cell

TABLE1 = paper_scenario("table1")


def _setup(variant: str = "ppp/2", **sets):
    sc = prepare(TABLE1, variant=variant)
    return build_setup(sc.override(sets) if sets else sc)


def _straight(env):
    return dict.fromkeys(env.agents, 3)


def test_single_agent_wrapper_passes_check_env():
    import gymnasium

    from hmapsearch.env import GYM_ID

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(SingleAgentSearchEnv(TABLE1, variant="ppp/1", render_mode="rgb_array"),
                  skip_render_check=True)  # without a spec check_env warns it cannot
        made = gymnasium.make(GYM_ID, render_mode="rgb_array")
        assert isinstance(made.unwrapped, SingleAgentSearchEnv)
        check_env(made.unwrapped)  # with the spec: every render mode and close() too
    with pytest.raises(HmapsearchError, match=r"vehicles\.converging = 2"):
        SingleAgentSearchEnv(TABLE1, variant="ppp/2")
    single = SingleAgentSearchEnv(TABLE1, variant="ppp/1")
    with pytest.raises(HmapsearchError, match=r"seed must be an integer >= 0, got True"):
        single.reset(seed=True)
    single.reset(seed=0)
    for bad in (True, None, 2.5):
        with pytest.raises(HmapsearchError, match=r"actions\['uav_\d+'\] must be an integer"):
            single.step(bad)


def _episode(env, seed, options=None, actions_seed=0):
    """Observations, rewards, flags and the true target of one episode of random actions."""
    rng = np.random.default_rng(actions_seed)
    obs, _ = env.reset(seed=seed, options=options)
    trace = [(obs, env.trial.target)]
    while env.agents:
        out = env.step({a: int(rng.integers(7)) for a in env.agents})
        trace.append((out, env.trial.target))
    return trace, env.result()


def _same(a, b) -> bool:
    from gymnasium.utils.env_checker import data_equivalence

    return data_equivalence(a, b, exact=True)


def test_same_seed_same_episode_and_reset_counts_trials():
    e1, e2 = parallel_env(_setup()), parallel_env(_setup())
    t1, r1 = _episode(e1, 5)
    t2, r2 = _episode(e2, 5)
    assert _same(t1, t2) and r1.record() == r2.record()
    # another root seed: another target (the observations differ only once it is found)
    t3, _ = _episode(e2, 6)
    assert not _same(t1, t3)
    assert not np.array_equal(t1[0][1], t3[0][1])
    # reset(seed=s) then reset() is trial 1 of root s, as options={"trial": 1} says
    e1.reset(seed=5)
    after, _ = e1.reset()
    direct, _ = e2.reset(seed=5, options={"trial": 1})
    assert (e1.trial_index, e2.trial_index) == (1, 1)
    assert _same(after, direct)
    np.testing.assert_array_equal(e1.trial.target, e2.trial.target)
    e2.reset(seed=5, options={"trial": 2})
    assert not np.array_equal(e1.trial.target, e2.trial.target)


def test_observation_position_heading_and_mask():
    setup = _setup(**{"vehicles.footprint": 1})
    env = parallel_env(setup, window=7)
    obs, _ = env.reset(seed=1)
    t = env.trial
    ny, nx = setup.hmap.shape
    for agent, o in obs.items():
        v = env.vehicle_of(agent)
        r, c = t.positions[v]
        h = t.headings[v]
        mine = o["observation"]
        np.testing.assert_allclose(mine["position"], [r / (ny - 1), c / (nx - 1)], rtol=1e-6)
        assert mine["heading"] == h
        ok = admissible_turns(int(r), int(c), int(h), setup.grid)
        np.testing.assert_array_equal(o["action_mask"], [int(a - 3 in ok) for a in range(7)])
        assert o["action_mask"].dtype == np.int8
        assert o in env.observation_space(agent)


def _nearest(row, col, head, want, grid):
    ok = admissible_turns(row, col, head, grid)  # in the order of TURNS
    return min(ok, key=lambda t: abs(t - want))


def test_an_inadmissible_action_takes_the_nearest_admissible_turn():
    setup = _setup()
    env = parallel_env(setup)
    assert list(TURNS) == [0, -1, 1, -2, 2, -3, 3]
    seen_replaced = 0
    for action in range(7):
        obs, _ = env.reset(seed=0)
        before = env.trial.positions.copy()
        heads = env.trial.headings.copy()
        _, _, _, _, infos = env.step(dict.fromkeys(env.agents, action))
        for agent, info in infos.items():
            v = env.vehicle_of(agent)
            r, c, h = int(before[v, 0]), int(before[v, 1]), int(heads[v])
            want = action - 3
            turn = _nearest(r, c, h, want, setup.grid)
            assert info["turn"] == turn
            assert info["replaced"] == (turn != want) == (obs[agent]["action_mask"][action] == 0)
            seen_replaced += info["replaced"]
            nr, nc, nh, _ = next_cell(r, c, h, turn, setup.grid.ny, setup.grid.nx)
            assert tuple(env.trial.positions[v]) == (nr, nc) and env.trial.headings[v] == nh
    assert seen_replaced > 0, "corner starts have off-map actions"


def _expected_rewards(env, density, pd):
    """Pd x the mass under each agent's footprint at its new cell, shared cells split."""
    t = env.trial
    r = env.setup.footprint
    ny, nx = density.shape
    cover = np.zeros_like(density)
    boxes = {}
    for a in env.possible_agents:
        row, col = t.positions[env.vehicle_of(a)]
        boxes[a] = footprint_bounds(int(row), int(col), r, ny, nx)
        r0, r1, c0, c1 = boxes[a]
        cover[r0:r1, c0:c1] += 1
    out = {}
    for a, (r0, r1, c0, c1) in boxes.items():
        out[a] = pd * float((density[r0:r1, c0:c1] / cover[r0:r1, c0:c1]).sum())
    return out, pd * float(density[cover > 0].sum())


def test_reward_is_pd_times_the_mass_looked_at_plus_the_detection_bonus():
    setup = _setup("ppp/3", **{"vehicles.footprint": 3, "vehicles.pd": 0.7})
    env = parallel_env(setup, detection_bonus=5.0)
    from hmapsearch.env import baseline

    policy = baseline("ppp")
    positive = found = 0
    for trial in range(12):
        obs, _ = env.reset(seed=3, options={"trial": trial})
        while env.agents:
            dens = env.trial.density.copy()  # what the agents saw: the looks' prior
            obs, rew, term, _, _ = env.step(policy.act(env, obs))
            want, union = _expected_rewards(env, dens, 0.7)
            bonus = 5.0 if any(term.values()) else 0.0
            for a in rew:
                assert rew[a] == pytest.approx(want[a] + bonus, rel=1e-9, abs=1e-15)
            assert sum(rew.values()) == pytest.approx(union + bonus * len(rew), rel=1e-9,
                                                      abs=1e-15)
            positive += any(want[a] > 0 for a in want)
        found += env.result().found
    assert positive > 50 and found > 0


def test_a_cell_under_several_footprints_is_shared_between_their_agents():
    # two UAVs side by side on the road west of the junction, heading east: footprints 3 x 3
    # overlapping in two columns
    sets = {"vehicles.count": 2, "vehicles.converging": 2, "vehicles.footprint": 3,
            "vehicles.starts": [[27, 16, 0], [27, 17, 0]], "run.clock": "launch"}
    env = parallel_env(_setup(**sets), detection_bonus=0.0)
    env.reset(seed=0)
    shared = 0
    for _ in range(4):
        dens = env.trial.density.copy()
        _, rew, *_ = env.step(_straight(env))
        want, union = _expected_rewards(env, dens, 1.0)
        for a in rew:
            assert rew[a] == pytest.approx(want[a], rel=1e-9, abs=1e-15)
        assert sum(rew.values()) == pytest.approx(union, rel=1e-9, abs=1e-15)
        shared += union > 0
        if not env.agents:
            break
    assert shared > 0


def test_episode_ends_for_all_terminated_on_detection_truncated_at_the_horizon():
    from hmapsearch.env import baseline

    env = parallel_env(_setup("ppp/1", **{"run.max_steps": 30}))
    policy = baseline("ppp")
    outcomes = []
    for trial in range(12):
        obs, _ = env.reset(seed=0, options={"trial": trial})
        n = 1
        while env.agents:
            obs, _, term, trunc, infos = env.step(policy.act(env, obs))
            n += 1
        res = env.result()
        assert n == res.steps  # one observation per step of the trial
        assert all(term.values()) == res.found and all(trunc.values()) == (not res.found)
        assert not any(term[a] and trunc[a] for a in term)
        if not res.found:  # the horizon: 30 steps on the scenario's clock
            s = env.trial.setup
            assert res.steps == (s.k0 if s.clock == "reach" else res.k_arrival) + 30
        for info in infos.values():
            assert info["episode"] == res.record()
        outcomes.append(res.found)
        assert env.step({}) == ({}, {}, {}, {}, {})
        with pytest.raises(HmapsearchError, match="episode is over"):
            env.step({"uav_0": 3})
    assert set(outcomes) == {True, False}


def _frame(env, detection=None):
    from hmapsearch.viz import plot

    t = env.trial
    fig, update = plot.search_animation(env.setup.hmap_obj, [t.density], t.positions[None],
                                        t.target[None], steps=[t.k], modes=env.setup.modes,
                                        detection=detection)
    update(0)
    img = plot.canvas_rgb(fig)
    plot.pyplot().close(fig)
    return img


def test_render_draws_the_gif_frame_of_the_current_state():
    env = parallel_env(_setup(), render_mode="rgb_array")
    env.reset(seed=2)
    for _ in range(20):
        env.step(_straight(env))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    np.testing.assert_array_equal(img, _frame(env))
    env.step(_straight(env))
    assert not np.array_equal(env.render(), img)
    from hmapsearch.env import baseline

    policy = baseline("ppp")
    obs, _ = env.reset(seed=2)
    while env.agents:
        obs, *_ = env.step(policy.act(env, obs))
    res = env.result()
    assert res.found
    marked = _frame(env, (res.k_detect, tuple(env.trial.target)))
    np.testing.assert_array_equal(env.render(), marked)  # the detection is marked
    assert not np.array_equal(marked, _frame(env))
    env.close()
    assert parallel_env(_setup()).render_mode is None


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"window": 10}, "env.window must be odd"),
    ({"window": 0}, "env.window must be >= 1"),
    ({"belief": "prior"}, "env.belief must be one of density, search"),
    ({"detection_bonus": float("nan")}, "env.detection_bonus"),
    ({"render_mode": "human"}, "render_mode must be one of rgb_array"),
])
def test_bad_options_are_one_line_errors(kwargs, match):
    with pytest.raises(HmapsearchError, match=match):
        parallel_env(_setup(), **kwargs)


def test_bad_steps_and_scenarios_are_one_line_errors():
    with pytest.raises(HmapsearchError, match=r"vehicles\.converging = 0"):
        parallel_env(_setup(**{"vehicles.converging": 0}))
    env = parallel_env(_setup())
    with pytest.raises(HmapsearchError, match="call reset"):
        env.step({"uav_0": 3})
    env.reset(seed=0)
    a, b = env.agents
    with pytest.raises(HmapsearchError, match=f"no action for live agent '{b}'"):
        env.step({a: 3})
    for bad in (7, -1, 2.5, "3", True, np.False_):
        with pytest.raises(HmapsearchError, match=r"must be an integer 0..6"):
            env.step({a: 3, b: bad})
    with pytest.raises(HmapsearchError, match=r"actions: \['uav_9'\] are not live agents"):
        env.step({a: 3, b: 3, "uav_9": 3})
    for bad in (None, [3, 3], 3):
        with pytest.raises(HmapsearchError, match=r"actions must be a dict \{agent: action\}"):
            env.step(bad)
    for bad in (float("nan"), [("trial", 1)], "trial"):
        with pytest.raises(HmapsearchError, match="options must be a dict"):
            env.reset(options=bad)
    with pytest.raises(HmapsearchError, match="seed must be >= 0, got -1"):
        env.reset(seed=-1)
    for bad in (True, np.True_, 1.0):
        with pytest.raises(HmapsearchError, match=r"seed must be an integer >= 0, got "):
            env.reset(seed=bad)
        with pytest.raises(HmapsearchError, match=r"options\['trial'\] must be an integer"):
            env.reset(options={"trial": bad})
    with pytest.raises(HmapsearchError, match="is not a converging UAV"):
        env.agent_of(1)
    for bad in (object, "0", 1.5, None):  # not a vehicle index at all: the same one line
        with pytest.raises(HmapsearchError, match="is not a converging UAV"):
            env.agent_of(bad)
    with pytest.raises(HmapsearchError, match="variant"):
        parallel_env(env.setup, variant="ppp/1")


def test_a_numpy_window_and_a_shipped_name():
    """A NumPy integer window is taken as seeds are; a shipped name resolves as on the
    command line. (Other ``options`` keys are left to the caller, as the PettingZoo API test
    passes its own.)"""
    env = parallel_env(_setup(), window=np.int64(7))
    obs, _ = env.reset(seed=0)
    assert {v.shape for v in obs.values() for v in _arrays(v)} >= {(3, 7, 7)}
    shipped = parallel_env("paper/table1", variant="ppp/2")
    assert shipped.setup.scenario.name == "table1"
    with pytest.raises(HmapsearchError, match=r"env\.window must be an integer"):
        parallel_env(_setup(), window=np.float64(7))


def _arrays(tree):
    """The arrays of a nested observation."""
    if isinstance(tree, dict):
        return [a for v in tree.values() for a in _arrays(v)]
    return [tree] if isinstance(tree, np.ndarray) else []
