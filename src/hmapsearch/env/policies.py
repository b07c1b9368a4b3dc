"""Policies that act in the environment (:func:`hmapsearch.env.search_v0.parallel_env`), the
baselines among them, and the evaluation of a policy over episodes with the summary ``mc``
prints."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from hmapsearch.common.usercode import call_planner, planner_method, planner_turns
from hmapsearch.common.validate import integer
from hmapsearch.planners.base import Planner
from hmapsearch.planners.registry import get_planner
from hmapsearch.sim import TrialResult

if TYPE_CHECKING:
    from pettingzoo import ParallelEnv

    from hmapsearch.experiments.experiment import VariantSummary

#: The planners offered as baseline policies.
BASELINES = ("ppp", "greedy", "exhaustive-road", "lawnmower", "random")


class Policy:
    """Chooses every live agent's action: ``act(env, observations) -> {agent: action}``.

    A learned policy reads only ``observations``; the baselines read the environment's full
    state through ``env.sim_state()``.

    Attributes:
        name: Shown in summaries.
    """

    name = "policy"

    def act(self, env: ParallelEnv, observations: Mapping[str, Any]) -> dict[str, int]:
        raise NotImplementedError


class PlannerPolicy(Policy):
    """A planner acting in the environment: each step it plans on the state a Python planner
    would see (``env.sim_state()``, with the trial's generator) and its turns become the
    actions. Its planner is reset at the first step of every episode. With the same seed the
    episode is the trial ``run_trial(..., engine="python")`` runs with that planner.

    Args:
        planner: A :class:`~hmapsearch.planners.Planner`, or a registered planner's name.
        **params: The named planner's parameters (as in ``[planner]`` of a scenario).
    """

    def __init__(self, planner: Planner | str, **params: Any) -> None:
        self.planner = get_planner(planner, **params) if isinstance(planner, str) else planner
        self.name = self.planner.name
        self._episode: tuple[int, int] | None = None

    def act(self, env: ParallelEnv, observations: Mapping[str, Any]) -> dict[str, int]:
        state = env.sim_state()
        key = (id(env), env.episode)
        if self._episode != key:
            planner_method(self.planner, "reset", env.setup, state.rng)
            self._episode = key
        turns = planner_turns(self.planner, call_planner(self.planner, state), state.controlled,
                              state.positions, state.headings, *state.density.shape)
        return {env.agent_of(v): int(t) + 3 for v, t in turns.items()}

    def __repr__(self) -> str:
        return f"PlannerPolicy({self.planner!r})"


def baseline(name: str, **params: Any) -> PlannerPolicy:
    """The baseline policy of a planner by name (one of :data:`BASELINES` or any registered
    planner), with its parameters."""
    return PlannerPolicy(name, **params)


def evaluate(env: ParallelEnv, policy: Policy, episodes: int, *, seed: int | None = None
             ) -> list[TrialResult]:
    """Run episodes ``0..episodes-1`` (trial ``trial_seed(seed, i)``; ``seed`` defaults to the
    scenario's ``run.seed``, so these are the trials ``mc`` runs) and return their records."""
    integer(episodes, "episodes", lo=1)
    root = env.setup.scenario.run.seed if seed is None else seed
    out = []
    for i in range(episodes):
        obs, _ = env.reset(seed=root, options={"trial": i})
        while env.agents:
            obs, *_ = env.step(policy.act(env, obs))
        out.append(env.result())
    return out


def summarise_episodes(env: ParallelEnv, policy: Policy, episodes: int, *,
                       seed: int | None = None) -> VariantSummary:
    """:func:`evaluate`, summarised as ``mc`` summarises a variant
    (:func:`hmapsearch.experiments.experiment.summarise`)."""
    from hmapsearch.experiments.experiment import summarise, variant_label

    t0 = time.perf_counter()
    res = evaluate(env, policy, episodes, seed=seed)
    sc = env.setup.scenario
    return summarise([r.found for r in res], [int(r.T) for r in res if r.found],
                     variant=variant_label(sc.variant_name), planner=policy.name,
                     converging=len(env.possible_agents), wall_s=time.perf_counter() - t0)
