"""The environment with ``[comms]`` (:mod:`hmapsearch.env.beliefs`): each agent observes its
own belief; with a perfect channel the episode is the shared one; PettingZoo's API and seed
tests pass on a comms scenario."""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # the rl extra is part of the dev install; skip without it

from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from hmapsearch.comms.engine import CommsTrial
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import shipped
from hmapsearch.config.scenario import scenario_from_dict
from hmapsearch.density.model import stepper_of
from hmapsearch.env import search_v0
from hmapsearch.vehicle import footprint_bounds

COMMS_TABLE1 = shipped("comms/table1")
LATE = "range=inf,loss=0,latency=5/3"  # a channel whose looks arrive late
NEAR = [[12, 4, 0], [0, 23, 4], [13, 6, 0]]  # the agents (vehicles 0 and 2) side by side


def _small(comms: dict | None, starts=None, **run) -> dict:
    """A 24 x 24 map of three roads 2 cells wide, 3 vehicles, 2 converging (the agents),
    footprints 3 x 3, a horizon of 30 steps after the start."""
    data = {"name": "small", "map": {"kind": "three_roads", "n": 24, "width": 2},
            "density": {"sigma": 1.0, "dt": 1.0, "hmap_mode": "barrier"},
            "vehicles": {"count": 3, "converging": 2, "footprint": 3},
            "target": {"motion": "random-heading"},
            "planner": {"name": "ppp", "lookahead": 3},
            "run": {"max_steps": 30, "clock": "launch", "stop_on_detection": False, "seed": 7,
                    **run}}
    if comms is not None:
        data["comms"] = comms
    if starts is not None:
        data["vehicles"]["starts"] = starts
    return data


def _env(comms: dict | None, belief: str = "density", starts=None, **run):
    setup = build_setup(scenario_from_dict(_small(comms, starts, **run)))
    return search_v0.parallel_env(setup, belief=belief, window=7)


def _episode(env, seed: int, actions: np.random.Generator):
    """Every step's returns, the state and the true target, and the record."""
    out = [env.reset(seed=seed)]
    while env.agents:
        out.append(env.step({a: int(actions.integers(7)) for a in env.agents}))
        out.append((env.state(), env.unwrapped.trial.target))
    return out, env.unwrapped.result().record()


@pytest.mark.parametrize("belief", ["density", "search"])
def test_with_a_perfect_channel_the_episode_is_the_shared_one(belief):
    perfect = {"range": math.inf, "loss": 0.0, "latency": 0, "period": 1}
    for seed in (3, 4):
        shared, rs = _episode(_env(None, belief), seed, np.random.default_rng(seed))
        comms, rc = _episode(_env(perfect, belief), seed, np.random.default_rng(seed))
        assert len(shared) > 30 and rs == rc
        assert data_equivalence(shared, comms, exact=True)


class _OwnLooks:
    """The density and search map from one vehicle's own looks alone, step by step."""

    def __init__(self, setup) -> None:
        self.P = setup.params_for(False)
        self.step = stepper_of(type(self.P.density))
        self.rng = np.random.default_rng(0)  # the diffusion draws nothing
        self.ds = self.step.start(self.P.density, self.P.start.p0, self.rng)
        self.msm = self.P.start.msm.copy()

    def advance(self, cells: np.ndarray) -> None:
        assert self.step.advance(self.P.density, self.ds, cells, cells.shape[0], self.msm,
                                 self.rng)

    @property
    def p(self) -> np.ndarray:
        return self.ds.buf[self.ds.cur[0]]


def _cut(belief: np.ndarray, cell, w: int) -> np.ndarray:
    half = w // 2
    pad = np.pad(belief, half)
    return pad[cell[0]:cell[0] + w, cell[1]:cell[1] + w]


@pytest.mark.parametrize("belief", ["density", "search"])
def test_without_communication_each_agent_observes_its_own_looks_only(belief):
    env = _env({"loss": 1.0}, belief)
    raw = env.unwrapped
    obs, _ = env.reset(seed=5)
    mine = {a: _OwnLooks(raw.setup) for a in env.possible_agents}
    rng = np.random.default_rng(1)
    differ = 0
    while True:
        t = raw.trial
        k = t.k
        for a, own in mine.items():
            v = raw.vehicle_of(a)
            if k in t.looks_log:
                cells, mobile = next((c, m) for u, c, m in t.looks_log[k] if u == v)
                own.advance(cells if mobile else cells[:0])
            want = _cut(own.msm if belief == "search" else own.p, t.positions[v], 7)
            win = obs[a]["observation"]["window"]
            np.testing.assert_allclose(win[0], want, rtol=1e-6, atol=1e-37)
            if k > 0:  # nothing heard: no other vehicle is known to stand anywhere
                assert not win[2].any()
        a0, a1 = env.possible_agents
        differ += not np.array_equal(mine[a0].p, mine[a1].p)
        if not env.agents:
            break
        obs, *_ = env.step({a: int(rng.integers(7)) for a in env.agents})
    assert differ > 10 and k > 25
    # the central belief (state, reward) holds every look
    assert not np.array_equal(raw.belief_map(), mine[a0].p)


def _hand_rewards(raw, dens: np.ndarray) -> dict[str, float]:
    """Pd x the mass of ``dens`` in each agent's footprint, shared between the footprints."""
    setup, t = raw.setup, raw.trial
    ny, nx = dens.shape
    count = np.zeros(dens.shape)
    boxes = {}
    for a in raw.possible_agents:
        row, col = t.positions[raw.vehicle_of(a)]
        r0, r1, c0, c1 = footprint_bounds(int(row), int(col), setup.footprint, ny, nx)
        boxes[a] = (slice(r0, r1), slice(c0, c1))
        count[boxes[a]] += 1
    pd = setup.scenario.vehicles.pd
    return {a: pd * float((dens[b] / count[b]).sum()) for a, b in boxes.items()}


def test_the_reward_reads_the_central_density_of_every_look():
    env = _env({"loss": 1.0})
    raw = env.unwrapped
    env.reset(seed=6)
    rng = np.random.default_rng(2)
    positive = 0
    while env.agents:
        dens = raw.belief_map().copy()
        _, rew, *_ = env.step({a: int(rng.integers(7)) for a in env.agents})
        want = _hand_rewards(raw, dens)
        for a in rew:
            assert rew[a] == pytest.approx(want[a], rel=1e-9, abs=1e-15)
        positive += any(v > 0 for v in want.values())
    assert positive > 10
    t = raw.trial  # the central density is the one of every look, on time
    central = _OwnLooks(raw.setup)
    for k in sorted(t.looks_log):  # the last step's looks too (the episode ended in it)
        cells = [c for _, cs, mob in t.looks_log[k] if mob for c in map(tuple, cs.tolist())]
        central.advance(np.array(list(dict.fromkeys(cells)), dtype=np.int64).reshape(-1, 2))
    np.testing.assert_array_equal(raw.belief_map(), central.p)


def test_an_agents_message_carries_the_cell_its_action_leads_to():
    """With latency 1 every message is one step old when heard: another agent is seen where
    the path it sent puts it (the cell of its action), which is where it stands; channel 2 of
    the window marks what the agent believes."""
    env = _env({"latency": 1}, starts=NEAR)
    raw = env.unwrapped
    obs, _ = env.reset(seed=8)
    rng = np.random.default_rng(3)
    seen = 0
    while env.agents:
        obs, *_ = env.step({a: int(rng.integers(7)) for a in env.agents})
        if not env.agents:
            break
        t = raw.trial
        for a in env.possible_agents:
            v = raw.vehicle_of(a)
            mates = {tuple(t.positions[raw.vehicle_of(b)]) for b in env.possible_agents
                     if b != a}
            believed = {tuple(c) for c in t.present_of(v).tolist()}
            assert mates <= believed
            win = obs[a]["observation"]["window"][2]
            row, col = t.positions[v]
            marked = {(int(i) + row - 3, int(j) + col - 3) for i, j in np.argwhere(win > 0)}
            assert marked == {c for c in believed if abs(c[0] - row) <= 3
                              and abs(c[1] - col) <= 3}
            seen += len(marked)
    assert seen > 0


def test_the_api_tests_pass_on_a_comms_scenario():
    core = search_v0.parallel_env(COMMS_TABLE1, variant=LATE).unwrapped
    core.reset(seed=0)
    assert isinstance(core.trial, CommsTrial)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API test warns where it does not fail
        api_test(search_v0.env(COMMS_TABLE1, variant=LATE), num_cycles=100)
        parallel_api_test(search_v0.parallel_env(COMMS_TABLE1, variant=LATE, belief="search",
                                                 window=5), num_cycles=100)
    make = functools.partial(search_v0.env, COMMS_TABLE1, variant=LATE)
    with np.errstate(under="ignore"):  # its np.allclose of tiny float32 densities underflows
        seed_test(make, num_cycles=50)
    parallel_seed_test(functools.partial(search_v0.parallel_env, COMMS_TABLE1, variant=LATE),
                       num_cycles=50)


def test_same_seed_same_episode_with_a_lossy_late_channel():
    lossy = {"range": 8.0, "loss": 0.3, "latency": 2}
    one, r1 = _episode(_env(lossy, starts=NEAR), 9, np.random.default_rng(4))
    two, r2 = _episode(_env(lossy, starts=NEAR), 9, np.random.default_rng(4))
    assert data_equivalence(one, two, exact=True) and r1 == r2
    other, _ = _episode(_env(lossy, starts=NEAR), 10, np.random.default_rng(4))
    assert not data_equivalence(one, other, exact=True)
