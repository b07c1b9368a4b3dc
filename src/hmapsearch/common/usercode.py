"""Checks on what code of the user's hands back: a planner's or a density model's method that
raises or returns something it must not is one :class:`~hmapsearch.errors.HmapsearchError`
naming the planner or model, its class and the method (and where it was raised)."""

from __future__ import annotations

import sys
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from hmapsearch.errors import HmapsearchError

# A planner and its state are taken by duck type: this module sits below the planners (the
# density and the engine call it), so it imports none.
Planner = SimState = Any


def _origin(exc: BaseException) -> str:
    """``file:line`` of the frame that raised, for the message (none when that is the call
    into the user's code itself, a wrong signature say)."""
    frames = traceback.extract_tb(exc.__traceback__)
    package = Path(__file__).resolve().parents[1]
    if not frames or Path(frames[-1].filename).resolve().is_relative_to(package):
        return ""
    f = frames[-1]
    return f" (at {Path(f.filename).name}:{f.lineno})"


def planner_error(cls: type, name: str, method: str, exc: BaseException, where: str = "",
                  after: str = "") -> HmapsearchError:
    """The one line for ``exc`` raised by ``cls.method`` of the user's planner ``name``: the
    class, the method and the message (``where`` it was, where it was raised, ``after``)."""
    who = f"planner {name!r} ({cls.__name__}.{method}){where}"
    if isinstance(exc, SystemExit):
        what = f"called sys.exit({exc.code!r})"
    elif isinstance(exc, ValueError) and "read-only" in str(exc):
        what = f"wrote to the state, which is read-only: {exc}"
    else:
        what = f"raised {type(exc).__name__}: {exc}"
    return HmapsearchError(f"{who} {what}{_origin(exc)}{after}")


def model_method(model: Any, method: str, *args: Any, **kwargs: Any) -> Any:
    """``model.method(*args, **kwargs)`` for a density model, with anything it raises but a
    :class:`HmapsearchError` turned into one line naming the model, its class and the method
    (as :func:`planner_method` does for a planner)."""
    try:
        return getattr(model, method)(*args, **kwargs)
    except HmapsearchError:
        raise
    except (Exception, SystemExit) as exc:
        raise model_error(model, method, exc) from None


def model_error(model: Any, method: str, exc: BaseException | None = None,
                returned: Any = None, why: str = "") -> HmapsearchError:
    """The one line for a density model's ``method`` that raised ``exc`` (or, without one,
    ``returned`` a value that is not what it must return: ``why``)."""
    who = f"density model {model.name!r} ({type(model).__name__}.{method})"
    if exc is None:
        what = "None" if returned is None else type(returned).__name__
        return HmapsearchError(f"{who} returned {what}: {why}")
    if isinstance(exc, SystemExit):
        return HmapsearchError(f"{who} called sys.exit({exc.code!r})")
    return HmapsearchError(f"{who} raised {type(exc).__name__}: {exc}{_origin(exc)}")


def _class_files(cls: type) -> set[Path]:
    """The files that define ``cls``: its module's, and those of its methods (a module
    imported from a file path is not in ``sys.modules``)."""
    files = {getattr(sys.modules.get(cls.__module__), "__file__", None)}
    files |= {getattr(getattr(f, "__code__", None), "co_filename", None)
              for f in vars(cls).values()}
    return {Path(f).resolve() for f in files if f}


def own_model_raised(model: Any, exc: BaseException) -> None:
    """Raise the one line for ``exc`` when compiled code raised it while it ran a density
    model of the user's own (its stepper's ``start``, ``advance`` or ``predict``): raised in
    the model's module, or with no frame of other code of the user's (an out-of-bounds read
    that ``NUMBA_BOUNDSCHECK=1`` caught has none). Return otherwise: a built-in model, a
    :class:`HmapsearchError`, a stop, or raised in other code of the user's (their planner)."""
    cls = type(model)
    if (cls.__module__.startswith("hmapsearch.") or isinstance(exc, HmapsearchError)
            or not isinstance(exc, Exception)):
        return
    frames = traceback.extract_tb(exc.__traceback__)
    last = Path(frames[-1].filename).resolve() if frames else None
    if (last is not None and not last.is_relative_to(Path(__file__).resolve().parents[1])
            and last not in _class_files(cls)):
        return
    raise model_error(model, "stepper", exc) from None


def planner_method(planner: Planner, method: str, *args: Any, where: str = "",
                   attribute: bool = False) -> Any:
    """``planner.method(*args)`` (the attribute's value when ``attribute``, for a property),
    with anything it raises but a :class:`HmapsearchError` turned into one line by
    :func:`planner_error`."""
    try:
        value = getattr(planner, method)
        return value if attribute else value(*args)
    except HmapsearchError:
        raise
    except (Exception, SystemExit) as exc:
        raise planner_error(type(planner), planner.name, method, exc, where) from None


def call_planner(planner: Planner, state: SimState) -> Any:
    """``planner.plan(state)``, with anything it raises turned into one line naming the
    planner, its class, the step and the vehicles (a write to the read-only state among
    them)."""
    return planner_method(planner, "plan", state,
                          where=f" at step {state.k} (vehicles {list(state.controlled)})")


def _turn(who: str, v: int, t: Any) -> int:
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)):
        raise HmapsearchError(f"{who} returned turn {t!r} for vehicle {v}: a turn must be an "
                              "integer in -3..3")
    return int(t)


def planner_turns(planner: Planner, moves: Any, controlled: tuple[int, ...], pos: np.ndarray,
                  head: np.ndarray, ny: int, nx: int) -> dict[int, int]:
    """Check what ``planner.plan`` returned: a dict with an admissible integer turn for
    exactly the vehicles it controls.

    Returns:
        ``{vehicle: turn}`` as plain ints.

    Raises:
        HmapsearchError: naming the planner, its class, the vehicle and the value.
    """
    from hmapsearch.vehicle import next_cell

    who = f"planner {planner.name!r} ({type(planner).__name__}.plan)"
    if not isinstance(moves, dict):
        raise HmapsearchError(f"{who} returned {moves!r}: it must return a dict "
                              f"{{vehicle: turn}} for vehicles {list(controlled)}")
    keys = set(moves)
    if keys != set(controlled):
        raise HmapsearchError(f"{who} must return a turn for vehicles "
                              f"{sorted(controlled)}, got one for {sorted(keys, key=repr)}")
    out: dict[int, int] = {}
    for v in controlled:
        t = _turn(who, v, moves[v])
        if t not in range(-3, 4) or not next_cell(pos[v, 0], pos[v, 1], head[v], t, ny, nx)[3]:
            raise HmapsearchError(
                f"{who} returned turn {t!r} for vehicle {v} at (row {pos[v, 0]}, "
                f"col {pos[v, 1]}, heading {head[v]}): not admissible")
        out[v] = t
    return out
