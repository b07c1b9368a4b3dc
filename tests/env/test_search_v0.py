"""The environment as PettingZoo ships its own (:mod:`hmapsearch.env.search_v0`): PettingZoo's
API and seed tests on ``env()`` and ``parallel_env()``, the AEC episode equal to the parallel
one, the wrappers, the defaults and the deprecated ``SearchEnv``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # the rl extra is part of the dev install; skip without it

from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test
from pettingzoo.utils import wrappers
from pettingzoo.utils.conversions import parallel_to_aec_wrapper

from hmapsearch.env import SearchCore, SearchMapWindow, search_v0
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo import paper_scenario

TABLE1 = paper_scenario("table1")


def test_api_test_passes_on_env():
    env = search_v0.env(TABLE1, variant="ppp/3")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API test warns where it does not fail
        api_test(env, num_cycles=300)


def test_parallel_api_test_passes_on_parallel_env():
    env = search_v0.parallel_env(TABLE1, variant="ppp/3", belief="search", window=7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=400)


def test_seed_tests_pass_on_the_defaults():
    with np.errstate(under="ignore"):  # its np.allclose of tiny float32 densities underflows
        seed_test(search_v0.env, num_cycles=200)
    parallel_seed_test(search_v0.parallel_env, num_cycles=200)


def _parallel_episode(env, seed, rng):
    """Every step's returns, and the record and the true target path of the episode."""
    obs, _ = env.reset(seed=seed)
    trace, target = [obs], [env.unwrapped.trial.target]
    while env.agents:
        trace.append(env.step({a: int(rng.integers(7)) for a in env.agents}))
        target.append(env.unwrapped.trial.target)
    return trace, (env.unwrapped.result().record(), np.array(target))


def _aec_episode(env, seed, rng):
    """The AEC episode with the same draws as :func:`_parallel_episode`, turned into its
    steps: (observations, rewards, terminations, truncations) after each agent cycle."""
    env.reset(seed=seed)
    agents = list(env.agents)
    trace = [{a: env.observe(a) for a in agents}]
    while env.agents:
        draws = {a: int(rng.integers(7)) for a in agents}
        for a in agents:
            assert env.agent_selection == a
            env.step(draws[a])
        cycle = ({a: env.observe(a) for a in agents}, {a: env.rewards[a] for a in agents},
                 {a: env.terminations[a] for a in agents},
                 {a: env.truncations[a] for a in agents})
        trace.append(cycle)
        if any(cycle[2].values()) or any(cycle[3].values()):
            for _ in agents:  # the dead agents' last steps
                env.step(None)
        agents = list(env.agents)
    return trace, env.unwrapped.result().record()


def test_same_seed_same_episode_and_the_aec_episode_is_the_parallel_one():
    kw = {"variant": "ppp/2", "window": 5}
    par1, par2 = search_v0.parallel_env(TABLE1, **kw), search_v0.parallel_env(TABLE1, **kw)
    t1, (r1, path1) = _parallel_episode(par1, 7, np.random.default_rng(0))
    t2, (r2, path2) = _parallel_episode(par2, 7, np.random.default_rng(0))
    assert data_equivalence(t1, t2, exact=True) and r1 == r2
    np.testing.assert_array_equal(path1, path2)
    _, (_, path3) = _parallel_episode(par2, 8, np.random.default_rng(0))
    assert not np.array_equal(path1[0], path3[0])  # another seed: another target
    aec = search_v0.env(TABLE1, **kw)
    ta, ra = _aec_episode(aec, 7, np.random.default_rng(0))
    assert ra == r1 and len(ta) == len(t1) > 2
    assert data_equivalence(ta[0], t1[0], exact=True)
    for got, want in zip(ta[1:], t1[1:], strict=True):
        assert data_equivalence(got, want[:4], exact=True)
    tb, rb = _aec_episode(search_v0.env(TABLE1, **kw), 7, np.random.default_rng(0))
    assert data_equivalence(ta, tb, exact=True) and rb == ra


def test_env_is_raw_env_in_pettingzoos_usual_wrappers():
    env = search_v0.env(TABLE1, variant="ppp/2")
    assert isinstance(env, wrappers.OrderEnforcingWrapper)
    assert isinstance(env.env, wrappers.AssertOutOfBoundsWrapper)
    raw = search_v0.raw_env(TABLE1, variant="ppp/2")  # parallel_to_aec enforces the order too
    assert isinstance(raw, wrappers.OrderEnforcingWrapper)
    assert isinstance(raw.env, parallel_to_aec_wrapper) and type(env.env.env) is type(raw)
    assert isinstance(env.unwrapped, SearchCore) and isinstance(raw.unwrapped, SearchCore)
    with pytest.raises(AttributeError, match="cannot be accessed before reset"):
        env.agent_selection  # noqa: B018 - the order is enforced
    env.reset(seed=0)
    with pytest.raises(AssertionError, match="action is not in action space"):
        env.step(7)  # refused at the agent's own turn, not at the cycle's end


def test_the_defaults_are_table1_with_three_converging_uavs():
    par = search_v0.parallel_env()
    assert par.possible_agents == ["uav_0", "uav_1", "uav_2"]
    assert par.unwrapped.setup.scenario.variant_name == search_v0.DEFAULT_VARIANT == "ppp/3"
    assert par.metadata["name"] == "search_v0"
    aec = search_v0.env(render_mode="rgb_array")
    assert aec.possible_agents == par.possible_agents and aec.render_mode == "rgb_array"
    one = search_v0.parallel_env(TABLE1)  # a scenario without a variant: its first
    assert one.unwrapped.setup.scenario.variant_name == "exhaustive-road/1"


def test_search_env_is_the_deprecated_parallel_env():
    from hmapsearch.env import SearchEnv

    with pytest.warns(DeprecationWarning, match="use hmapsearch.env.search_v0.parallel_env"):
        old = SearchEnv(TABLE1, variant="ppp/2", belief="search", window=5)
    assert isinstance(old, SearchMapWindow) and old.window == 5
    new = search_v0.parallel_env(TABLE1, variant="ppp/2", belief="search", window=5)
    assert data_equivalence(old.reset(seed=3), new.reset(seed=3), exact=True)
    with pytest.raises(HmapsearchError, match=r"env\.window must be odd"), \
            pytest.warns(DeprecationWarning):
        SearchEnv(TABLE1, window=4)


def test_search_env_takes_parallel_envs_default_scenario():
    """``SearchEnv()`` with no scenario is ``parallel_env()``'s default (Table I, ``ppp/3``)."""
    from hmapsearch.env import SearchEnv

    with pytest.warns(DeprecationWarning):
        old = SearchEnv()
    new = search_v0.parallel_env()
    assert old.unwrapped.setup.scenario.variant_name == new.unwrapped.setup.scenario.variant_name
    assert data_equivalence(old.reset(seed=3), new.reset(seed=3), exact=True)
