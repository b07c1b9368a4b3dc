"""The search environment as PettingZoo ships its environments::

    from hmapsearch.env import search_v0

    env = search_v0.env("scenarios/paper/table1.toml", variant="ppp/3")  # AEC
    par = search_v0.parallel_env(belief="search", window=7)              # Parallel

- :func:`parallel_env`: the core (:class:`~hmapsearch.env.search.SearchCore`) wrapped in the
  belief view that ``belief`` names (:mod:`hmapsearch.env.views`);
- :func:`raw_env`: that environment as an AEC one (PettingZoo's ``parallel_to_aec``);
- :func:`env`: :func:`raw_env` with PettingZoo's usual wrappers (an action outside the action
  space is an error at once; the order of ``reset``, ``step`` and ``observe`` is enforced).

Without a scenario every one of them is the paper's Table I with three converging UAVs
(variant :data:`DEFAULT_VARIANT`).
"""

from __future__ import annotations

import warnings
from typing import Any

from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils import parallel_to_aec, wrappers

from hmapsearch.env.search import EnvConfig, SearchCore
from hmapsearch.env.views import VIEWS

#: The variant of the paper's Table I when no scenario is given.
DEFAULT_VARIANT = "ppp/3"


def parallel_env(scenario: Any = None, *, variant: str | None = None, window: int = 11,
                 belief: str = "density", detection_bonus: float = 1.0,
                 render_mode: str | None = None) -> ParallelEnv:
    """The search as a PettingZoo ``ParallelEnv``: the core in the view of ``belief``.

    Args:
        scenario: A scenario file, a :class:`~hmapsearch.config.scenario.Scenario` or a
            :class:`~hmapsearch.sim.TrialSetup` (default: the paper's Table I).
        variant: The scenario's variant (default: its first; :data:`DEFAULT_VARIANT` of
            Table I without a scenario).
        window, belief, detection_bonus: See :class:`~hmapsearch.env.search.EnvConfig`.
        render_mode: ``None`` or ``"rgb_array"``.
    """
    config = EnvConfig(window=window, belief=belief, detection_bonus=detection_bonus)
    if scenario is None:
        from hmapsearch.runs.demo import paper_scenario

        scenario, variant = paper_scenario("table1"), variant or DEFAULT_VARIANT
    core = SearchCore(scenario, variant=variant, detection_bonus=config.detection_bonus,
                      render_mode=render_mode)
    return VIEWS[config.belief](core, window=config.window)


def raw_env(scenario: Any = None, **kwargs: Any) -> AECEnv:
    """:func:`parallel_env` as a PettingZoo ``AECEnv``, without wrappers."""
    return parallel_to_aec(parallel_env(scenario, **kwargs))


def env(scenario: Any = None, **kwargs: Any) -> AECEnv:
    """The search as a PettingZoo ``AECEnv`` (the arguments of :func:`parallel_env`), in
    PettingZoo's ``AssertOutOfBoundsWrapper`` and ``OrderEnforcingWrapper``."""
    aec = wrappers.AssertOutOfBoundsWrapper(raw_env(scenario, **kwargs))
    return wrappers.OrderEnforcingWrapper(aec)


def SearchEnv(scenario: Any = None, **kwargs: Any) -> ParallelEnv:
    """Deprecated (to be removed in the next release): :func:`parallel_env`, whose
    observation is ``{"observation": {"window", "position", "heading"}, "action_mask"}``."""
    warnings.warn("hmapsearch.env.SearchEnv is deprecated: use "
                  "hmapsearch.env.search_v0.parallel_env", DeprecationWarning, stacklevel=2)
    return parallel_env(scenario, **kwargs)
