"""A Gymnasium ``Env`` of a scenario with one converging UAV: :class:`SingleAgentSearchEnv`."""

from __future__ import annotations

from typing import Any

import gymnasium

from hmapsearch.env.search import SearchCore
from hmapsearch.env.search_v0 import parallel_env
from hmapsearch.errors import HmapsearchError

#: The Gymnasium id of :class:`SingleAgentSearchEnv`.
GYM_ID = "hmapsearch/Search-v0"


def register() -> None:
    """Register :data:`GYM_ID` with Gymnasium (once), defaulting to the paper's Table I with
    one converging UAV."""
    if GYM_ID in gymnasium.registry:
        return
    from hmapsearch.runs.demo import paper_scenario

    gymnasium.register(GYM_ID, entry_point=f"{__name__}:SingleAgentSearchEnv",
                       kwargs={"scenario": str(paper_scenario("table1")), "variant": "ppp/1"})


class SingleAgentSearchEnv(gymnasium.Env):
    """:func:`~hmapsearch.env.search_v0.parallel_env` seen by its one agent: the same
    observation, action, reward, termination, truncation, seeding and render.

    Args:
        scenario: As for :func:`~hmapsearch.env.search_v0.parallel_env`; it must have exactly
            one converging UAV (``vehicles.converging = 1``).
        **kwargs: The other arguments of :func:`~hmapsearch.env.search_v0.parallel_env`.
    """

    metadata = SearchCore.metadata

    def __init__(self, scenario: Any, **kwargs: Any) -> None:
        self.env = parallel_env(scenario, **kwargs)
        n = len(self.env.possible_agents)
        if n != 1:
            raise HmapsearchError(f"vehicles.converging = {n}: the single-agent environment "
                                  "needs exactly one converging UAV (use search_v0 for more)")
        self.agent = self.env.possible_agents[0]
        self.observation_space = self.env.observation_space(self.agent)
        self.action_space = self.env.action_space(self.agent)
        self.render_mode = self.env.render_mode

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)  # checks the seed first
        super().reset(seed=seed)
        return obs[self.agent], infos[self.agent]

    def step(self, action: int):
        if not self.env.agents and self.env.trial_index >= 0:
            raise HmapsearchError("the episode is over: call reset() before step()")
        obs, rew, term, trunc, info = self.env.step({self.agent: action})
        a = self.agent
        return obs[a], rew[a], term[a], trunc[a], info[a]

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()
