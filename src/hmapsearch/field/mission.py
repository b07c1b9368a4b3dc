"""The mission file: a search in physical units (TOML) loaded into frozen, validated configs.

.. code-block:: toml

    name = "hiker"
    [sighting]
    lonlat = [27.10, 61.68]           # where the target was last seen (WGS 84)
    time = "2024-06-01T09:20:00Z"     # or minutes_ago = 40 (before uavs.launch_time)
    sigma_m = 30                      # uncertainty of that position (1 sd)
    [target]
    speed_kmh = [2, 5]                # a range, or one number
    motion = "random-heading"         # or "road": it stays on the road network
    [map]
    layers = "layers.toml"            # or scenario = "paper/table1" and origin_lonlat
    [uavs]
    launch = [[27.09, 61.67], [27.12, 61.69]]
    speed_ms = 18
    altitude_m = 100
    footprint_m = 120                 # or fov_deg = 62: footprint = 2 altitude tan(fov / 2)
    endurance_min = 45
    launch_time = "2024-06-01T10:00:00Z"   # default: now
    [planner]
    name = "ppp"

Each field carries its unit and the paper's equation in its metadata, for the key reference
(:mod:`hmapsearch.cli.keyref`). An error names the field and the bad value.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import MISSING, dataclass, field
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

from hmapsearch.common.names import clean_name, clean_text
from hmapsearch.common.validate import choice, keywords, load_toml, number, pair, plain, top_level
from hmapsearch.config.sections import PlannerConfig
from hmapsearch.errors import HmapsearchError
from hmapsearch.field.clock import iso, parse_time
from hmapsearch.field.rings import check_rings
from hmapsearch.field.segspec import SegmentsSpec
from hmapsearch.field.team import (
    DEFAULT_RESERVE_PCT,
    FIRMWARE,
    MAX_ENDURANCE_MIN,
    MAX_FOOTPRINT_M,
    MIN_ALTITUDE_M,
    VEHICLES,
    Aircraft,
    bank,
    check_reserve,
    check_team,
    fleet,
    lonlat,
)

MOTIONS = ("random-heading", "road")
FINISH = ("rtl", "land")


def _f(default: Any = MISSING, *, unit: str = "", eq: str = "") -> Any:
    """A dataclass field with its unit and paper equation in the metadata."""
    meta = {"unit": unit, "eq": eq}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _str(value: Any, name: str, *, optional: bool = False) -> None:
    if (value is None and optional) or (isinstance(value, str) and value):
        return
    raise HmapsearchError(f"{name} must be a non-empty string, got {value!r}")


# ---------------------------------------------------------------------------- sections
@dataclass(frozen=True, kw_only=True, slots=True)
class SightingConfig:
    """The last sighting of the target.

    Attributes:
        lonlat: Where the target was last seen, ``[lon, lat]`` in degrees (WGS 84).
        time: When it was seen (ISO 8601 with a zone); give this or ``minutes_ago``.
        minutes_ago: How long before the launch it was seen.
        sigma_m: Standard deviation of the sighting's position.
    """

    lonlat: tuple[float, float] = _f(unit="degrees", eq="§3: centre of p(0)")
    time: str | None = _f(None, unit="ISO 8601")
    minutes_ago: float | None = _f(None, unit="min")
    sigma_m: float = _f(30.0, unit="m", eq="§3: sigma0")

    def __post_init__(self) -> None:
        _set(self, "lonlat", lonlat(self.lonlat, "sighting.lonlat"))
        if (self.time is None) == (self.minutes_ago is None):
            raise HmapsearchError("sighting: give one of time or minutes_ago, got "
                                  f"time = {self.time!r}, minutes_ago = {self.minutes_ago!r}")
        if self.time is not None:
            parse_time(self.time, "sighting.time")
        if self.minutes_ago is not None:
            number(self.minutes_ago, "sighting.minutes_ago", lo=0)
        number(self.sigma_m, "sighting.sigma_m", lo=0, lo_open=True, hi=1e6)  # 1000 km


@dataclass(frozen=True, kw_only=True, slots=True)
class TargetSpec:
    """What is known of the target's motion.

    Attributes:
        speed_kmh: Its speed, ``[min, max]`` (or one number): the density spreads at the
            root-mean-square speed of a uniform draw from the range.
        motion: ``random-heading``: it moves over all hospitable ground, in any direction;
            ``road``: it stays on the road network of the map (the map is cut to the roads).
        distance_rings_km: ``[d25, d50, d75, d95]``: the distances from the last sighting
            within which 25, 50, 75 and 95 % of such targets were found (a lost-person
            behaviour table); the density at launch is shaped by them and the map
            (:mod:`hmapsearch.field.rings`), the speed range still spreads it over the sortie.
    """

    speed_kmh: tuple[float, float] = _f((0.0, 5.0), unit="km/h", eq="§3: sigma (derived)")
    motion: str = _f("random-heading", eq="§7: the target's reading")
    distance_rings_km: tuple[float, ...] | None = _f(None, unit="km", eq="§3: p(0) (ours)")

    def __post_init__(self) -> None:
        v = self.speed_kmh
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            v = (v, v)
        lo, hi = pair(v, "target.speed_kmh", lo=0, hi=400)
        if lo > hi:
            raise HmapsearchError(f"target.speed_kmh must be [min, max] with min <= max, got "
                                  f"{list(v)!r}")
        _set(self, "speed_kmh", (lo, hi))
        choice(self.motion, "target.motion", MOTIONS)
        if self.distance_rings_km is not None:
            _set(self, "distance_rings_km", check_rings(self.distance_rings_km))

    @property
    def rms_ms(self) -> float:
        """Root-mean-square speed in m/s of a uniform draw from the range."""
        a, b = (s / 3.6 for s in self.speed_kmh)
        return math.sqrt((a * a + a * b + b * b) / 3.0)


@dataclass(frozen=True, kw_only=True, slots=True)
class MapSpec:
    """The area: a layers file, or a scenario's map placed on the globe.

    Attributes:
        layers: A layers file (see ``hmapsearch hmap build``), relative to the mission; its
            grid cell is replaced by the UAVs' footprint.
        scenario: A scenario's map instead (a file, or a shipped one by name such as
            ``paper/table1``); one cell is one footprint.
        origin_lonlat: With ``scenario``: the map's south-west corner, ``[lon, lat]``.
    """

    layers: str | None = _f(None)
    scenario: str | None = _f(None)
    origin_lonlat: tuple[float, float] | None = _f(None, unit="degrees")

    def __post_init__(self) -> None:
        _str(self.layers, "map.layers", optional=True)
        _str(self.scenario, "map.scenario", optional=True)
        if (self.layers is None) == (self.scenario is None):
            raise HmapsearchError("map: give one of layers or scenario, got layers = "
                                  f"{self.layers!r}, scenario = {self.scenario!r}")
        if self.layers is not None and self.origin_lonlat is not None:
            raise HmapsearchError("map.origin_lonlat applies to map.scenario only (the layers "
                                  f"file places its map); got {list(self.origin_lonlat)!r}")
        if self.scenario is not None:
            if self.origin_lonlat is None:
                raise HmapsearchError("map.origin_lonlat is required with map.scenario: the "
                                      "[lon, lat] of the map's south-west corner")
            _set(self, "origin_lonlat", lonlat(self.origin_lonlat, "map.origin_lonlat"))


@dataclass(frozen=True, kw_only=True, slots=True)
class UavsConfig:
    """The UAVs: one type from several launch points, or a mixed team (``aircraft``).

    Attributes:
        launch: Launch point of each UAV, ``[[lon, lat], ...]``; required unless ``aircraft``
            lists the team.
        speed_ms: Ground speed; one step of the plan is one footprint at this speed.
        altitude_m: Flight altitude above the launch point of the lowest altitude layer (see
            ``altitude_step_m``); with ``fov_deg`` the footprint is taken there.
        footprint_m: Side of the square the sensor sees; one map cell.
        fov_deg: Instead of ``footprint_m``: the sensor's field of view, footprint
            ``2 altitude tan(fov / 2)``.
        endurance_min: Flight time of the sortie, from launch.
        pd: Probability that a look at the target detects it.
        launch_time: When the UAVs take off (ISO 8601 with a zone, or ``now``); the target has
            not been found until then.
        firmware: ``px4`` or ``ardupilot`` (the ``.plan`` files' firmware type).
        vehicle: ``multirotor`` or ``fixedwing`` (the ``.plan`` files' vehicle type).
        finish: How each mission ends: ``rtl`` (return to launch) or ``land`` (a landing at
            the launch point; a fixed-wing flies a landing approach).
        reserve_min: Flight time kept in reserve at the landing; give this or
            ``reserve_pct``.
        reserve_pct: Instead: the reserve as a share of the endurance (default 20 %).
        altitude_step_m: Each UAV flies its own altitude layer, ``altitude_m + i * step``.
        min_separation_m: The least 3-D distance between two UAVs in the air along the
            flown times; a plan that cannot keep it is refused.
        takeoff_interval_s: UAVs that share a launch point take off (and land) in turn, this
            long after one another (:mod:`hmapsearch.field.separation`).
        bank_deg: The bank angle of a fixed-wing's turns (0 to 90, open): its turn radius is
            ``speed² / (g tan bank)``; the routes are flown as curves of that radius.
        aircraft: A mixed team, ``[[uavs.aircraft]]``: per aircraft its ``launch`` and any of
            ``speed_ms``, ``altitude_m``, ``footprint_m`` or ``fov_deg``, ``endurance_min``,
            ``firmware``, ``vehicle``, ``bank_deg``, ``reserve_min`` or ``reserve_pct``
            (the others from ``[uavs]``; the reserve a share of the aircraft's own
            endurance); the map's cell is the smallest footprint (see
            :mod:`hmapsearch.field.team`).
    """

    launch: tuple[tuple[float, float], ...] = _f((), unit="degrees", eq="eq. 8: start cells")
    speed_ms: float = _f(unit="m/s", eq="eq. 8: one cell per step")
    altitude_m: float = _f(unit="m")
    footprint_m: float | None = _f(None, unit="m", eq="§6: one cell = one footprint")
    fov_deg: float | None = _f(None, unit="degrees")
    endurance_min: float = _f(unit="min", eq="§9: horizon")
    pd: float = _f(1.0, unit="1", eq="§6: Pd")
    launch_time: str = _f("now", unit="ISO 8601")
    firmware: str = _f("px4")
    vehicle: str = _f("multirotor")
    finish: str = _f("rtl")
    reserve_min: float | None = _f(None, unit="min")
    reserve_pct: float | None = _f(None, unit="%")
    altitude_step_m: float = _f(10.0, unit="m")
    min_separation_m: float = _f(10.0, unit="m")
    takeoff_interval_s: float = _f(30.0, unit="s")
    bank_deg: float = _f(30.0, unit="degrees", eq="r = v² / (g tan bank)")
    aircraft: tuple[dict, ...] = _f((), eq="§6: one cell = the smallest footprint")

    def __post_init__(self) -> None:
        check_team(self)
        number(self.speed_ms, "uavs.speed_ms", lo=0, lo_open=True, hi=300)
        number(self.altitude_m, "uavs.altitude_m", lo=MIN_ALTITUDE_M, hi=10_000)
        if (self.footprint_m is None) == (self.fov_deg is None):
            raise HmapsearchError("uavs: give one of footprint_m or fov_deg, got footprint_m = "
                                  f"{self.footprint_m!r}, fov_deg = {self.fov_deg!r}")
        if self.footprint_m is not None:
            number(self.footprint_m, "uavs.footprint_m", lo=0, lo_open=True, hi=MAX_FOOTPRINT_M)
        else:
            number(self.fov_deg, "uavs.fov_deg", lo=0, lo_open=True, hi=170)
        number(self.endurance_min, "uavs.endurance_min", lo=0, lo_open=True, hi=MAX_ENDURANCE_MIN)
        number(self.pd, "uavs.pd", lo=0, lo_open=True, hi=1)
        parse_time(self.launch_time, "uavs.launch_time")
        choice(self.firmware, "uavs.firmware", FIRMWARE)
        choice(self.vehicle, "uavs.vehicle", VEHICLES)
        choice(self.finish, "uavs.finish", FINISH)
        check_reserve(self)
        number(self.altitude_step_m, "uavs.altitude_step_m", lo=0, hi=1000)
        number(self.min_separation_m, "uavs.min_separation_m", lo=0, hi=10_000)
        number(self.takeoff_interval_s, "uavs.takeoff_interval_s", lo=0, hi=3600)
        bank(self.bank_deg, "uavs.bank_deg")
        self.fleet()  # every entry's values checked

    @property
    def reserve_s(self) -> float:
        """The reserve in seconds (``reserve_min``, or ``reserve_pct`` of the endurance)."""
        if self.reserve_min is not None:
            return 60.0 * float(self.reserve_min)
        pct = DEFAULT_RESERVE_PCT if self.reserve_pct is None else float(self.reserve_pct)
        return 60.0 * float(self.endurance_min) * pct / 100.0

    def altitude(self, layer: int) -> float:
        """The altitude above the launch point of altitude layer ``layer`` (0: ``altitude_m``)."""
        return float(self.altitude_m) + layer * float(self.altitude_step_m)

    @property
    def team_footprint(self) -> float:
        """The team's footprint side in metres (given, or from the altitude and field of
        view)."""
        if self.footprint_m is not None:
            return float(self.footprint_m)
        return 2.0 * self.altitude_m * math.tan(math.radians(self.fov_deg) / 2.0)

    @property
    def footprint(self) -> float:
        """The map's cell: the smallest footprint of the team (m)."""
        return min(a.footprint_m for a in self.fleet())

    @property
    def launches(self) -> tuple[tuple[float, float], ...]:
        """Every aircraft's launch point."""
        return tuple(a.launch for a in self.fleet())

    def fleet(self) -> tuple[Aircraft, ...]:
        """The aircraft, their values resolved (an entry's own, else the team's)."""
        return fleet(self)


@dataclass(frozen=True, kw_only=True, slots=True)
class DensitySpec:
    """How the density is propagated (SPEC §3-4).

    Attributes:
        hmap_mode: ``barrier`` (the mass-conserving walk) or ``multiply`` (eq. 7).
        eps_rel: ``ε`` of eq. 13 as a fraction of ``c``; default ``1 - pd`` when ``pd < 1``,
            else ``1e-3``: a look with no find keeps that share of the density.
        boundary: ``reflect`` (the target is inside the map) or ``absorb``.
    """

    hmap_mode: str = _f("barrier", eq="eq. 7")
    eps_rel: float | None = _f(None, unit="1", eq="eq. 13")
    boundary: str = _f("reflect", eq="eq. 6")

    def __post_init__(self) -> None:
        choice(self.hmap_mode, "density.hmap_mode", ("multiply", "barrier"))
        if self.eps_rel is not None:
            number(self.eps_rel, "density.eps_rel", lo=0, lo_open=True, hi=1)
        choice(self.boundary, "density.boundary", ("reflect", "absorb"))


@dataclass(frozen=True, kw_only=True, slots=True)
class OutputSpec:
    """What the plan writes.

    Attributes:
        snapshots_min: Minutes after launch at which the density is written (GeoTIFF bands,
            NetCDF times); default launch, each quarter of the sortie, and its end.
    """

    snapshots_min: tuple[float, ...] = _f((), unit="min")

    def __post_init__(self) -> None:
        if not isinstance(self.snapshots_min, (list, tuple)):
            raise HmapsearchError(f"output.snapshots_min must be a list of minutes, got "
                                  f"{self.snapshots_min!r}")
        _set(self, "snapshots_min", tuple(number(v, f"output.snapshots_min[{i}]", lo=0,
                                                 hi=MAX_ENDURANCE_MIN)
                                          for i, v in enumerate(self.snapshots_min)))


SECTIONS: dict[str, type] = {
    "sighting": SightingConfig,
    "target": TargetSpec,
    "map": MapSpec,
    "uavs": UavsConfig,
    "planner": PlannerConfig,
    "density": DensitySpec,
    "output": OutputSpec,
    "segments": SegmentsSpec,
}
REQUIRED = ("sighting", "map", "uavs")


@dataclass(frozen=True, kw_only=True, slots=True)
class Mission:
    """A whole mission (see the module docstring)."""

    name: str = "mission"
    description: str = ""
    sighting: SightingConfig
    target: TargetSpec = field(default_factory=TargetSpec)
    map: MapSpec
    uavs: UavsConfig
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    density: DensitySpec = field(default_factory=DensitySpec)
    output: OutputSpec = field(default_factory=OutputSpec)
    segments: SegmentsSpec = field(default_factory=SegmentsSpec)
    base_dir: str = "."

    def __post_init__(self) -> None:
        _set(self, "name", clean_name(self.name))  # once, for every writer (KML, JSON, ...)
        _set(self, "description", clean_text(self.description, keep="\n\t"))

    def path(self, name: str) -> Path:
        """A path of the mission file, relative to its folder."""
        return Path(self.base_dir) / name

    def times(self) -> tuple[datetime, datetime]:
        """``(sighting, launch)`` as aware UTC datetimes; the launch is pinned when ``now``."""
        launch = parse_time(self.uavs.launch_time, "uavs.launch_time")
        if self.sighting.time is not None:
            seen = parse_time(self.sighting.time, "sighting.time")
        else:
            ago = float(self.sighting.minutes_ago)
            try:
                seen = launch - timedelta(minutes=ago)
            except OverflowError:
                raise HmapsearchError(f"sighting.minutes_ago = {self.sighting.minutes_ago!r} "
                                      f"puts the sighting before the year 1 (the launch is at "
                                      f"{iso(launch)})") from None
        if seen > launch:
            raise HmapsearchError(f"sighting.time {iso(seen)!r} is after uavs.launch_time "
                                  f"{iso(launch)!r}")
        return seen, launch

    def with_launch(self, launch: datetime, count: int | None = None) -> Mission:
        """A copy launching at ``launch`` (the sighting pinned to a time), optionally with only
        the first ``count`` UAVs."""
        seen, _ = self.times()
        sighting = dataclasses.replace(self.sighting, time=iso(seen), minutes_ago=None)
        u = self.uavs
        launches = u.launch if count is None else u.launch[:count]
        aircraft = u.aircraft if count is None else u.aircraft[:count]
        uavs = dataclasses.replace(u, launch_time=iso(launch), launch=launches,
                                   aircraft=aircraft)
        return dataclasses.replace(self, sighting=sighting, uavs=uavs)

    def to_dict(self, relative_to: str | Path | None = None) -> dict[str, Any]:
        """Plain data that :func:`mission_from_dict` reads back: the files it names (layers,
        a scenario file, a planner module) made absolute, or relative to folder
        ``relative_to`` (which then becomes the ``base_dir`` to read them back with); the
        launch time is kept as given (pin it first with ``with_launch``)."""
        import os

        def where(name: str) -> str:
            target = self.path(name).resolve()
            if relative_to is None:
                return str(target)
            try:
                return Path(os.path.relpath(target, Path(relative_to).resolve())).as_posix()
            except ValueError:  # another drive
                return str(target)

        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for key in SECTIONS:
            d = {k: v for k, v in dataclasses.asdict(getattr(self, key)).items()
                 if v is not None}
            out[key] = plain(d)
        m = out["map"]
        if "layers" in m:
            m["layers"] = where(m["layers"])
        if "scenario" in m and self.path(m["scenario"]).exists():
            m["scenario"] = where(m["scenario"])
        if "file" in out["segments"]:
            out["segments"]["file"] = where(out["segments"]["file"])
        if "module" in out["planner"] and out["planner"]["module"].endswith(".py"):
            out["planner"]["module"] = where(out["planner"]["module"])
        return out

    def files(self) -> dict[str, str]:
        """The files the mission names, ``{key: value as given}``: ``map.layers``, a
        ``map.scenario`` that is not a shipped name, a ``planner.module`` file."""
        from hmapsearch.config.catalog import shipped

        out = {}
        if self.map.layers is not None:
            out["map.layers"] = self.map.layers
        if self.map.scenario is not None and shipped(self.map.scenario) is None:
            out["map.scenario"] = self.map.scenario
        if self.segments.file is not None:
            out["segments.file"] = self.segments.file
        module = self.planner.module
        if isinstance(module, str) and module.endswith(".py"):
            out["planner.module"] = module
        return out


def _section(cls: type, table: Any, name: str) -> Any:
    if not isinstance(table, dict):
        raise HmapsearchError(f"[{name}] must be a table, got {table!r}")
    fields = dataclasses.fields(cls)
    known = [f.name for f in fields]
    for key in table:
        if key not in known:
            raise HmapsearchError(f"{name}: unknown key {key!r}; known: {', '.join(known)}")
    for f in fields:
        if f.default is MISSING and f.default_factory is MISSING and f.name not in table:
            raise HmapsearchError(f"{name}.{f.name} is required")
    if cls is PlannerConfig:
        for key in ("name", "map", "module"):
            if key in table and not isinstance(table[key], str):
                raise HmapsearchError(f"planner.{key} must be a string, got {table[key]!r}")
        keywords(table.get("params", {}), "planner.params")
    return cls(**table)


def mission_from_dict(data: dict[str, Any], base_dir: str = ".") -> Mission:
    """Build and validate a mission from parsed TOML."""
    kwargs: dict[str, Any] = top_level(data, "mission", ("name", "description", *SECTIONS))
    for key, cls in SECTIONS.items():
        if key in data:
            kwargs[key] = _section(cls, data[key], key)
        elif key in REQUIRED:
            raise HmapsearchError(f"mission: the [{key}] table is required")
    mission = Mission(base_dir=base_dir, **kwargs)
    mission.times()  # the sighting must not come after the launch
    mission.planner.check(base_dir)  # its class checks the values (the plan builds this one)
    return mission


def load_mission(path: str | Path) -> Mission:
    """Load a mission TOML file.

    Raises:
        HmapsearchError: the file is missing, not TOML, or a value is bad (the message names
            the field and the value).
    """
    return load_toml(path, "mission", mission_from_dict)

