"""The environment with ``[comms]``: each agent observes its own belief.

With a ``[comms]`` table the episode is the decentralised trial of :mod:`hmapsearch.comms`
(:class:`~hmapsearch.comms.engine.CommsTrial`, stepped with engine ``manual``): every vehicle
keeps its own density and search map, made of its own looks and of those the channel
delivered to it. :class:`CommsDriver` runs that trial where :mod:`hmapsearch.env.kernels` runs
the shared one, cut at the same place (the converging vehicles' turns):

- an agent's window (:mod:`hmapsearch.env.views`) is cut from *its* belief, and its channel 2
  marks where the agent believes the other vehicles stand (the *present* the decentralised
  planner blocks: the cell each other vehicle last sent, moved along the path it sent by the
  message's age, and nothing once the age passes the path's end);
- an agent's message of a step carries, as its planned path, the cell its action leads to;
- the reward and ``state()`` read the *central* density, the one every look made gives (a
  :class:`~hmapsearch.comms.belief.Belief` fed every look on time): the reward stays the
  model's probability that a look finds the target given that every earlier look missed, so a
  look where an unheard teammate has just looked earns little.

With ``range = inf``, ``loss = 0``, ``latency = 0`` and ``period = 1`` every belief is the
central one, which is the shared loop's, and the episode is the one without ``[comms]``, to
the last bit (a test).
"""

from __future__ import annotations

import numpy as np

from hmapsearch.comms.belief import Belief
from hmapsearch.comms.engine import CommsTrial
from hmapsearch.density.model import stepper_of
from hmapsearch.env import kernels as ek
from hmapsearch.sim import steps as st


class CommsDriver:
    """Steps one episode's :class:`CommsTrial` for the environment (the Python counterpart of
    :func:`~hmapsearch.env.kernels.env_begin` and :func:`~hmapsearch.env.kernels.env_step`).

    Args:
        trial: The episode's trial (engine ``manual``).
        core: Its :class:`~hmapsearch.env.kernels.EnvCore` (for the compiled turns).
        agents: The agents' vehicles, in the agents' order.
        hnorm: ``H / max H``.
        bonus: The detection bonus.
    """

    def __init__(self, trial: CommsTrial, core: ek.EnvCore, agents: np.ndarray,
                 hnorm: np.ndarray, bonus: float) -> None:
        self.trial = trial
        self.core = core
        P, S, _, rng = trial.compiled_parts
        self._P, self._S = P, S
        self._agents, self._hnorm, self._bonus = agents, hnorm, bonus
        self._count = np.zeros(hnorm.shape, dtype=np.int64)
        self.central = Belief(P, stepper_of(type(P.density)), density=True, window=0, rng=rng)
        self._sent: list | None = None

    def _run_to_turns(self) -> None:
        """Step :attr:`k` up to the agents' turns, and the central belief with it."""
        t = self.trial
        k = t.k
        self._sent = t.hear_and_drive()
        looks = t.looks_log.get(k)
        if looks is not None and self.central.k == k:  # every look of the step, on time
            for v, cells, mobile in looks:
                self.central.add(v, k, cells, mobile)
            self.central.advance()

    def begin(self, where, head, mask) -> int:
        """Step 0 up to the agents' turns (the episode's first observation)."""
        self._run_to_turns()
        ek.observe(self._S, self._agents, where, head, mask)
        return ek.status(self._P, self._S)

    def step(self, actions, turns, rewards, where, head, mask) -> int:
        """One agent step, as :func:`~hmapsearch.env.kernels.env_step` (the reward on the
        central density)."""
        P, S, ag = self._P, self._S, self._agents
        if not ek.take_turns(self.core, actions, turns):
            return ek.status(P, S)
        if self._sent is not None:  # an agent's plan: the cell its action leads to
            for v in ag.tolist():
                if self._sent[v] is not None:
                    self._sent[v].path = S.pos[v][None].copy()
        ek.share_rewards(self.central.p, S.pos, ag, P.sensing.r, P.sensing.pd, self._count,
                         rewards)
        before = S.counters[st.FOUND]
        self._run_to_turns()
        if S.counters[st.FOUND] and not before:
            rewards += self._bonus
        ek.observe(S, ag, where, head, mask)
        return ek.status(P, S)

    def belief_map(self, search: bool) -> np.ndarray:
        """The central density (or search map), read-only."""
        out = (self.central.msm if search else self.central.p).view()
        out.flags.writeable = False
        return out

    def windows(self, search: bool, half: int, win: np.ndarray) -> None:
        """Each agent's window of its own belief (``win[a]``, agent ``a`` in vehicle order)."""
        hn, pos = self._hnorm, self._S.pos
        for a, v in enumerate(self._agents.tolist()):
            b = self.trial.beliefs[v]
            ek.window_at(b.msm if search else b.p, hn, pos[v, 0], pos[v, 1],
                         self.trial.present_of(v), -1, half, win[a])
