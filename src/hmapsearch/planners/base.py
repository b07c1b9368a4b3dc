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

import contextlib
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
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
#: Set to ``1`` to let scenarios run the planner modules they name (as ``--allow-code`` does).
ALLOW_CODE_ENV = "HMAPSEARCH_ALLOW_CODE"
_ALLOW_CODE = [False]
_DOTTED = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


def allow_code(allowed: bool = True) -> None:
    """Let (or stop letting) scenarios import the planner modules they name, in this process.

    Code named in a scenario runs only with this consent, given by ``--allow-code`` on the
    command line, by ``HMAPSEARCH_ALLOW_CODE=1``, or by calling this function.
    """
    _ALLOW_CODE[0] = bool(allowed)


@contextlib.contextmanager
def consent(allowed: bool) -> Iterator[None]:
    """Within the block, the consent of :func:`allow_code` is given when ``allowed`` (as a task
    carries it to a worker process); afterwards it is what it was."""
    before = _ALLOW_CODE[0]
    _ALLOW_CODE[0] = before or bool(allowed)
    try:
        yield
    finally:
        _ALLOW_CODE[0] = before


def code_allowed() -> bool:
    """Whether scenarios may import the planner modules they name (see :func:`allow_code`)."""
    env = os.environ.get(ALLOW_CODE_ENV, "").strip().lower()
    return _ALLOW_CODE[0] or env in ("1", "true", "yes")


def module_file(module: str, base_dir: str = ".") -> Path | None:
    """The file a ``planner.module`` names, found without running anything (``None`` when a
    dotted name is not found, or has no file)."""
    import sys
    from importlib.machinery import PathFinder

    if module.endswith(".py"):
        return (Path(base_dir) / module).resolve()
    if module in sys.modules:
        f = getattr(sys.modules[module], "__file__", None)
        return Path(f) if f else None
    path, spec, parts = None, None, module.split(".")
    for i in range(len(parts)):
        spec = PathFinder.find_spec(".".join(parts[: i + 1]), path)
        if spec is None:
            return None
        path = spec.submodule_search_locations
    return Path(spec.origin) if spec is not None and spec.has_location and spec.origin else None


def import_planners(module: str, base_dir: str = ".") -> object:
    """Import a module (dotted name) or a ``.py`` file that registers planners; once each.

    Importing runs the module's code, so it happens only with the user's consent
    (:func:`code_allowed`); otherwise the refusal names the file.

    Raises:
        HmapsearchError: no consent, or the module cannot be imported (the message names it
            and why), or it calls ``sys.exit`` while being imported.
    """
    import importlib
    import importlib.util

    is_file = module.endswith(".py")
    if not is_file and not _DOTTED.fullmatch(module):
        raise HmapsearchError(f"planner.module must be a dotted module name or a .py file, got "
                              f"{module!r}")
    where = module_file(module, base_dir)
    if not code_allowed():
        raise HmapsearchError(
            f"planner.module {module!r} names Python code "
            f"({str(where) if where is not None else 'a module on the import path'}); a scenario "
            f"runs it only if you say so: pass --allow-code, or set {ALLOW_CODE_ENV}=1, if you "
            "trust that file")
    key = str(where) if is_file else module
    if key in _IMPORTED:
        return _IMPORTED[key]
    try:
        if is_file:
            path = Path(key)
            if not path.is_file():
                raise HmapsearchError(f"planner.module {module!r}: no such file {str(path)!r}")
            spec = importlib.util.spec_from_file_location(f"hmapsearch_user_{path.stem}", path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)  # type: ignore[union-attr]
        else:
            mod = importlib.import_module(module)
    except HmapsearchError:
        raise
    except SystemExit as exc:
        raise HmapsearchError(f"planner.module {module!r} called sys.exit({exc.code!r}) while "
                              "being imported") from None
    except Exception as exc:
        raise HmapsearchError(f"planner.module {module!r}: cannot import: "
                              f"{type(exc).__name__}: {exc}") from None
    _IMPORTED[key] = mod
    return mod


def planner_names() -> list[str]:
    """The names of the registered planners."""
    from hmapsearch import planners  # noqa: F401  (registers the built-ins)

    return sorted(_REGISTRY)


def is_builtin(name: str) -> bool:
    """Whether ``name`` is one of the planners that come with hmapsearch."""
    planner_names()
    cls = _REGISTRY.get(name)
    return cls is not None and cls.__module__.startswith("hmapsearch.")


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
