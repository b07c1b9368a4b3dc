"""The reinforcement learning environment: agent-steps per second on the paper's Table I, one
core, beside ``run_trial``'s steps per second on the same setup."""

from __future__ import annotations

import statistics
import time

import numpy as np

from bench_sim import time_trials
from common import header
from hmapsearch.runs.demo import paper_scenario


def env_rate(env, steps: int, policy=None) -> float:
    """Agent-steps per second over ``steps`` environment steps, episodes following each other
    (uniform random actions drawn beforehand, or ``policy``)."""
    acts = np.random.default_rng(0).integers(0, 7, size=(steps, len(env.possible_agents)))
    obs, _ = env.reset(seed=0)
    agent_steps = 0
    t0 = time.perf_counter()
    for s in range(steps):
        if not env.agents:
            obs, _ = env.reset()
        if policy is None:
            actions = {a: acts[s, i] for i, a in enumerate(env.agents)}
        else:
            actions = policy.act(env, obs)
        agent_steps += len(actions)
        obs, *_ = env.step(actions)
    return agent_steps / (time.perf_counter() - t0)


def main() -> None:
    try:
        from hmapsearch.env import baseline, search_v0
    except ImportError:  # pragma: no cover - the rl extra is missing
        print("\n## RL environment: skipped (pip install 'hmapsearch[rl]')")
        return
    header("RL environment (hmapsearch.env.search_v0.parallel_env), one core, after warm-up; "
           "median of 5")
    print(f"{'scenario':<16} {'agents':>6} {'what':<32} {'rate':>12}")
    for variant in ("ppp/1", "ppp/3"):
        env = search_v0.parallel_env(paper_scenario("table1"), variant=variant)
        n = len(env.possible_agents)
        name = f"table1 {variant}"
        env_rate(env, 500)  # warm-up: load the compiled kernels
        rate = statistics.median(env_rate(env, 20_000) for _ in range(5))
        print(f"{name:<16} {n:>6} {'env, random actions':<32} {rate:>12,.0f} agent-steps/s")
        rate = statistics.median(env_rate(env.unwrapped, 20_000) for _ in range(5))
        print(f"{name:<16} {n:>6} {'core without its view, random':<32} {rate:>12,.0f} "
              "agent-steps/s")
        ppp = baseline("ppp", lookahead=3, map="search")
        rate = statistics.median(env_rate(env, 5_000, ppp) for _ in range(3))
        print(f"{name:<16} {n:>6} {'env + PPP policy (Python)':<32} {rate:>12,.0f} agent-steps/s")
        for engine, trials in (("compiled", 100), ("python", 10)):
            _, steps = time_trials(env.setup, engine, trials)
            print(f"{name:<16} {n:>6} {'run_trial, engine ' + engine:<32} {steps:>12,.0f} steps/s")
        env.close()
    comms_rate(search_v0)


def comms_rate(search_v0) -> None:
    """The environment with ``[comms]`` (each agent on its own belief, the decentralised
    trial in Python) beside the same scenario with one shared belief."""
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.catalog import shipped
    from hmapsearch.runs.runner import prepare

    variant = "range=4,loss=0.3,latency=0/3"
    sc = prepare(shipped("comms/table1"), variant=variant)
    for what, setup in (("env, one shared belief", build_setup(sc.override(
            {"comms.enabled": False}))), ("env, a belief per agent", build_setup(sc))):
        env = search_v0.parallel_env(setup)
        env_rate(env, 200)  # warm-up
        rate = statistics.median(env_rate(env, 3_000) for _ in range(3))
        print(f"{'comms/table1':<16} {len(env.possible_agents):>6} {what:<32} {rate:>12,.0f} "
              "agent-steps/s")
    print(f"(comms/table1 variant {variant}, uniform random actions)")


if __name__ == "__main__":
    main()
