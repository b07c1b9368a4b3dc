"""Train a search policy with Stable-Baselines3, and compare it with PPP and random

A policy learned with `MaskablePPO` (Stable-Baselines3's contrib package: PPO that never samples
an action the mask forbids) on the single-agent environment of the paper's Table I with one
converging UAV (`hmapsearch.env.search_v0`), for a few minutes on one CPU core, then evaluated
on the same N = 200 episodes as the PPP planner and a uniform random policy over the admissible
actions: P (found within the horizon) and T (steps to detection) as `hmapsearch mc` reports
them. Run it with `make tutorials` (the `tutorials` extra: PyTorch and Stable-Baselines3); it
is not part of `make test` or `make docs`, which show the page it wrote.
"""

# %%
# The environment: one converging UAV on Table I's roads (the drive-search UAVs, the density
# and the true target run inside it). A learned policy reads only its observation: the window
# of the density, the map and the other vehicles around it, its position and heading. Stable-
# Baselines3 takes a flat vector, so the window, the position and the heading (one-hot) are
# concatenated; the action mask goes to MaskablePPO through `action_masks()`.
import os
import time

import gymnasium
import numpy as np
import torch

from hmapsearch.env import Policy, baseline, search_v0, summarise_episodes
from hmapsearch.env.single import SingleAgentSearchEnv

torch.set_num_threads(1)
VARIANT, WINDOW = "ppp/1", 11  # no scenario given: the paper's Table I
TRAIN_SECONDS = float(os.environ.get("RL_TRAIN_SECONDS", "300"))  # a few minutes on one core
EPISODES = int(os.environ.get("RL_EPISODES", "200"))


def flatten(obs: dict) -> np.ndarray:
    o = obs["observation"]
    return np.concatenate([o["window"].ravel(), o["position"],
                           np.eye(8, dtype=np.float32)[int(o["heading"])]]).astype(np.float32)


class Flat(gymnasium.Wrapper):
    """The single-agent env with a flat observation and ``action_masks()``."""

    def __init__(self, env: gymnasium.Env) -> None:
        super().__init__(env)
        n = flatten(env.observation_space.sample()).size
        self.observation_space = gymnasium.spaces.Box(-1.0, np.inf, (n,), dtype=np.float32)
        self._mask = np.ones(env.action_space.n, dtype=bool)

    def _seen(self, obs: dict) -> np.ndarray:
        self._mask = obs["action_mask"].astype(bool)
        return flatten(obs)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._seen(obs), info

    def step(self, action):
        obs, reward, term, trunc, info = self.env.step(int(action))
        return self._seen(obs), float(reward), term, trunc, info

    def action_masks(self) -> np.ndarray:
        return self._mask


train_env = Flat(SingleAgentSearchEnv(None, variant=VARIANT, window=WINDOW))
print("observation:", train_env.observation_space.shape, "actions:", train_env.action_space.n)

# %%
# Training speed first: a short run tells how many environment steps a few minutes buy on this
# machine. Training uses episodes from root seed 1 (`reset(seed=1)`, then the next trials); the
# evaluation below uses the scenario's own seed (2004), so no evaluation episode was trained on.
from sb3_contrib import MaskablePPO  # noqa: E402

model = MaskablePPO("MlpPolicy", train_env, n_steps=1024, batch_size=256, n_epochs=4,
                    learning_rate=3e-4, gamma=0.99, ent_coef=0.01, seed=1, device="cpu",
                    policy_kwargs={"net_arch": [128, 128]}, verbose=0)
train_env.reset(seed=1)
t0 = time.perf_counter()
model.learn(total_timesteps=4096, reset_num_timesteps=False)
rate = 4096 / (time.perf_counter() - t0)
steps = max(4096, int(rate * TRAIN_SECONDS) // 1024 * 1024)
print(f"training speed: {rate:.0f} env steps/s on one core; {TRAIN_SECONDS:.0f} s buy "
      f"about {steps} steps")

# %%
# Train for the rest of the budget (the steps above, measured, not fixed).
t0 = time.perf_counter()
model.learn(total_timesteps=steps - 4096, reset_num_timesteps=False)
trained_s = time.perf_counter() - t0
print(f"trained {model.num_timesteps} env steps in {trained_s:.0f} s of training after the "
      "speed test")


# %%
# Evaluation: the trained policy (greedy: the most likely admissible action), PPP and a
# uniform random policy over the admissible actions, each on episodes 0..N-1 of the scenario's
# seed, i.e. the trials `hmapsearch mc scenarios/paper/table1.toml --variant ppp/1` runs.
class Trained(Policy):
    name = "maskable-ppo"

    def act(self, env, observations):
        out = {}
        for agent in env.agents:
            action, _ = model.predict(flatten(observations[agent]), deterministic=True,
                                      action_masks=observations[agent]["action_mask"].astype(bool))
            out[agent] = int(action)
        return out


class MaskedRandom(Policy):
    name = "random"

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, env, observations):
        return {a: int(self.rng.choice(np.flatnonzero(observations[a]["action_mask"])))
                for a in env.agents}


env = search_v0.parallel_env(None, variant=VARIANT, window=WINDOW)
rows = []
for policy in (Trained(), baseline("ppp"), MaskedRandom(seed=0)):
    s = summarise_episodes(env, policy, EPISODES)
    rows.append((policy.name, s))
print("| policy | P (95 % CI) | mean T (95 % CI) | median T | episodes |")
print("|---|---|---|---|---|")
for name, s in rows:
    lo, hi = s.P_ci95
    t = "—" if s.T_mean is None else f"{s.T_mean:.1f} ({s.T_ci95[0]:.1f}-{s.T_ci95[1]:.1f})"
    median = "—" if s.T_median is None else f"{s.T_median:.0f}"
    print(f"| {name} | {100 * s.P:.0f} % ({100 * lo:.0f}-{100 * hi:.0f} %) | {t} | {median} | "
          f"{s.trials} |")
