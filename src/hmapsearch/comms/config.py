"""The ``[comms]`` section: the channel between the vehicles (SPEC §6: "limited communication,
each vehicle its own map")."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hmapsearch.common.validate import boolean, integer, number
from hmapsearch.errors import HmapsearchError

#: The most steps of latency, period and history (each a copy of a vehicle's belief).
MAX_STEPS = 1000


def _range(value, name: str, *, default_inf: bool) -> float | None:
    if value is None and not default_inf:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value == math.inf:
        return math.inf
    return number(value, name, lo=0, lo_open=True)


@dataclass(frozen=True, kw_only=True, slots=True)
class CommsConfig:
    """The channel. Without a ``[comms]`` table (``enabled`` false) every vehicle reads one
    shared density and search map, as in the paper.

    Attributes:
        enabled: Each vehicle keeps its own belief and hears the others over this channel.
            A ``[comms]`` table in the file, or a ``comms.*`` key a variant sets, turns it on.
        range: The most distance, in cells (centre to centre), over which two vehicles hear
            each other; ``inf``: everywhere (the paper's).
        range_m: The same in the map's world units (metres on a GIS map) instead of cells.
        loss: The probability that a message is lost on a link (each link, each message).
        latency: Steps between a message being sent and being heard (0: within the step).
        period: Steps between a vehicle's broadcasts (1: every step).
        relay: Messages are passed on over the team's connectivity graph of that step (each
            hop its own loss draw, the latency counted once).
        history: Steps of belief each vehicle keeps to merge looks that arrive late exactly
            (``None``: ``latency + period``, every look that can arrive); a look older than that
            is applied when it arrives (an approximation).
    """

    enabled: bool = False
    range: float = math.inf
    range_m: float | None = None
    loss: float = 0.0
    latency: int = 0
    period: int = 1
    relay: bool = False
    history: int | None = None

    def __post_init__(self) -> None:
        boolean(self.enabled, "comms.enabled")
        object.__setattr__(self, "range", _range(self.range, "comms.range", default_inf=True))
        object.__setattr__(self, "range_m", _range(self.range_m, "comms.range_m",
                                                   default_inf=False))
        if self.range_m is not None and self.range != math.inf:
            raise HmapsearchError("comms.range and comms.range_m both give the range: give one "
                                  "of them")
        number(self.loss, "comms.loss", lo=0, hi=1)
        integer(self.latency, "comms.latency", lo=0, hi=MAX_STEPS)
        integer(self.period, "comms.period", lo=1, hi=MAX_STEPS)
        boolean(self.relay, "comms.relay")
        if self.history is not None:
            integer(self.history, "comms.history", lo=0, hi=MAX_STEPS)

    @property
    def window(self) -> int:
        """Steps of belief kept (``history``, or ``latency + period``)."""
        return self.latency + self.period if self.history is None else self.history

    def belief_cell_bytes(self, count: int, converging: int) -> int:
        """Bytes per map cell of the vehicles' own beliefs once every one has diverged (the
        most; while beliefs agree they are shared): a converging vehicle's static prior, two
        density buffers, search map and a density and search map per kept step, a drive-search
        vehicle's static prior; 0 without ``[comms]``."""
        if not self.enabled:
            return 0
        return 8 * (converging * (4 + 2 * self.window) + (count - converging))

    def range_cells(self, dx: float, dy: float) -> tuple[float, float, float]:
        """``(range, sx, sy)``: two cells hear each other when
        ``hypot(dcol * sx, drow * sy) <= range`` (cells, or world units for ``range_m``)."""
        if self.range_m is None:
            return self.range, 1.0, 1.0
        return self.range_m, float(dx), float(dy)
