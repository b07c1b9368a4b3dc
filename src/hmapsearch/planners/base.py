"""The planner interface and the registry of planners by name.

A planner sees the shared state of the search and returns a turn for each vehicle it controls
(the converging vehicles): ``plan(state) -> {vehicle_id: turn}``, the turn ``δ ∈ {-3..3}`` in
units of 45° (see :mod:`hmapsearch.vehicle`). Subclasses register themselves by name::

    class MyPlanner(Planner, name="mine"):
        def plan(self, state):
            return {v: 0 for v in state.controlled}

Built-in planners also have a compiled form (``compiled``, a :class:`PlannerKernel`, and
:meth:`Planner.kernel_params`; see :mod:`hmapsearch.planners.compiled`), which lets a whole
trial run in one compiled loop; a planner without one runs in the Python loop, step by step,
with the same results for the same seed. Only a class that declares ``compiled`` itself runs
compiled: a subclass of a built-in that does not runs in the Python loop, so an overridden
:meth:`Planner.plan` is always called.

To refuse a bad parameter (``[planner.params]`` reaches ``__init__``) or a state it cannot plan
on, raise :class:`hmapsearch.errors.HmapsearchError` with the field and the value: its message is
the user's one line as written. Anything else raised from the class (by ``__init__``,
:meth:`Planner.reset`, :meth:`Planner.plan`, :attr:`Planner.prediction_steps` or
:meth:`Planner.kernel_params`) is reported in one line too, naming the planner, the class, the
method and the exception, with exit code 2.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

_REGISTRY: dict[str, type[Planner]] = {}

#: A planner's compiled form: ``start(kp, P) -> ks`` and ``plan(kp, ks, P, S, rng, out)``,
#: compiled functions (:mod:`hmapsearch.planners.compiled`).
PlannerKernel = namedtuple("PlannerKernel", ["start", "plan"])


@dataclass(frozen=True, slots=True)
class SimState:
    """What a planner sees at step ``k`` (arrays are read-only views; do not keep them).

    Attributes:
        k: The step.
        density: The target density ``p(k+1)`` after this step's looks (normalised).
        search_map: The mobile-target search map of eq. 12, ``M ← M ⊙ Ms + p ⊙ Mv / c``: a
            look resets a cell, which then gathers density again step by step.
        hmap: The hospitability map ``H``.
        prior: The static-target search map ``Mp`` (eq. 12's static part).
        positions: ``(m, 2)`` vehicle cells ``(row, col)``.
        headings: ``(m,)`` headings ``0..7``.
        converging: ``(m,)`` bool, the vehicles in converging mode.
        controlled: The vehicle ids this planner must return a turn for.
        last_known: ``(row, col)`` of the last sighting.
        footprint: Sensor footprint side ``r``.
        rng: The trial's random generator: draw from it only, never from a global one.
        predicted: ``(n, ny, nx)``: the density predicted ``1 .. n`` steps ahead of
            ``density`` without looks (:func:`hmapsearch.density.model.predict`), for a planner
            whose :attr:`Planner.prediction_steps` is ``n > 0``; computed once per step, before
            the planner is asked.
    """

    k: int
    density: np.ndarray
    search_map: np.ndarray
    hmap: np.ndarray
    prior: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    converging: np.ndarray
    controlled: tuple[int, ...]
    last_known: tuple[int, int]
    footprint: int
    rng: np.random.Generator
    predicted: np.ndarray | None = None


class Planner:
    """Base class of the planners. Subclasses give ``name=`` to register.

    Attributes:
        name: The registry name.
        compiled: The compiled form (a :class:`PlannerKernel`), or ``None`` for a
            Python-only planner. Read through :func:`compiled_kind`, which honours it only on
            the class that declares it.
    """

    name: ClassVar[str] = ""
    compiled: ClassVar[PlannerKernel | None] = None

    def __init_subclass__(cls, name: str | None = None, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if name is not None:
            if name in _REGISTRY:
                raise ValueError(f"a planner named {name!r} is registered already")
            cls.name = name
            _REGISTRY[name] = cls

    @property
    def prediction_steps(self) -> int:
        """How many steps ahead the planner reads the predicted density
        (:attr:`SimState.predicted`); 0, the default, and the trial predicts nothing."""
        return 0

    def reset(self, setup: Any, rng: np.random.Generator) -> None:
        """Called once before a trial with its :class:`~hmapsearch.sim.TrialSetup`; override to
        precompute (for example goal lists)."""

    def plan(self, state: SimState) -> dict[int, int]:
        """The turn of each vehicle in ``state.controlled``."""
        raise NotImplementedError

    def kernel_params(self, setup: Any) -> tuple:
        """The compiled form's parameters for a :class:`~hmapsearch.sim.TrialSetup`: a named
        tuple of a class of this planner's own (compiled planners only)."""
        raise NotImplementedError(f"planner {self.name!r} has no compiled parameters")

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def compiled_kind(planner: Planner | type[Planner]) -> PlannerKernel | None:
    """The compiled form of ``planner`` (a planner or its class): declared by its own class,
    else ``None`` (the Python loop). A subclass of a built-in that does not declare
    ``compiled`` again inherits nothing, so its own :meth:`Planner.plan` runs."""
    cls = planner if isinstance(planner, type) else type(planner)
    return cls.__dict__.get("compiled")


def registered_planners() -> MappingProxyType[str, type[Planner]]:
    """The registered planner classes by name (read-only; built-ins are registered when
    :mod:`hmapsearch.planners` is imported)."""
    return MappingProxyType(_REGISTRY)
