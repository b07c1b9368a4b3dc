"""The channel between the vehicles: who hears a message, and when.

Every ``period`` steps each vehicle broadcasts one :class:`Message`: its cell, its looks since
its last message and (filled in when it has planned, within the same step) the path it plans.
A link from vehicle ``a`` to ``b`` is up for that message when their cells lie within the range
and a uniform draw is at least ``loss``. Without relaying the sender's neighbours hear it; with
relaying everyone the sender reaches over links that are up (breadth first, each hop its own
draw). A message is heard ``latency`` steps after it was sent, however many hops it took.

The draws: one ``(m, m, m)`` block of uniforms from the channel's own stream per broadcast step
(sender × from × to), drawn whatever the geometry, so the stream's use depends on the step
count alone and the other streams of the trial (target, sensors, planners) never shift.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass(eq=False)
class Message:
    """One broadcast.

    Attributes:
        sender: The vehicle.
        k: The step it was sent at.
        cell: The sender's ``(row, col)`` at ``k``.
        looks: ``(step, cells (n, 2), mobile)`` of each of the sender's looks since its last
            message (``mobile``: a look without a find of the mobile target; else it only
            clears the static prior).
        path: The cells the sender plans for steps ``k + 1 ..`` (``None`` until it has planned;
            empty when it holds its course on an empty map).
    """

    sender: int
    k: int
    cell: tuple[int, int]
    looks: list[tuple[int, np.ndarray, bool]]
    path: np.ndarray | None = None


@dataclass
class Channel:
    """The links and the messages in flight of one trial."""

    m: int
    reach: float
    sx: float
    sy: float
    loss: float
    latency: int
    period: int
    relay: bool
    rng: np.random.Generator
    queue: dict[int, list[tuple[Message, tuple[int, ...]]]] = field(default_factory=dict)
    #: ``(k, sender, receivers)`` of every message sent (what the tests read).
    log: list[tuple[int, int, tuple[int, ...]]] = field(default_factory=list)

    def due(self, k: int) -> bool:
        """Whether the vehicles broadcast at step ``k``."""
        return k % self.period == 0

    def _links(self, pos: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``(m, m, m)`` bool: for the message of sender ``s``, ``a`` hears ``b`` directly
        (``u`` the step's draws, sender x from x to)."""
        d = np.hypot((pos[:, None, 1] - pos[None, :, 1]) * self.sx,
                     (pos[:, None, 0] - pos[None, :, 0]) * self.sy)
        near = d <= self.reach
        np.fill_diagonal(near, False)
        return near[None, :, :] & (u >= self.loss)

    def _receivers(self, s: int, up: np.ndarray) -> tuple[int, ...]:
        if not self.relay:
            return tuple(int(b) for b in np.flatnonzero(up[s]))
        seen = {s}
        todo = deque([s])
        while todo:
            a = todo.popleft()
            for b in np.flatnonzero(up[a]):
                if int(b) not in seen:
                    seen.add(int(b))
                    todo.append(int(b))
        return tuple(sorted(seen - {s}))

    def send(self, k: int, pos: np.ndarray, messages: list[Message]) -> None:
        """The broadcasts of step ``k`` (one per vehicle, by sender), positions ``pos``."""
        up = self._links(pos, self.rng.random((self.m, self.m, self.m)))
        for msg in messages:
            who = self._receivers(msg.sender, up[msg.sender])
            self.log.append((k, msg.sender, who))
            if who:
                self.queue.setdefault(k + self.latency, []).append((msg, who))

    def arrivals(self, k: int) -> list[tuple[Message, tuple[int, ...]]]:
        """The messages heard at step ``k`` and who hears each (taken off the queue)."""
        return self.queue.pop(k, [])
