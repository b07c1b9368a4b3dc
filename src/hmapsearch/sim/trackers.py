"""Trackers: observers of a trial, called live between steps (py-pde's trackers, Mesa's
DataCollector). Give them to :func:`hmapsearch.sim.run_trial` or :class:`hmapsearch.sim.Trial`.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class Tracker:
    """Observes a trial, in the manner of py-pde's trackers and Mesa's DataCollector.

    Trackers are called live, in step order, the same whichever engine runs the trial:
    :meth:`start`, then :meth:`step` at the start of every step ``k`` (with the density ``p(k)``
    at the steps listed in ``density_steps`` — every step when it is ``None`` — else ``None``),
    :meth:`detection` right after the step of the first detection, and :meth:`finish`. A
    :meth:`step` that returns ``True`` stops the trial there (``TrialResult.stopped``).

    Attributes:
        density_steps: The steps at which the tracker wants the density.
    """

    density_steps: tuple[int, ...] | None = ()

    def start(self, setup: Any) -> None:
        """Before the first step."""

    def step(self, k: int, positions: np.ndarray, target: np.ndarray,
             density: np.ndarray | None) -> bool | None:
        """Step ``k``: vehicle cells ``(m, 2)``, target world ``(x, y)``, density or ``None``
        (read-only views: copy what you keep). Return ``True`` to stop the trial."""

    def detection(self, k: int, target: np.ndarray) -> None:
        """The target was first detected at step ``k``, at world ``target``."""

    def finish(self, result: Any) -> None:
        """After the last step."""


class PathTracker(Tracker):
    """Vehicle cells and target positions at every step (``paths``, ``target_path``)."""

    def start(self, setup: Any) -> None:
        self._p: list[np.ndarray] = []
        self._t: list[np.ndarray] = []

    def step(self, k, positions, target, density) -> None:
        self._p.append(positions.copy())
        self._t.append(target.copy())

    def finish(self, result: Any) -> None:
        self.paths = np.array(self._p, dtype=np.int64)
        self.target_path = np.array(self._t, dtype=np.float64)


class DensityTracker(Tracker):
    """The density at the given steps (``snapshots``: step -> array)."""

    def __init__(self, steps) -> None:
        self.density_steps = tuple(sorted({int(s) for s in steps}))
        self.snapshots: dict[int, np.ndarray] = {}

    def start(self, setup: Any) -> None:
        self.snapshots = {}

    def step(self, k, positions, target, density) -> None:
        if density is not None:
            self.snapshots[k] = density.copy()


class WeightTracker(Tracker):
    """A mixture density's component weights at the start of every step (``weights``:
    ``(steps, components)``), read by ``read()`` (``None`` for another model: no weights)."""

    def __init__(self, read) -> None:
        self._read = read
        self.weights: np.ndarray | None = None

    def start(self, setup: Any) -> None:
        self._w: list[np.ndarray] = []

    def step(self, k, positions, target, density) -> None:
        w = self._read()
        if w is not None:
            self._w.append(np.asarray(w, dtype=np.float64))

    def finish(self, result: Any) -> None:
        self.weights = np.array(self._w) if self._w else None


class DetectionTracker(Tracker):
    """The detection event: its step, the target's position and the vehicles' cells then."""

    def start(self, setup: Any) -> None:
        self.k: int | None = None
        self.position: np.ndarray | None = None
        self.vehicles: np.ndarray | None = None
        self._last: np.ndarray | None = None

    def step(self, k, positions, target, density) -> None:
        self._last = positions.copy()  # detection() follows the step it happened in

    def detection(self, k, target) -> None:
        self.k, self.position, self.vehicles = k, target.copy(), self._last

