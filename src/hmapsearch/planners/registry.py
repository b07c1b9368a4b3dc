"""Planners by name: the built-ins, planners of your own from a module or a ``.py`` file, and
their parameters (validated once, by the planner class)."""

from __future__ import annotations

import importlib
import importlib.util
import re
from pathlib import Path

from hmapsearch.common.consent import ALLOW_CODE_ENV, code_allowed
from hmapsearch.common.consent import allow_code as allow_code  # re-exported
from hmapsearch.common.consent import consent as consent  # re-exported
from hmapsearch.common.usercode import planner_error
from hmapsearch.common.validate import boolean, integer, number
from hmapsearch.errors import HmapsearchError
from hmapsearch.planners.base import Planner, registered_planners
from hmapsearch.planners.beam import BeamPlanner
from hmapsearch.planners.lookahead import GreedyPlanner, PPPPlanner
from hmapsearch.planners.simple import ExhaustiveRoadPlanner, LawnmowerPlanner, RandomPlanner

BUILTIN = (PPPPlanner, GreedyPlanner, BeamPlanner, RandomPlanner, ExhaustiveRoadPlanner,
           LawnmowerPlanner)

_IMPORTED: dict[str, object] = {}
_DOTTED = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")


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


def import_planners(module: str, base_dir: str = ".", key: str = "planner.module") -> object:
    """Import a module (dotted name) or a ``.py`` file that registers planners (or density
    models: ``key`` names the scenario key that gave it); once each.

    Importing runs the module's code, so it happens only with the user's consent
    (:func:`code_allowed`); otherwise the refusal names the file.

    Raises:
        HmapsearchError: no consent, or the module cannot be imported (the message names it
            and why), or it calls ``sys.exit`` while being imported.
    """
    is_file = module.endswith(".py")
    if not is_file and not _DOTTED.fullmatch(module):
        raise HmapsearchError(f"{key} must be a dotted module name or a .py file, got "
                              f"{module!r}")
    where = module_file(module, base_dir)
    if not code_allowed():
        raise HmapsearchError(
            f"{key} {module!r} names Python code "
            f"({str(where) if where is not None else 'a module on the import path'}); a scenario "
            f"runs it only if you say so: pass --allow-code, or set {ALLOW_CODE_ENV}=1, if you "
            "trust that file")
    done = str(where) if is_file else module
    if done in _IMPORTED:
        return _IMPORTED[done]
    try:
        if is_file:
            path = Path(done)
            if not path.is_file():
                raise HmapsearchError(f"{key} {module!r}: no such file {str(path)!r}")
            spec = importlib.util.spec_from_file_location(f"hmapsearch_user_{path.stem}", path)
            mod = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mod)  # type: ignore[union-attr]
        else:
            mod = importlib.import_module(module)
    except HmapsearchError:
        raise
    except SystemExit as exc:
        raise HmapsearchError(f"{key} {module!r} called sys.exit({exc.code!r}) while "
                              "being imported") from None
    except Exception as exc:
        raise HmapsearchError(f"{key} {module!r}: cannot import: "
                              f"{type(exc).__name__}: {exc}") from None
    _IMPORTED[done] = mod
    return mod


def planner_names() -> list[str]:
    """The names of the registered planners."""
    return sorted(registered_planners())


def is_builtin(name: str) -> bool:
    """Whether ``name`` is one of the planners that come with hmapsearch."""
    cls = planner_class(name)
    return cls is not None and cls.__module__.startswith("hmapsearch.")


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
    except HmapsearchError:
        raise
    except (Exception, SystemExit) as exc:  # the class's own refusal, whatever its type
        raise planner_error(cls, name, "__init__", exc, after=f" (with {params!r})") from None


def check_unused_fields(config, params) -> None:
    """The ``[planner]`` fields a planner class does not take (not in its signature's
    ``params``; a variant may switch to a planner that does) still hold values of their type,
    so that a typo's value is not silently ignored. The values a class takes are its own to
    check, with its own ranges."""
    if "lookahead" not in params:
        integer(config.lookahead, "planner.lookahead", lo=1)
    if "flat_tol" not in params:
        number(config.flat_tol, "planner.flat_tol", lo=0.0)
    if "map" not in params and not (isinstance(config.map, str) and config.map):
        raise HmapsearchError(f"planner.map must be a map's name, got {config.map!r}")
    if "time_indexed" not in params and config.time_indexed is not None:
        boolean(config.time_indexed, "planner.time_indexed")
    if "beam_width" not in params and config.beam_width is not None:
        integer(config.beam_width, "planner.beam_width", lo=1)


def check_module(value, key: str) -> None:
    """A ``*.module`` key's value: ``None`` or a non-empty string (a dotted module or a
    ``.py`` file; :func:`import_planners` checks which when it imports it)."""
    if value is not None and (not isinstance(value, str) or not value):
        raise HmapsearchError(f"{key} must name a module or a .py file, got {value!r}")
