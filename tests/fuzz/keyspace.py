"""The documented keys as data for the fuzz suite: names and types from the config dataclasses
that generate the key reference (``hmapsearch.cli.keyref``), ranges and allowed values read from
the validators' own calls (``number(x, "map.c", lo=0, lo_open=True)``) in the source.

Nothing here is a hand-copied list of keys: a new key or a changed range in the source is
fuzzed as it is the day it lands. Only the run-time caps (:data:`COST_CAPS`) are ours: the
largest value of a key that makes the run cost grow, so that a valid case stays small.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import math
from dataclasses import MISSING, dataclass
from functools import cache
from typing import Any

VALIDATORS = ("number", "integer", "pair", "choice", "boolean")

#: Valid values of these keys are drawn at most this large (their cost grows with them); a
#: value past the validator's own limit is still drawn, as a wrong one.
COST_CAPS: dict[str, float] = {
    "map.n": 24, "run.max_steps": 40, "density.particles": 400, "vehicles.count": 6,
    "planner.lookahead": 4, "planner.beam_width": 16, "vehicles.drive_lookahead": 4,
    "vehicles.footprint": 7, "run.arrival_radius": 30, "uavs.endurance_min": 3,
    "sighting.minutes_ago": 10, "grid.margin": 300, "density.dt": 4, "density.sigma": 3,
    "uavs.speed_ms": 40, "target.speed_kmh": 30,
}
#: Valid values of these keys are drawn at least this large (a smaller one makes the grid, or
#: the number of steps, grow).
COST_FLOORS: dict[str, float] = {"grid.cell": 5.0, "uavs.footprint_m": 20.0,
                                 "uavs.altitude_m": 10.0, "uavs.fov_deg": 30.0}


@dataclass(frozen=True)
class Key:
    """One documented key: ``section.name``, the field's type text, its default and what its
    validator accepts (``lo``/``hi``/``lo_open`` for numbers, ``options`` for choices)."""

    section: str
    name: str
    type: str
    default: Any = MISSING
    check: str | None = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    options: tuple[str, ...] = ()

    @property
    def dotted(self) -> str:
        return f"{self.section}.{self.name}"

    @property
    def required(self) -> bool:
        return self.default is MISSING


def _const(node: ast.AST, module: Any) -> Any:
    """A literal, or a module-level name (``BOUNDARIES``); ``None`` for anything else."""
    try:
        return ast.literal_eval(node)
    except ValueError:
        pass
    if isinstance(node, ast.Name):
        return getattr(module, node.id, None)
    return None


def _dotted_name(node: ast.AST) -> str | None:
    """The key a validator names: ``"map.n"``, or the stem of ``f"run.snapshots[{i}]"``."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0],
                                                                       ast.Constant):
        return str(node.values[0].value).split("[")[0] or None
    return None


@cache
def validator_calls(module_name: str) -> dict[str, dict[str, Any]]:
    """``dotted key -> {check, lo, hi, lo_open, options}`` for every validator call of the
    module that names its key with a string (a bound that is not a literal is left out)."""
    module = importlib.import_module(module_name)
    out: dict[str, dict[str, Any]] = {}
    for node in ast.walk(ast.parse(inspect.getsource(module))):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in VALIDATORS and len(node.args) >= 2):
            continue
        key = _dotted_name(node.args[1])
        if key is None or "." not in key:
            continue
        spec: dict[str, Any] = {"check": node.func.id}
        for kw in node.keywords:
            if kw.arg in ("lo", "hi", "lo_open"):
                value = _const(kw.value, module)
                if isinstance(value, (int, float)):
                    spec[kw.arg] = value
        if node.func.id == "choice" and len(node.args) >= 3:
            options = _const(node.args[2], module)
            if isinstance(options, tuple):
                spec["options"] = tuple(options)
        out.setdefault(key, spec)
    return out


def _keys(sections: dict[str, type], modules: tuple[str, ...]) -> tuple[Key, ...]:
    checks: dict[str, dict[str, Any]] = {}
    for m in modules:
        for k, v in validator_calls(m).items():
            checks.setdefault(k, v)
    out = []
    for section, cls in sections.items():
        for f in dataclasses.fields(cls):
            default = f.default
            if default is MISSING and f.default_factory is not MISSING:
                default = f.default_factory()
            spec = checks.get(f"{section}.{f.name}", {})
            if section == "planner":
                spec = {**spec, **planner_checks().get(f.name, {})}
            out.append(Key(section, f.name, str(f.type), default, **spec))
    return tuple(out)


@cache
def planner_checks() -> dict[str, dict[str, Any]]:
    """The built-in planners check their own parameters (not by the shared validators): the
    range of ``lookahead`` from their ``max_lookahead``, the maps from their ``MAPS``."""
    from hmapsearch.planners.registry import BUILTIN

    tops = [c.max_lookahead for c in BUILTIN if hasattr(c, "max_lookahead")]
    maps = sorted({m for c in BUILTIN for m in getattr(c, "MAPS", ())})
    return {"lookahead": {"check": "integer", "lo": 1, "hi": max(tops)},
            "map": {"check": "choice", "options": tuple(maps)}}


@cache
def scenario_keys() -> tuple[Key, ...]:
    """Every key of a scenario file (the sections ``hmapsearch.cli.keyref`` documents)."""
    from hmapsearch.config.scenario import SECTIONS

    return _keys(SECTIONS, ("hmapsearch.config.sections", "hmapsearch.density.cloud",
                            "hmapsearch.comms.config", "hmapsearch.planners.beam",
                            "hmapsearch.planners.lookahead"))


@cache
def mission_keys() -> tuple[Key, ...]:
    """Every key of a mission file (``hmapsearch plan``)."""
    from hmapsearch.field.mission import SECTIONS

    return _keys(SECTIONS, ("hmapsearch.field.mission", "hmapsearch.config.sections",
                            "hmapsearch.planners.beam", "hmapsearch.planners.lookahead"))


@cache
def layers_keys() -> tuple[Key, ...]:
    """Every key of a layers file (``hmap build``, ``map.layers``): the spec dataclasses'
    fields, under the table name ``layers_from_dict`` reads them from."""
    from hmapsearch.terrain import config as c

    sections = {"grid": c.GridSpec, "roads": c.RoadsSpec, "landcover": c.LandcoverSpec,
                "dem": c.DemSpec, "water": c.WaterSpec}
    keys = list(_keys(sections, ("hmapsearch.terrain.config",)))
    combine = validator_calls("hmapsearch.terrain.config")
    for f in dataclasses.fields(c.LayersConfig):
        if f.name in ("offroad", "offroad_scale"):  # read from [combine]
            spec = combine.get(f"combine.{f.name}", {})
            keys.append(Key("combine", f.name, str(f.type), f.default, **spec))
    return tuple(keys)


def kind_only() -> dict[str, tuple[str, ...]]:
    """The keys that only some map kinds read (the key reference's *map kinds* column)."""
    from hmapsearch.config.scenario import KIND_ONLY

    return dict(KIND_ONLY)


def base_type(key: Key) -> str:
    """The field's type reduced to one of ``int float bool str pair floats ints table list``."""
    t = key.type.replace(" | None", "")
    if t in ("int", "float", "bool", "str"):
        return t
    if t == "tuple[float, float]":
        return "pair"
    if t.startswith("tuple[float, ..."):
        return "floats"
    if t.startswith("tuple[int, ..."):
        return "ints"
    if t.startswith("dict"):
        return "table"
    return "list"


def bounds(key: Key) -> tuple[float | None, float | None]:
    """``(lo, hi)`` a valid value is drawn from: the validator's, within the cost caps."""
    lo, hi = key.lo, key.hi
    cap, floor = COST_CAPS.get(key.dotted), COST_FLOORS.get(key.dotted)
    if cap is not None:
        hi = cap if hi is None else min(hi, cap)
    if floor is not None:
        lo = floor if lo is None else max(lo, floor)
    if lo is not None and hi is not None and lo > hi:
        hi = lo
    return lo, hi


def finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)
