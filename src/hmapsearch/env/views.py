"""The belief views of the environment: wrappers that add each agent's egocentric window of a
belief to the observation of the core (:class:`~hmapsearch.env.search.SearchCore`), one
wrapper per belief (:data:`VIEWS`), as DSSE composes its observation variants.

The window is ``observation["observation"]["window"]``, float32 ``(3, w, w)`` centred on the
agent's cell, map-aligned (not rotated): ``window[:, w // 2 + di, w // 2 + dj]`` is cell
``(row + di, col + dj)`` (rows grow with ``x2``). Channel 0 the belief, as the planners see it
after this step's looks; 1 ``H / max H``; 2 the other vehicles (1 where one stands). Off the
map: belief 0, hospitability -1, vehicles 0.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from hmapsearch.env import kernels as ek
from hmapsearch.env.search import check_window


class BeliefWindow(BaseParallelWrapper):
    """The window of one belief added to every agent's observation (and that belief as
    channel 0 of :meth:`state`).

    Args:
        env: The core, or a wrapper of it.
        window: Side of the window in cells (odd).
    """

    #: The belief's name (the ``belief`` option of :func:`~hmapsearch.env.search_v0.parallel_env`).
    belief: ClassVar[str]
    #: The upper bound of the belief channel.
    high: ClassVar[float] = 1.0

    def __init__(self, env: ParallelEnv, window: int = 11) -> None:
        super().__init__(env)
        self.window = check_window(window)
        w = self.window
        low = np.zeros((ek.N_CHANNELS, w, w), dtype=np.float32)
        low[1] = -1.0
        high = np.ones_like(low)
        high[0] = self.high
        box = spaces.Box(low, high, dtype=np.float32)
        self._spaces = {}
        for a in env.possible_agents:
            inner = env.observation_space(a)
            self._spaces[a] = spaces.Dict({
                "observation": spaces.Dict({**inner["observation"].spaces, "window": box}),
                "action_mask": inner["action_mask"]})
        base = env.state_space
        top = base.high.copy()
        top[0] = self.high
        self.state_space = spaces.Box(base.low, top, dtype=np.float32)
        self._raw = env.unwrapped
        self._agents = list(env.possible_agents)
        self._shape = (len(self._agents), ek.N_CHANNELS, w, w)
        self._search = self.belief == "search"

    def observation_space(self, agent: str) -> spaces.Dict:
        return self._spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._add_windows(obs), infos

    def step(self, actions: dict[str, int]):
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        return self._add_windows(obs), rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        out = self.env.state()
        with np.errstate(under="ignore"):  # tiny densities flush to zero in float32
            out[0] = self.belief_map()
        return out

    def belief_map(self) -> np.ndarray:
        """The whole map of the belief now."""
        raise NotImplementedError

    def _add_windows(self, obs: dict[str, Any]) -> dict[str, Any]:
        if not obs:
            return obs
        win = np.empty(self._shape, dtype=np.float32)  # new every step: a window handed out
        self._raw.fill_windows(self._search, self.window // 2, win)  # stays as it was
        for a, one in zip(self._agents, win, strict=True):
            obs[a]["observation"]["window"] = one
        return obs


class DensityWindow(BeliefWindow):
    """The window of the target density ``p`` (the default view)."""

    belief = "density"

    def belief_map(self) -> np.ndarray:
        return self._raw.belief_map(search=False)


class SearchMapWindow(BeliefWindow):
    """The window of the search map of eq. 12, which a look resets and time refills (a cell
    never looked at gathers density without bound)."""

    belief = "search"
    high = np.inf

    def belief_map(self) -> np.ndarray:
        return self._raw.belief_map(search=True)


#: The belief views by the name of their belief.
VIEWS: dict[str, type[BeliefWindow]] = {v.belief: v for v in (DensityWindow, SearchMapWindow)}
