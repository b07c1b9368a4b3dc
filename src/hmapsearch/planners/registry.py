"""Planners by name: the built-ins, planners of your own from a module or a ``.py`` file, and
their parameters (validated once, by the planner class)."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

from hmapsearch.errors import HmapsearchError
from hmapsearch.planners.base import Planner, registered_planners
from hmapsearch.planners.beam import BeamPlanner
from hmapsearch.planners.lookahead import GreedyPlanner, PPPPlanner
from hmapsearch.planners.simple import ExhaustiveRoadPlanner, LawnmowerPlanner, RandomPlanner

BUILTIN = (PPPPlanner, GreedyPlanner, BeamPlanner, RandomPlanner, ExhaustiveRoadPlanner,
           LawnmowerPlanner)

_IMPORTED: dict[str, object] = {}


def import_planners(module: str, base_dir: str = ".") -> object:
    """Import a module (dotted name) or a ``.py`` file that registers planners; once each.

    Raises:
        HmapsearchError: the module cannot be imported (the message names it and why).
    """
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
    return sorted(registered_planners())


def planner_class(name: str) -> type[Planner] | None:
    """The registered class of ``name``, or ``None``."""
    return registered_planners().get(name)


def get_planner(name: str, **params: object) -> Planner:
    """A new planner by registry name, its parameters checked by its class.

    Raises:
        HmapsearchError: unknown name (the message lists the known ones), or bad parameters.
    """
    cls = planner_class(name)
    if cls is None:
        raise HmapsearchError(f"planner.name: unknown planner {name!r}; known: "
                              f"{', '.join(planner_names())}")
    try:
        return cls(**params)
    except TypeError as exc:
        raise HmapsearchError(f"planner {name!r}: {exc}") from None
