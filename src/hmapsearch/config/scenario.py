"""Scenarios: TOML files loaded into frozen, validated configs (the sections are in
:mod:`hmapsearch.config.sections`).

Every parameter of the model (SPEC) is a field with its default. An error names the field
and the bad value. A scenario may list *variants* (a planner, a number of converging vehicles,
any override by dotted key); Monte Carlo runs them all, ``run`` takes one.

.. code-block:: toml

    name = "table1"
    [map]
    kind = "three_roads"
    n = 56
    width = 1
    [planner]
    name = "ppp"
    [[variants]]
    name = "exhaustive, 1 converging"
    planner = "exhaustive-road"
    converging = 1
    set = { "run.max_steps" = 200 }
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hmapsearch.common.names import clean_name, clean_text
from hmapsearch.common.validate import integer, load_toml, number, pair, plain, top_level
from hmapsearch.comms.config import CommsConfig
from hmapsearch.config.sections import (
    DEFAULT_COMPONENTS,
    KIND_ONLY,
    LATER_PARTICLE_DEFAULTS,
    PARTICLE_KEYS,
    DensityConfig,
    MapConfig,
    PlannerConfig,
    RunConfig,
    TargetConfig,
    Variant,
    VehiclesConfig,
    snapshot_count,
)
from hmapsearch.errors import HmapsearchError
from hmapsearch.searchmap import StaticTarget

SECTIONS: dict[str, type] = {
    "map": MapConfig,
    "density": DensityConfig,
    "vehicles": VehiclesConfig,
    "target": TargetConfig,
    "planner": PlannerConfig,
    "run": RunConfig,
    "comms": CommsConfig,
}


@dataclass(frozen=True, kw_only=True, slots=True)
class Scenario:
    """A whole scenario: every section, and the variants to run."""

    name: str = "scenario"
    description: str = ""
    map: MapConfig = field(default_factory=MapConfig)
    density: DensityConfig = field(default_factory=DensityConfig)
    vehicles: VehiclesConfig = field(default_factory=VehiclesConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    run: RunConfig = field(default_factory=RunConfig)
    comms: CommsConfig = field(default_factory=CommsConfig)
    variants: tuple[Variant, ...] = ()
    base_dir: str = "."
    variant_name: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", clean_name(self.name))  # once, for every writer
        object.__setattr__(self, "description", clean_text(self.description, keep="\n\t"))
        m = self.map
        if (m.last_known_lonlat is not None or m.last_known_xy is not None) and (
                self.density.last_known is not None):
            key = "last_known_lonlat" if m.last_known_lonlat is not None else "last_known_xy"
            raise HmapsearchError(f"map.{key} and density.last_known both give the last "
                                  "sighting: give one of them")

    def to_dict(self) -> dict[str, Any]:
        """The model's parameters as plain data (no variants, no file location)."""
        d = {k: plain(dataclasses.asdict(getattr(self, k))) for k in SECTIONS}
        for key in ("params", "time_indexed", "beam_width"):  # absent when unset: digests of
            if d["planner"][key] in ((), [], None):  # older scenarios stay
                del d["planner"][key]
        if d["target"]["motion"] == "road":  # the motion before there was a choice: likewise
            del d["target"]["motion"]
        for key in ("components", "module"):  # absent when unset: digests of older ones stay
            if d["density"][key] in ((), [], None):
                del d["density"][key]
        for key in ("smooth", "bandwidth"):  # absent when unread or 0: digests of older
            if d["density"]["model"] != "mixture" or d["density"][key] == 0:  # scenarios stay
                del d["density"][key]
        if d["density"]["model"] == "diffusion":  # the diffusion reads no particle key
            for key in ("model", *PARTICLE_KEYS):
                del d["density"][key]
        for key, default in LATER_PARTICLE_DEFAULTS.items():  # at their defaults: absent
            if d["density"].get(key, default) == default:
                d["density"].pop(key, None)
        if not d["comms"]["enabled"]:  # one shared belief: as before there was a channel
            del d["comms"]
        d["name"] = self.name
        return d

    def digest(self) -> str:
        """A hash of the parameters: equal for equal models, whatever the file
        (:func:`digest` for ``"scenario"``)."""
        return digest(self, "scenario")

    def variant_names(self) -> list[str]:
        return [v.name for v in self.variants]

    def resolve(self, variant: str | None = None) -> Scenario:
        """The scenario with one variant applied (the first when ``variant`` is None and the
        scenario has variants; itself when it has none, where ``"default"``, the name its
        run is stored and tabled under, names it too)."""
        if not self.variants:
            if variant not in (None, "default"):
                raise HmapsearchError(f"--variant: the scenario has no variants (its one run is "
                                      f"'default'), got {variant!r}")
            return self
        if variant is None:
            v = self.variants[0]
        else:
            v = next((v for v in self.variants if v.name == variant), None)
            if v is None:
                raise HmapsearchError(
                    f"--variant: unknown variant {variant!r}; known: "
                    + ", ".join(repr(n) for n in self.variant_names())
                )
        return self.apply_variant(v)

    def apply_variant(self, v: Variant) -> Scenario:
        """The scenario with variant ``v`` applied (``v`` one of its variants)."""
        sets: list[tuple[str, Any]] = list(v.set)
        if v.planner is not None:
            sets.append(("planner.name", v.planner))
        if v.converging is not None:
            sets.append(("vehicles.converging", v.converging))
        out = self.override(dict(sets))
        return dataclasses.replace(out, variants=(), variant_name=v.name)

    def override(self, sets: dict[str, Any]) -> Scenario:
        """A copy with dotted-key values replaced, e.g. ``{"planner.name": "random"}``;
        ``planner.params.<name>`` replaces one keyword argument of the planner's."""
        changes: dict[str, dict[str, Any]] = {}
        kwargs: dict[str, Any] = {}  # planner.params.<name>: merged into planner.params
        for key, value in sets.items():
            section, _, fld = key.partition(".")
            if section not in SECTIONS or not fld:
                raise HmapsearchError(f"override {key!r}: not a 'section.field' key; sections: "
                                      + ", ".join(SECTIONS))
            if section == "planner" and fld.startswith("params."):
                arg = fld[len("params."):]
                if not arg:
                    raise HmapsearchError(f"override {key!r}: planner.params.<name> needs the "
                                          "name of a keyword argument")
                kwargs[arg] = value
                continue
            changes.setdefault(section, {})[fld] = value
        if kwargs:
            planner = changes.setdefault("planner", {})
            base = planner.get("params", self.planner.params)
            if isinstance(base, (dict, tuple)):  # else the table's own error, from _build
                planner["params"] = {**dict(base), **kwargs}
        if "comms" in changes:  # a comms.* key turns the channel on
            changes["comms"].setdefault("enabled", True)
        out = self
        for section, values in changes.items():
            cls = SECTIONS[section]
            current = dataclasses.asdict(getattr(out, section))
            current.update(values)
            out = dataclasses.replace(out, **{section: _build(cls, current, section)})
        return out


# ---------------------------------------------------------------------------- the digest
#: What a digest tells apart (:func:`digest`).
PURPOSES = ("scenario", "store", "pairing")
#: Keys whose change in a variant may change the files a scenario reads.
_FILE_KEYS = ("map.kind", "map.file", "map.layers", "planner.module", "density.module")
_HASHES: dict[tuple[str, int, int], str] = {}


def digest(scenario: Scenario, purpose: str) -> str:
    """The one hash of a scenario, 16 hex digits of SHA-256 over its parameters as sorted JSON;
    ``purpose`` says what it must tell apart:

    - ``"scenario"``: the model of a resolved scenario (its parameters and name), whatever the
      file; run records carry it.
    - ``"store"``: all that determines a trial's result, the key of a results store: every
      parameter, the seed, the variants, the contents of every file the scenario and its
      variants read (map array, layers and GIS files, planner module) and the package's
      version.
    - ``"pairing"``: a resolved variant's parameters but the planner's and the density
      model's (a search method is a planner on a density): variants with equal pairing
      digests meet the same targets and are compared trial by trial.

    The values are those of the JSON texts hashed before there was one function (each
    purpose keeps its separators), so existing stores and records still match.
    """
    if purpose == "scenario":
        payload, separators = scenario.to_dict(), (",", ":")
    elif purpose == "store":
        payload, separators = _store_payload(scenario), None
    elif purpose == "pairing":
        payload, separators = scenario.to_dict(), None
        payload.pop("planner", None)
        payload.pop("comms", None)  # the channel draws from a stream of its own
        for key in ("model", "module", "components", "smooth", "bandwidth",  # its model
                    *PARTICLE_KEYS):
            payload["density"].pop(key, None)
    else:
        raise ValueError(f"digest purpose must be one of {', '.join(PURPOSES)}, got {purpose!r}")
    blob = json.dumps(payload, sort_keys=True, separators=separators, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _store_payload(scenario: Scenario) -> list[Any]:
    from hmapsearch import __version__

    scs = [scenario] + [scenario.apply_variant(v) for v in scenario.variants
                        if any(k in _FILE_KEYS for k, _ in v.set)]
    files = {label: file_hash(path) for sc in scs for label, path in input_files(sc)}
    extra: dict[str, Any] = {"version": __version__, "files": files}
    if _default_mixture(scenario):  # the shipped components decide its trials too
        extra["default_components"] = DEFAULT_COMPONENTS
    return [scenario.to_dict(), [(v.name, v.planner, v.converging, list(v.set))
                                 for v in scenario.variants], extra]


def _default_mixture(scenario: Scenario) -> bool:
    """Whether the scenario or a variant runs a mixture without ``[[density.components]]``:
    on :data:`~hmapsearch.config.sections.DEFAULT_COMPONENTS`."""
    d = scenario.density
    for sets in [{}, *(dict(v.set) for v in scenario.variants)]:
        if (sets.get("density.model", d.model) == "mixture"
                and not sets.get("density.components", d.components)):
            return True
    return False


def file_hash(path: Path) -> str | None:
    """SHA-256 of a file's contents (cached by path, size and modification time), ``None``
    when it cannot be read."""
    try:
        st = path.stat()
    except OSError:
        return None
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        h = hashlib.sha256()
        try:
            with open(path, "rb") as fh:
                for block in iter(lambda: fh.read(1 << 20), b""):
                    h.update(block)
        except OSError:
            return None
        _HASHES[key] = h.hexdigest()
    return _HASHES[key]


def input_files(sc: Scenario) -> Iterator[tuple[str, Path]]:
    """``(label, path)`` of every file a resolved scenario reads: its map's (see
    :meth:`hmapsearch.config.mapkinds.MapKind.input_files`) and the planner and density
    modules. Labels are the values as written, so the digest does not depend on where the
    scenario folder lies."""
    from hmapsearch.config.mapkinds import map_kind
    from hmapsearch.planners.registry import module_file

    yield from map_kind(sc.map.kind).input_files(sc.map, sc.base_dir)
    for key, module in (("planner.module", sc.planner.module),
                        ("density.module", sc.density.module)):
        f = module_file(module, sc.base_dir) if module else None
        if f is not None:
            yield f"{key}={module}", f


# ---------------------------------------------------------------------------- TOML loading
def _tuple_of(value: Any, name: str, conv) -> tuple:
    if not isinstance(value, (list, tuple)):
        raise HmapsearchError(f"{name} must be a list, got {value!r}")
    return tuple(conv(v, f"{name}[{i}]") for i, v in enumerate(value))


def _convert(section: str, key: str, value: Any) -> Any:
    """Bring a TOML value to the field's type; a wrong type is an error naming the field."""
    name = f"{section}.{key}"
    if section == "density" and key == "sigma":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return (float(value), float(value))
        return pair(value, name)
    if section == "density" and key == "speed":
        return pair(value, name)
    if section == "density" and key == "last_known":
        return None if value is None else pair(value, name)
    if section == "density" and key == "components":
        def table(v: Any, n: str) -> tuple:
            if not isinstance(v, (dict, tuple)):
                raise HmapsearchError(f"{n} must be a table, got {v!r}")
            try:
                return tuple(sorted((k, _convert("density", k, x)) for k, x in dict(v).items()))
            except HmapsearchError as exc:  # named as the component's key
                raise HmapsearchError(str(exc).replace("density.", f"{n}.", 1)) from None
        return _tuple_of(value, name, table)
    if section == "map" and key == "angles":
        return _tuple_of(value, name, number)
    if section == "map" and key in ("last_known_lonlat", "last_known_xy"):
        return None if value is None else pair(value, name)
    if section == "vehicles" and key == "starts":
        return None if value is None else _tuple_of(
            value, name, lambda v, n: tuple(v) if isinstance(v, (list, tuple)) else v)
    if section == "target" and key == "static":
        return _tuple_of(value, name, lambda v, n: pair(v, n))
    if section == "target" and key == "prior":
        def peak(v: Any, n: str) -> StaticTarget:
            if isinstance(v, StaticTarget):
                return v
            if not isinstance(v, dict):
                raise HmapsearchError(f"{n} must be a table with x, y, c, v; got {v!r}")
            try:
                return _build(StaticTarget, v, n)
            except HmapsearchError as exc:
                raise HmapsearchError(f"{n}: {exc}") from None
        return _tuple_of(value, name, peak)
    if section == "planner" and key == "params":
        if not isinstance(value, (dict, tuple)):
            raise HmapsearchError(f"{name} must be a table of keyword arguments, got {value!r}")
        return tuple(sorted(dict(value).items()))
    if section == "run" and key == "snapshots":
        if isinstance(value, list):
            snapshot_count(len(value))  # before each is checked
        return _tuple_of(value, name, lambda v, n: integer(v, n, lo=0))
    return value


def _build(cls: type, table: dict[str, Any], section: str) -> Any:
    if not isinstance(table, dict):
        raise HmapsearchError(f"[{section}] must be a table, got {table!r}")
    known = [f.name for f in dataclasses.fields(cls)]
    for key in table:
        if key not in known:
            raise HmapsearchError(f"{section}: unknown key {key!r}; known: {', '.join(known)}")
    values = {k: _convert(section, k, v) for k, v in table.items()}
    # type checks the validators cannot make on their own
    for f in dataclasses.fields(cls):
        if f.name in values and f.type in ("str", "str | None"):
            v = values[f.name]
            if not (isinstance(v, str) or (v is None and "None" in f.type)):
                raise HmapsearchError(f"{section}.{f.name} must be a string, got {v!r}")
    try:
        return cls(**values)
    except TypeError as exc:  # pragma: no cover - guarded by the checks above
        raise HmapsearchError(f"{section}: {exc}") from None


def _variant(table: Any, i: int) -> Variant:
    name = f"variants[{i}]"
    if not isinstance(table, dict):
        raise HmapsearchError(f"{name} must be a table, got {table!r}")
    known = ("name", "planner", "converging", "set")
    for key in table:
        if key not in known:
            raise HmapsearchError(f"{name}: unknown key {key!r}; known: {', '.join(known)}")
    vname = table.get("name")
    if not isinstance(vname, str) or not vname:
        raise HmapsearchError(f"{name}.name must be a non-empty string, got {vname!r}")
    planner = table.get("planner")
    if planner is not None and not isinstance(planner, str):
        raise HmapsearchError(f"{name}.planner must be a string, got {planner!r}")
    conv = table.get("converging")
    if conv is not None:
        integer(conv, f"{name}.converging", lo=0)
    sets = table.get("set", {})
    if not isinstance(sets, dict):
        raise HmapsearchError(f"{name}.set must be a table of dotted keys, got {sets!r}")
    return Variant(name=vname, planner=planner, converging=conv,
                   set=tuple(sorted((str(k), v) for k, v in sets.items())))


def _distinct_folders(names: list[str]) -> None:
    """Refuse two variant names that would write into one folder (``out/<scenario>/<name>``
    and the figures named by variant take :func:`~hmapsearch.common.names.file_name`)."""
    from hmapsearch.common.names import file_name

    seen: dict[str, str] = {}
    for n in names:
        other = seen.setdefault(file_name(n), n)
        if other != n:
            raise HmapsearchError(f"variants: {other!r} and {n!r} would share the output "
                                  f"folder {file_name(n)!r}: rename one")


def _sweep(table: Any) -> tuple[Variant, ...]:
    """Variants for every combination of the values listed per dotted key in ``[sweep]``."""
    import itertools

    if table is None:
        return ()
    if not isinstance(table, dict) or not table:
        raise HmapsearchError(f"[sweep] must be a table of 'section.field' = [values], got "
                              f"{table!r}")
    keys = list(table)
    for k in keys:
        vals = table[k]
        if not isinstance(vals, list) or not vals:
            raise HmapsearchError(f"sweep.{k} must be a non-empty list of values, got {vals!r}")
    from hmapsearch.common.guards import check_sweep

    check_sweep(math.prod(len(table[k]) for k in keys), keys)
    out = []
    for combo in itertools.product(*(table[k] for k in keys)):
        name = ",".join(f"{k}={v}" for k, v in zip(keys, combo, strict=True))
        out.append(Variant(name=name, set=tuple(sorted(zip(keys, combo, strict=True)))))
    return tuple(out)


def scenario_from_dict(data: dict[str, Any], base_dir: str = ".") -> Scenario:
    """Build and validate a scenario from parsed TOML."""
    kwargs: dict[str, Any] = top_level(data, "scenario",
                                       ("name", "description", "variants", "sweep", *SECTIONS))
    for section, cls in SECTIONS.items():
        kwargs[section] = _build(cls, data.get(section, {}), section)
    if isinstance(data.get("comms"), dict) and "enabled" not in data["comms"]:
        kwargs["comms"] = dataclasses.replace(kwargs["comms"], enabled=True)  # [comms] given
    variants = data.get("variants", [])
    if not isinstance(variants, list):
        raise HmapsearchError(f"variants must be an array of tables, got {variants!r}")
    from hmapsearch.common.guards import check_variants

    check_variants(len(variants), "variants")
    kwargs["variants"] = tuple(_variant(v, i) for i, v in enumerate(variants))
    kwargs["variants"] += _sweep(data.get("sweep"))
    check_variants(len(kwargs["variants"]), "[[variants]] and [sweep]")
    names = [v.name for v in kwargs["variants"]]
    dup = {n for n, count in collections.Counter(names).items() if count > 1}
    if dup:
        raise HmapsearchError(f"variants: duplicate names {sorted(dup)!r}")
    _distinct_folders(names)
    sc = Scenario(base_dir=base_dir, **kwargs)
    given = {f"{sec}.{k}" for sec in SECTIONS if isinstance(data.get(sec), dict)
             for k in data[sec]}
    if not names:
        check_kind_keys(given, sc.map.kind)
        sc.planner.check(base_dir)  # the one planner it runs; the variants' when they run
    for v in sc.variants:  # every variant must itself be valid (linear in their number)
        try:
            resolved = sc.apply_variant(v)
        except HmapsearchError as exc:
            raise HmapsearchError(f"variant {v.name!r}: {exc}") from None
        check_kind_keys(given | {k for k, _ in v.set}, resolved.map.kind,
                        f" (variant {v.name!r})")
    return sc


def check_kind_keys(keys, kind: str, where: str = "") -> None:
    """Refuse the keys of ``keys`` (dotted) that map kind ``kind`` does not read.

    Raises:
        HmapsearchError: naming the first such key, the kind, and the kinds that read it.
    """
    for key in sorted(keys):
        kinds = KIND_ONLY.get(key)
        if kinds is not None and kind not in kinds:
            raise HmapsearchError(f"{key} does not apply to map.kind = {kind!r}{where} (only "
                                  f"to {', '.join(kinds)}): remove it")


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario TOML file.

    Raises:
        HmapsearchError: the file is missing, not TOML, or a value is bad (the message names
            the field and the value).
    """
    return load_toml(path, "scenario", scenario_from_dict)
