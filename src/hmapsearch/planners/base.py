"""The planner interface and the registry of planners by name.

A planner sees the shared state of the search and returns a turn for each vehicle it controls
(the converging vehicles): ``plan(state) -> {vehicle_id: turn}``, the turn ``δ ∈ {-3..3}`` in
units of 45° (see :mod:`hmapsearch.vehicle`). Subclasses register themselves by name::

    class MyPlanner(Planner, name="mine"):
        def plan(self, state):
            return {v: 0 for v in state.controlled}

Built-in planners also have a compiled form (``code``), which lets a whole trial run in one
compiled loop; a planner without one runs in the Python loop, step by step, with the same
results for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from hmapsearch.errors import HmapsearchError

if TYPE_CHECKING:
    from hmapsearch.sim import TrialSetup

_REGISTRY: dict[str, type[Planner]] = {}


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


class Planner:
    """Base class of the planners. Subclasses give ``name=`` to register.

    Attributes:
        name: The registry name.
        code: The compiled planner's number, or ``None`` for a Python-only planner.
    """

    name: ClassVar[str] = ""
    code: ClassVar[int | None] = None

    def __init_subclass__(cls, name: str | None = None, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if name is not None:
            if name in _REGISTRY:
                raise ValueError(f"a planner named {name!r} is registered already")
            cls.name = name
            _REGISTRY[name] = cls

    def reset(self, setup: TrialSetup, rng: np.random.Generator) -> None:
        """Called once before a trial; override to precompute (for example goal lists)."""

    def plan(self, state: SimState) -> dict[int, int]:
        """The turn of each vehicle in ``state.controlled``."""
        raise NotImplementedError

    def kernel_args(self, setup: TrialSetup) -> dict[str, object]:
        """Arrays and numbers the compiled trial loop needs (compiled planners only)."""
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


_IMPORTED: dict[str, object] = {}


def import_planners(module: str, base_dir: str = ".") -> object:
    """Import a module (dotted name) or a ``.py`` file that registers planners; once each.

    Raises:
        HmapsearchError: the module cannot be imported (the message names it and why).
    """
    import importlib
    import importlib.util
    from pathlib import Path

    is_file = module.endswith(".py")
    key = str((Path(base_dir) / module).resolve()) if is_file else module
    if key in _IMPORTED:
        return _IMPORTED[key]
    try:
        if is_file:
            path = Path(key)
            if not path.exists():
                raise HmapsearchError(f"planner.module {module!r}: no such file {str(path)!r}")
            spec = importlib.util.spec_from_file_location(f"hmapsearch_user_{path.stem}", path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)  # type: ignore[union-attr]
        else:
            mod = importlib.import_module(module)
    except HmapsearchError:
        raise
    except Exception as exc:
        raise HmapsearchError(f"planner.module {module!r}: cannot import: "
                              f"{type(exc).__name__}: {exc}") from None
    _IMPORTED[key] = mod
    return mod


def planner_names() -> list[str]:
    """The names of the registered planners."""
    from hmapsearch import planners  # noqa: F401  (registers the built-ins)

    return sorted(_REGISTRY)


def get_planner(name: str, **params: object) -> Planner:
    """A new planner by registry name.

    Raises:
        HmapsearchError: unknown name (the message lists the known ones), or bad parameters.
    """
    names = planner_names()
    if name not in _REGISTRY:
        raise HmapsearchError(f"planner.name: unknown planner {name!r}; known: {', '.join(names)}")
    try:
        return _REGISTRY[name](**params)
    except TypeError as exc:
        raise HmapsearchError(f"planner {name!r}: {exc}") from None
