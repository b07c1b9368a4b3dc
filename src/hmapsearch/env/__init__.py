"""The search as a multi-agent reinforcement learning benchmark (PettingZoo, Gymnasium).

Needs the optional ``rl`` extra (``pip install 'hmapsearch[rl]'``: pettingzoo, gymnasium);
``import hmapsearch`` and the rest of the package never import them.

- :mod:`hmapsearch.env.search_v0`: the environment as PettingZoo ships its own: ``env()``
  (AEC, in PettingZoo's usual wrappers), ``parallel_env()`` and ``raw_env()`` of any
  scenario, the converging UAVs as agents, on the trial's own compiled step; one core
  (:class:`SearchCore`) in a belief view (:data:`VIEWS`: the window of the density or of the
  search map);
- :class:`SingleAgentSearchEnv`: a Gymnasium ``Env`` of a scenario with one converging UAV,
  also registered as ``gymnasium.make("hmapsearch/Search-v0", scenario=..., variant=...)``
  (default: the paper's Table I, ``ppp/1``);
- :class:`PlannerPolicy` and :func:`baseline`: the planners (PPP, greedy, exhaustive, random)
  acting in the environment; :func:`evaluate` runs episodes and returns their records;
- ``SearchEnv``: deprecated, ``search_v0.parallel_env`` (removed in the next release).
"""

from __future__ import annotations

from hmapsearch.errors import HmapsearchError

RL_MODULES = ("pettingzoo", "gymnasium")


def require_rl(what: str = "hmapsearch.env") -> None:
    """Raise a one-line error naming the extra when PettingZoo or Gymnasium is missing."""
    import importlib

    missing = []
    for name in RL_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise HmapsearchError(f"{what} needs the rl extra ({', '.join(missing)} missing): "
                              "pip install 'hmapsearch[rl]'")


require_rl()

from hmapsearch.env import search_v0  # noqa: E402
from hmapsearch.env.policies import (  # noqa: E402
    BASELINES,
    PlannerPolicy,
    Policy,
    baseline,
    evaluate,
    summarise_episodes,
)
from hmapsearch.env.search import EnvConfig, SearchCore  # noqa: E402
from hmapsearch.env.search_v0 import SearchEnv  # noqa: E402
from hmapsearch.env.single import GYM_ID, SingleAgentSearchEnv, register  # noqa: E402
from hmapsearch.env.views import VIEWS, BeliefWindow, DensityWindow, SearchMapWindow  # noqa: E402

register()

__all__ = [
    "BASELINES",
    "GYM_ID",
    "VIEWS",
    "BeliefWindow",
    "DensityWindow",
    "EnvConfig",
    "PlannerPolicy",
    "Policy",
    "SearchCore",
    "SearchEnv",
    "SearchMapWindow",
    "SingleAgentSearchEnv",
    "baseline",
    "evaluate",
    "require_rl",
    "search_v0",
    "summarise_episodes",
]
