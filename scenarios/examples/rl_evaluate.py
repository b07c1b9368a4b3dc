"""Evaluate a policy in the reinforcement learning environment over N episodes and print the
same T / P summary as ``hmapsearch mc`` (needs the rl extra: ``pip install 'hmapsearch[rl]'``).

    python scenarios/examples/rl_evaluate.py scenarios/paper/table1.toml --variant ppp/1 \\
        --policy ppp --episodes 50

``--policy`` is a planner acting as a policy (``ppp``, ``greedy``, ``exhaustive-road``,
``lawnmower``, ``random``; its parameters from the scenario's ``[planner]`` table), or
``masked-random``: uniform among the admissible actions of each observation, a policy that
reads only what a learned one would. Episode ``i`` is trial ``i`` of the scenario's seed, so a
planner's summary here is the one ``mc`` prints for it (apart from the wall time).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from hmapsearch.errors import HmapsearchError


def masked_random_policy(seed: int):
    """A policy of the observations alone: a uniform admissible action per agent."""
    from hmapsearch.env import Policy

    class MaskedRandom(Policy):
        name = "masked-random"

        def __init__(self) -> None:
            self.rng = np.random.default_rng(seed)

        def act(self, env, observations):
            out = {}
            for agent in env.agents:
                ok = np.flatnonzero(observations[agent]["action_mask"])
                out[agent] = int(self.rng.choice(ok))
            return out

    return MaskedRandom()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--variant", help="the variant (default: the first)")
    p.add_argument("--policy", default="ppp", help="a planner's name, or masked-random")
    p.add_argument("--episodes", type=int, default=50, help="episodes (50)")
    p.add_argument("--seed", type=int, help="root seed (default: the scenario's)")
    args = p.parse_args(argv)
    try:
        from hmapsearch.env import PlannerPolicy, search_v0, summarise_episodes
        from hmapsearch.experiments.experiment import ExperimentResult, format_table
        from hmapsearch.runs.runner import prepare

        planner = None if args.policy == "masked-random" else args.policy
        sc = prepare(args.scenario, variant=args.variant, planner=planner, seed=args.seed)
        env = search_v0.parallel_env(sc)
        policy = (masked_random_policy(sc.run.seed) if planner is None
                  else PlannerPolicy(sc.planner.make(sc.base_dir)))
        summary = summarise_episodes(env, policy, args.episodes)
    except HmapsearchError as exc:
        print(f"hmapsearch: error: {exc}", file=sys.stderr)
        return 2
    print(format_table(ExperimentResult(scenario=sc, variants=[summary])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
