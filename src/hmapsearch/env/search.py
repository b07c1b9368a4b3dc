"""The core of the search environment, a PettingZoo ``ParallelEnv``: :class:`SearchCore`.

The belief views over it (the agents' windows of the density or of the search map) are
wrappers (:mod:`hmapsearch.env.views`); :mod:`hmapsearch.env.search_v0` composes them into the
environment PettingZoo users make (``env()``, ``parallel_env()``, ``raw_env()``).

Agents are the converging UAVs, named ``uav_<v>`` after their vehicle index ``v`` (the column
of ``TrialResult.paths``); the drive-search vehicles, the density model and the true target
run inside the environment on the trial's own compiled step (:mod:`hmapsearch.env.kernels`).

One ``step(actions)`` ends step ``k`` with the actions as the converging vehicles' turns and
runs step ``k + 1`` up to where the next turns are needed (its looks, the detection, the
density update, the clock, the drive-search vehicles' plans): the Python engine's step, cut
where its planner is asked. Episode ``i`` after ``reset(seed=s)`` is trial
``trial_seed(s, i)`` of :func:`hmapsearch.sim.run_trial`.
"""

from __future__ import annotations

import contextlib
import operator
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from hmapsearch.common import jitcache, usercode
from hmapsearch.common.validate import choice, integer, number
from hmapsearch.env import kernels as ek
from hmapsearch.env.beliefs import CommsDriver
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners.base import SimState
from hmapsearch.sim import Trial, TrialResult, TrialSetup, trial_seed

BELIEFS = ("density", "search")
_RUNNING, _DETECTED = ek.RUNNING, ek.DETECTED
RENDER_MODES = ("rgb_array",)


@dataclass(frozen=True, kw_only=True, slots=True)
class EnvConfig:
    """How the environment observes and rewards (the options of
    :func:`hmapsearch.env.search_v0.parallel_env`, checked).

    Attributes:
        window: Side of the egocentric observation window in cells (odd).
        belief: The window's first channel: ``density`` (the target density ``p``) or
            ``search`` (the search map of eq. 12, which a look resets and time refills).
        detection_bonus: Added to every agent's reward at the step of the first detection.
    """

    window: int = 11
    belief: str = "density"
    detection_bonus: float = 1.0

    def __post_init__(self) -> None:
        check_window(self.window)
        choice(self.belief, "env.belief", BELIEFS)
        number(self.detection_bonus, "env.detection_bonus")


def check_window(window: Any) -> int:
    """``window`` (a Python or NumPy integer) as the odd side of an observation window, else
    a one-line error."""
    if not isinstance(window, (bool, np.bool_)):
        with contextlib.suppress(TypeError):
            window = operator.index(window)
    integer(window, "env.window", lo=1, hi=1001)
    if window % 2 == 0:
        raise HmapsearchError(f"env.window must be odd, got {window!r}")
    return int(window)


def as_setup(scenario: Any, variant: str | None = None) -> TrialSetup:
    """A :class:`TrialSetup` from a setup, a :class:`~hmapsearch.config.scenario.Scenario` or the
    path of a scenario file (with its variant resolved)."""
    if isinstance(scenario, TrialSetup):
        if variant is not None:
            raise HmapsearchError(f"variant {variant!r}: a TrialSetup has its variant already")
        return scenario
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.catalog import resolve
    from hmapsearch.runs.runner import prepare

    if not isinstance(scenario, (str, Path)) and not hasattr(scenario, "resolve"):
        raise HmapsearchError(f"scenario must be a file, a shipped name, a Scenario or a "
                              f"TrialSetup, got {type(scenario).__name__}")
    if isinstance(scenario, (str, Path)):
        scenario = resolve(scenario)  # a file, else a shipped name (paper/table1)
    return build_setup(prepare(scenario, variant=variant))


def _index(value: Any, name: str) -> int:
    """A non-negative integer (Python or NumPy; not a bool), else a one-line error naming
    ``name``."""
    try:
        if isinstance(value, (bool, np.bool_)):
            raise TypeError
        x = operator.index(value)
    except TypeError:
        raise HmapsearchError(f"{name} must be an integer >= 0, got {value!r}") from None
    return integer(int(x), name, lo=0)


class SearchCore(ParallelEnv):
    """The search for a moving target as a multi-agent environment (PettingZoo Parallel API),
    without a belief view: the core that the views of :mod:`hmapsearch.env.views` wrap.

    Observation of each agent (a ``Dict``, the masked form of PettingZoo's own envs):

    - ``observation``: a ``Dict`` of ``position``, float32 ``(row / (ny - 1), col / (nx -
      1))``, and ``heading``, ``0..7`` (× 45°, counter-clockwise from ``+x1``); a view adds its
      ``window``.
    - ``action_mask``: int8 ``(7,)``, 1 where the action keeps the vehicle on the map.

    Action: ``Discrete(7)``, action ``a`` is the turn ``a - 3`` (× 45°; 3 = straight on) of
    :mod:`hmapsearch.vehicle`. An action whose move would leave the map is replaced by the
    admissible turn closest to it (ties to the smaller turn, then to the right); the info's
    ``turn`` and ``replaced`` say what was flown.

    Reward of an agent: ``Pd`` times the density mass in its footprint at the cells it has
    just moved to, before the looks update it — the model's probability that this look finds
    the target given that every earlier one missed (a cell several agents cover is shared
    between them) — plus ``detection_bonus`` for every agent at the first detection.

    With ``[comms]`` in the scenario each agent's belief is its own (the decentralised trial,
    :mod:`hmapsearch.env.beliefs`): a view's window is cut from it, and the reward and
    :meth:`state` read the central density of every look.

    Episodes end for all agents at once: *terminated* when the target is detected (with
    ``run.stop_on_detection``, the default), *truncated* at the scenario's horizon on its own
    clock (as in :func:`~hmapsearch.sim.run_trial`). The last infos carry the trial's record
    under ``"episode"``.

    Args:
        scenario: A scenario file, a :class:`~hmapsearch.config.scenario.Scenario`, or a
            :class:`~hmapsearch.sim.TrialSetup`.
        variant: The scenario's variant (default: its first).
        detection_bonus: See :class:`EnvConfig`.
        render_mode: ``None`` or ``"rgb_array"`` (the picture of the search's GIF frames).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "search_v0", "render_modes": list(RENDER_MODES), "render_fps": 10,
        "is_parallelizable": True}

    def __init__(self, scenario: Any, *, variant: str | None = None,
                 detection_bonus: float = 1.0, render_mode: str | None = None) -> None:
        self.detection_bonus = float(number(detection_bonus, "env.detection_bonus"))
        if render_mode is not None:
            choice(render_mode, "render_mode", RENDER_MODES)
        self.render_mode = render_mode
        self.setup = as_setup(scenario, variant)
        ids = np.flatnonzero(self.setup.converging).astype(np.int64)
        if ids.size == 0:
            raise HmapsearchError("vehicles.converging = 0: the environment's agents are the "
                                  "converging UAVs; give at least one")
        self._ids = ids
        self.possible_agents = [f"uav_{v}" for v in ids]
        self._vehicle = {a: int(v) for a, v in zip(self.possible_agents, ids, strict=True)}
        self._agent = {v: a for a, v in self._vehicle.items()}
        self.agents: list[str] = []
        h = self.setup.hmap
        self._hnorm = np.ascontiguousarray(h / h.max())
        self._build_spaces()
        self.root_seed = int(self.setup.scenario.run.seed)
        self.trial_index = -1
        self.episode = 0
        self._next = 0
        self._trial: Trial | None = None
        self._core = None
        self._comms: CommsDriver | None = None
        n = ids.size
        self._scratch = (np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), np.zeros(n))

    def _build_spaces(self) -> None:
        self._obs_spaces = {a: spaces.Dict({
            "observation": spaces.Dict({
                "position": spaces.Box(0.0, 1.0, (2,), dtype=np.float32),
                "heading": spaces.Discrete(8)}),
            "action_mask": spaces.MultiBinary(ek.NTURN),
        }) for a in self.possible_agents}
        self._act_spaces = {a: spaces.Discrete(ek.NTURN) for a in self.possible_agents}
        ny, nx = self.setup.hmap.shape
        low = np.zeros((ek.N_CHANNELS, ny, nx), dtype=np.float32)
        high = np.ones_like(low)
        high[2] = self.setup.n_vehicles
        self.state_space = spaces.Box(low, high, dtype=np.float32)

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Dict:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._act_spaces[agent]

    def vehicle_of(self, agent: str) -> int:
        """The vehicle index of ``agent``."""
        return self._vehicle[agent]

    def agent_of(self, vehicle: int) -> str:
        """The agent that flies vehicle ``vehicle`` (a converging one)."""
        try:
            return self._agent[operator.index(vehicle)]
        except (KeyError, TypeError):  # TypeError: not an integer (a class, a string, 1.5)
            raise HmapsearchError(f"vehicle {vehicle!r} is not a converging UAV; the agents fly "
                                  f"vehicles {sorted(self._agent)}") from None

    # ------------------------------------------------------------------ episodes
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start trial ``trial_seed(root, i)``: ``reset(seed=s)`` sets the root to ``s`` and
        ``i = 0``, a plain ``reset()`` takes the next ``i``, ``options={"trial": i}`` a given
        one (other option keys are ignored). The root defaults to the scenario's ``run.seed``,
        so episodes ``0..N-1`` are the trials ``mc`` runs."""
        if seed is not None:
            self.root_seed = _index(seed, "seed")
            self._next = 0
        index = self._next
        if options is not None and not isinstance(options, Mapping):
            raise HmapsearchError(f"options must be a dict such as {{'trial': 3}}, got "
                                  f"{options!r}")
        if options and "trial" in options:
            index = _index(options["trial"], "options['trial']")
        self.trial_index, self._next = index, index + 1
        with jitcache.announcing():  # the first reset compiles: it says so, on one line
            comms = self.setup.comms
            trial_class = Trial if comms is None else comms.trial_class
            self._trial = trial_class(self.setup, trial_seed(self.root_seed, index),
                                      engine="manual")
            P, S, trng, rng = self._trial.compiled_parts
            self._core = ek.new_core(P, S, trng, rng, self._ids, self._hnorm,
                                     self.detection_bonus)
            self._comms = None if comms is None else CommsDriver(
                self._trial, self._core, self._ids, self._hnorm, self.detection_bonus)
            self.episode += 1
            self.agents = list(self.possible_agents)
            bufs = self._buffers()
            try:
                status = (ek.env_begin(self._core, *bufs) if self._comms is None
                          else self._comms.begin(*bufs))
            except Exception as exc:
                usercode.own_model_raised(self.setup.model, exc)
                raise
            if not ek.env_step.signatures:  # the first step's kernel too, under the message
                from numba import typeof

                ek.env_step.compile(tuple(typeof(a) for a in (self._core, *self._scratch,
                                                              *bufs)))
        obs = self._observations(bufs)
        infos: dict[str, dict] = {a: {} for a in self.agents}
        if status != ek.RUNNING:  # found at the very first look
            self._end(status, infos)
        return obs, infos

    def step(self, actions: dict[str, int]):
        """Every live agent's action; returns observations, rewards, terminations,
        truncations and infos of the agents that acted."""
        if self._core is None:
            raise HmapsearchError("step() before reset(): call reset() first")
        if not self.agents:
            if actions:
                raise HmapsearchError("the episode is over: call reset() before step()")
            return {}, {}, {}, {}, {}
        acts, turns, rewards = self._scratch  # inputs and scalars only: never handed out
        self._read_actions(actions, acts)
        bufs = self._buffers()
        try:
            status = (ek.env_step(self._core, acts, turns, rewards, *bufs)
                      if self._comms is None else self._comms.step(acts, turns, rewards, *bufs))
        except Exception as exc:  # one line for a density model of the user's own
            usercode.own_model_raised(self.setup.model, exc)
            raise
        agents = self.agents
        obs = self._observations(bufs)
        rew = dict(zip(agents, rewards.tolist(), strict=True))
        done = status != _RUNNING
        term = dict.fromkeys(agents, status == _DETECTED)
        trunc = dict.fromkeys(agents, done and status != _DETECTED)
        infos = {a: {"turn": t, "replaced": t != w - 3}
                 for a, t, w in zip(agents, turns.tolist(), acts.tolist(), strict=True)}
        if done:
            self._end(status, infos)
        return obs, rew, term, trunc, infos

    def _end(self, status: int, infos: dict[str, dict]) -> None:
        record = self.result().record()  # raises ZeroMassError as run_trial does
        for info in infos.values():
            info["episode"] = dict(record)
        self.agents = []

    def _read_actions(self, actions: dict[str, int], out: np.ndarray) -> None:
        if not isinstance(actions, Mapping):
            raise HmapsearchError(f"actions must be a dict {{agent: action}} for each of "
                                  f"{self.agents}, got {actions!r}")
        unknown = [a for a in actions if a not in self.agents]
        if unknown:
            raise HmapsearchError(f"actions: {unknown!r} are not live agents; give one action "
                                  f"for each of {self.agents}")
        for i, a in enumerate(self.agents):
            if a not in actions:
                raise HmapsearchError(f"actions: no action for live agent {a!r}; give one for "
                                      f"each of {self.agents}")
            try:  # a bool is no turn (and would compile the step again for its type)
                x = None if isinstance(actions[a], (bool, np.bool_)) else operator.index(
                    actions[a])
            except TypeError:
                x = None
            if x is None or not 0 <= x < ek.NTURN:
                raise HmapsearchError(f"actions[{a!r}] must be an integer 0..6 (turn - 3), got "
                                      f"{actions[a]!r}")
            out[i] = x

    def _buffers(self) -> tuple[np.ndarray, ...]:
        n = self._ids.size  # new arrays every step: an observation handed out stays as it was
        return (np.empty((n, 2), dtype=np.float32), np.empty(n, dtype=np.int64),
                np.empty((n, ek.NTURN), dtype=np.int8))

    def _observations(self, bufs) -> dict[str, dict[str, Any]]:
        where, head, mask = bufs
        return {a: {"observation": {"position": where[i], "heading": head[i]},
                    "action_mask": mask[i]} for i, a in enumerate(self.possible_agents)}

    @property
    def core(self) -> ek.EnvCore:
        """The episode's compiled :class:`~hmapsearch.env.kernels.EnvCore` (for the views'
        kernels)."""
        if self._core is None:
            raise HmapsearchError("no episode yet: call reset() first")
        return self._core

    # ------------------------------------------------------------------ the trial
    @property
    def trial(self) -> Trial:
        """The episode's trial (read its views; the environment steps it)."""
        if self._trial is None:
            raise HmapsearchError("no episode yet: call reset() first")
        return self._trial

    @property
    def k(self) -> int:
        """The step whose turns the agents choose next."""
        return self.trial.k

    def sim_state(self) -> SimState:
        """What a Python planner would see now: the Python engine's own
        :meth:`~hmapsearch.sim.Trial.sim_state`, with the trial's generator."""
        return self.trial.sim_state()

    def result(self) -> TrialResult:
        """The episode's record so far (complete once the episode is over)."""
        return self.trial.result()

    def state(self) -> np.ndarray:
        """The whole map for a centralised critic: float32 ``(3, ny, nx)``: the density of
        :meth:`belief_map` (a view may put its own belief there), ``H / max H``, the number of
        vehicles on each cell."""
        t = self.trial
        belief = self.belief_map(search=False)
        occ = np.zeros(self._hnorm.shape, dtype=np.float32)
        np.add.at(occ, (t.positions[:, 0], t.positions[:, 1]), 1.0)
        with np.errstate(under="ignore"):  # tiny densities flush to zero in float32
            return np.stack([belief.astype(np.float32), self._hnorm.astype(np.float32), occ])

    def belief_map(self, search: bool = False) -> np.ndarray:
        """The whole map of the density (``search``: the search map) that every look made
        gives: the trial's, or with ``[comms]`` the central one
        (:mod:`hmapsearch.env.beliefs`); read-only."""
        if self._comms is not None:
            return self._comms.belief_map(search)
        return self.trial.search_map if search else self.trial.density

    def fill_windows(self, search: bool, half: int, win: np.ndarray) -> None:
        """Every agent's ``(3, w, w)`` window into ``win[a]`` (agent ``a`` of
        :attr:`possible_agents`): of the trial's belief, or with ``[comms]`` of its own."""
        if self._comms is not None:
            self._comms.windows(search, half, win)
        else:
            ek.observe_window(self.core, search, half, win)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """The search's GIF frame (:func:`hmapsearch.viz.plot.search_animation`) at this step, as
        an RGB array: the density the agents observe (after this step's looks, on its own log
        scale), the vehicles by mode, the target, and the detection once it happened."""
        if self.render_mode is None:
            from gymnasium import logger

            logger.warn("render() without a render_mode: create the environment with "
                        "render_mode='rgb_array'")
            return None
        from hmapsearch.viz import plot

        t = self.trial
        res = t.result()
        ended_found = t.done and res.found and self.setup.stop_on_detection
        detection = (res.k_detect, tuple(t.target)) if ended_found else None
        fig, update = plot.search_animation(self.setup.hmap_obj, [self.belief_map()],
                                            t.positions[None], t.target[None], steps=[t.k],
                                            modes=self.setup.modes, detection=detection)
        update(0)
        img = plot.canvas_rgb(fig)
        plot.pyplot().close(fig)
        return img

    def close(self) -> None:
        """Nothing to release (every render closes its figure)."""
