"""A mixed team: ``[[uavs.aircraft]]`` entries, each aircraft with its own launch, speed,
footprint (or altitude and field of view), endurance, firmware, vehicle type and bank angle.

.. code-block:: toml

    [uavs]                        # the team's defaults
    speed_ms = 15
    altitude_m = 60
    footprint_m = 50
    endurance_min = 20
    [[uavs.aircraft]]             # one entry per aircraft: its launch, and what differs
    launch = [25.642, 60.977]
    [[uavs.aircraft]]
    launch = [25.740, 61.025]
    speed_ms = 22
    footprint_m = 150
    vehicle = "fixedwing"

A key an entry leaves out is the team's (``[uavs]``); an entry that gives ``footprint_m`` or
``fov_deg`` replaces both of the team's. With entries, ``uavs.launch`` is not given.

**How the planner handles them [choice].** The map's cell is the smallest footprint; an
aircraft with a larger one looks at the largest odd square of cells its footprint holds
(``r = 3`` for 150 m over 50 m cells; a footprint of 100 m over 50 m cells counts as one cell,
its fringe unclaimed, and the plan says so). The plan's step is the time the fastest aircraft
needs to fly one cell; each aircraft reaches its next cell at the step nearest the time its
flight there takes (:mod:`hmapsearch.field.sortie`), so a slower aircraft moves less often,
and a diagonal or a wide turn takes more steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from hmapsearch.errors import HmapsearchError

FIRMWARE = ("px4", "ardupilot")
VEHICLES = ("multirotor", "fixedwing")
#: The keys an ``[[uavs.aircraft]]`` entry may give.
AIRCRAFT_KEYS = ("launch", "speed_ms", "altitude_m", "footprint_m", "fov_deg", "endurance_min",
                 "firmware", "vehicle", "bank_deg", "reserve_min", "reserve_pct")
#: The reserve when neither ``reserve_min`` nor ``reserve_pct`` is given (% of the endurance).
DEFAULT_RESERVE_PCT = 20.0
#: The longest endurance (min): a week, past the longest sorties flown (a solar aircraft's
#: days); a longer one is a mistyped unit, and its clock past a float's range.
MAX_ENDURANCE_MIN = 7 * 24 * 60.0
#: The lowest altitude (m): a ``.plan`` gives altitudes to the millimetre, and its take-off
#: needs one above the ground.
MIN_ALTITUDE_M = 1.0
#: The widest footprint given in metres: 100 km, the largest grid cell of a layers file.
MAX_FOOTPRINT_M = 100_000.0
#: The widest footprint in cells of the map (the team's smallest footprint): the planner's
#: limit (``vehicles.footprint``).
MAX_FOOTPRINT_CELLS = 99


@dataclass(frozen=True, kw_only=True, slots=True)
class Aircraft:
    """One aircraft of the team, its values resolved.

    Attributes:
        index: Its number in the team (0-based).
        launch: ``(lon, lat)``.
        speed_ms: Ground speed.
        altitude_m: Altitude above the launch point.
        footprint_m: The footprint side.
        endurance_min: Flight time.
        firmware: ``px4`` or ``ardupilot``.
        vehicle: ``multirotor`` or ``fixedwing``.
        bank_deg: The bank angle of its turns (fixed-wing).
        reserve_s: Its reserve (s): ``reserve_min``, or ``reserve_pct`` of its own endurance
            (its entry's, else the team's; default 20 %).
    """

    index: int
    launch: tuple[float, float]
    speed_ms: float
    altitude_m: float
    footprint_m: float
    endurance_min: float
    firmware: str
    vehicle: str
    bank_deg: float
    reserve_s: float = 0.0

    @property
    def fixed_wing(self) -> bool:
        return self.vehicle == "fixedwing"

    @property
    def turn_radius(self) -> float:
        """The radius of its turns (m): ``v² / (g tan bank)`` for a fixed-wing, 0 (sharp
        turns) for a multirotor."""
        from hmapsearch.field.flight import turn_radius

        return turn_radius(self.speed_ms, self.bank_deg) if self.fixed_wing else 0.0

    def cells(self, cell: float) -> int:
        """The side of its footprint in cells of ``cell`` metres: the largest odd number of
        whole cells it holds, to 1 % of a cell (at least 1)."""
        n = math.floor(self.footprint_m / cell + 0.01)
        return max(1, n if n % 2 else n - 1)


def lonlat(value: Any, name: str) -> tuple[float, float]:
    """``[lon, lat]`` in degrees."""
    from hmapsearch.common.validate import pair

    lon, lat = pair(value, name)
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise HmapsearchError(f"{name} must be [lon, lat] in degrees, got {list(value)!r}")
    return (lon, lat)


def footprint(entry: dict[str, Any], team: Any, name: str) -> float:
    """The footprint of an entry: its own ``footprint_m`` or ``fov_deg`` (at its altitude), or
    the team's."""
    from hmapsearch.common.validate import number

    fp, fov = entry.get("footprint_m"), entry.get("fov_deg")
    if fp is not None and fov is not None:
        raise HmapsearchError(f"{name}: give one of footprint_m or fov_deg, got footprint_m = "
                              f"{fp!r}, fov_deg = {fov!r}")
    alt = entry.get("altitude_m", team.altitude_m)
    if fp is not None:
        return number(fp, f"{name}.footprint_m", lo=0, lo_open=True, hi=MAX_FOOTPRINT_M)
    if fov is not None:
        number(fov, f"{name}.fov_deg", lo=0, lo_open=True, hi=170)
        return 2.0 * alt * math.tan(math.radians(fov) / 2.0)
    if team.footprint_m is None and "altitude_m" in entry:  # the team's fov at this altitude
        return 2.0 * alt * math.tan(math.radians(team.fov_deg) / 2.0)
    return team.team_footprint


def check_entry(entry: Any, i: int) -> dict[str, Any]:
    """An ``[[uavs.aircraft]]`` entry as a dict of known keys, with a launch."""
    name = f"uavs.aircraft[{i}]"
    if not isinstance(entry, dict):
        raise HmapsearchError(f"{name} must be a table, got {entry!r}")
    for key in entry:
        if key not in AIRCRAFT_KEYS:
            raise HmapsearchError(f"{name}: unknown key {key!r}; known: "
                                  f"{', '.join(AIRCRAFT_KEYS)}")
    if "launch" not in entry:
        raise HmapsearchError(f"{name}.launch is required: the [lon, lat] it takes off from")
    return dict(entry)


def bank(value: Any, name: str) -> float:
    """A bank angle in (0, 90) degrees."""
    from hmapsearch.common.validate import number

    v = number(value, name, lo=0, lo_open=True, hi=90)
    if v >= 90:
        raise HmapsearchError(f"{name} must be < 90 (a bank of 90 degrees holds no level "
                              f"turn), got {value!r}")
    return v


def reserve_seconds(entry: dict[str, Any], team: Any, endurance_min: float, name: str) -> float:
    """An aircraft's reserve (s): its entry's ``reserve_min`` or ``reserve_pct`` (one of them
    replaces both of the team's), else the team's; a share of its own endurance."""
    mins, pct = team.reserve_min, team.reserve_pct
    if "reserve_min" in entry or "reserve_pct" in entry:
        mins, pct = entry.get("reserve_min"), entry.get("reserve_pct")
        check_reserve(_Reserve(mins, pct, endurance_min), name)
    elif mins is not None and mins >= endurance_min:
        raise HmapsearchError(f"{name}: the team's uavs.reserve_min ({mins:g}) must be < its "
                              f"endurance_min ({endurance_min:g})")
    if mins is not None:
        return 60.0 * float(mins)
    return 60.0 * float(endurance_min) * (DEFAULT_RESERVE_PCT if pct is None else pct) / 100.0


@dataclass(frozen=True)
class _Reserve:
    reserve_min: Any
    reserve_pct: Any
    endurance_min: float


def fleet(u: Any) -> tuple[Aircraft, ...]:
    """The aircraft of ``u`` (a :class:`hmapsearch.field.mission.UavsConfig`), their values
    resolved: an entry's own, else the team's."""
    from hmapsearch.common.validate import choice, number

    if not u.aircraft:
        return tuple(Aircraft(index=i, launch=ll, speed_ms=float(u.speed_ms),
                              altitude_m=float(u.altitude_m), footprint_m=u.team_footprint,
                              endurance_min=float(u.endurance_min), firmware=u.firmware,
                              vehicle=u.vehicle, bank_deg=float(u.bank_deg),
                              reserve_s=reserve_seconds({}, u, float(u.endurance_min), "uavs"))
                     for i, ll in enumerate(u.launch))
    out = []
    for i, e in enumerate(u.aircraft):
        name = f"uavs.aircraft[{i}]"
        get = e.get
        endurance = number(get("endurance_min", u.endurance_min), f"{name}.endurance_min",
                           lo=0, lo_open=True, hi=MAX_ENDURANCE_MIN)
        out.append(Aircraft(
            index=i, launch=lonlat(e["launch"], f"{name}.launch"),
            speed_ms=number(get("speed_ms", u.speed_ms), f"{name}.speed_ms", lo=0,
                            lo_open=True, hi=300),
            altitude_m=number(get("altitude_m", u.altitude_m), f"{name}.altitude_m",
                              lo=MIN_ALTITUDE_M, hi=10_000),
            footprint_m=footprint(e, u, name),
            endurance_min=endurance, reserve_s=reserve_seconds(e, u, endurance, name),
            firmware=choice(get("firmware", u.firmware), f"{name}.firmware", FIRMWARE),
            vehicle=choice(get("vehicle", u.vehicle), f"{name}.vehicle", VEHICLES),
            bank_deg=bank(get("bank_deg", u.bank_deg), f"{name}.bank_deg")))
    check_widths(out, u)
    return tuple(out)


def _footprint_key(entry: dict[str, Any], team: Any, i: int) -> tuple[str, Any]:
    """The key that gives aircraft ``i`` its footprint, and its value."""
    for key in ("footprint_m", "fov_deg"):
        if key in entry:
            return f"uavs.aircraft[{i}].{key}", entry[key]
    if team.footprint_m is not None:
        return "uavs.footprint_m", team.footprint_m
    return "uavs.fov_deg", team.fov_deg


def check_widths(fleet: list[Aircraft], team: Any) -> None:
    """Refuse an aircraft whose footprint spans more than :data:`MAX_FOOTPRINT_CELLS` cells
    of the map (the team's smallest footprint), naming the key that gives it."""
    cell = min(a.footprint_m for a in fleet)
    for a in fleet:
        ratio = a.footprint_m / cell
        if ratio + 0.01 >= MAX_FOOTPRINT_CELLS + 2:  # Aircraft.cells would pass the limit
            key, value = _footprint_key(team.aircraft[a.index], team, a.index)
            raise HmapsearchError(
                f"{key} = {value!r} gives aircraft {a.index} a footprint of "
                f"{a.footprint_m:g} m, {ratio:.4g} cells of the map (the team's smallest "
                f"footprint, {cell:g} m); at most {MAX_FOOTPRINT_CELLS}: give it a smaller "
                "footprint, or the smallest a larger one")


def check_reserve(u: Any, name: str = "uavs") -> None:
    """``reserve_min`` or ``reserve_pct`` of ``u`` (``[uavs]`` or an entry: ``name``), at most
    one, below the endurance."""
    from hmapsearch.common.validate import number

    if u.reserve_min is not None and u.reserve_pct is not None:
        raise HmapsearchError(f"{name}: give one of reserve_min or reserve_pct, got "
                              f"reserve_min = {u.reserve_min!r}, reserve_pct = "
                              f"{u.reserve_pct!r}")
    if u.reserve_min is not None:
        number(u.reserve_min, f"{name}.reserve_min", lo=0)
        if u.reserve_min >= u.endurance_min:
            raise HmapsearchError(f"{name}.reserve_min must be < {name}.endurance_min "
                                  f"({u.endurance_min:g}), got {u.reserve_min!r}")
    if u.reserve_pct is not None:
        number(u.reserve_pct, f"{name}.reserve_pct", lo=0)
        if u.reserve_pct >= 100:
            raise HmapsearchError(f"{name}.reserve_pct must be < 100, got "
                                  f"{u.reserve_pct!r}")


def check_team(u: Any) -> None:
    """``uavs.launch`` or ``[[uavs.aircraft]]`` (one of them, at most 64 UAVs), each entry
    checked; the launch points set as ``(lon, lat)`` tuples."""
    if not isinstance(u.aircraft, (list, tuple)):
        raise HmapsearchError(f"uavs.aircraft must be [[uavs.aircraft]] tables, got "
                              f"{u.aircraft!r}")
    object.__setattr__(u, "aircraft", tuple(check_entry(e, i) for i, e in enumerate(u.aircraft)))
    if u.aircraft and u.launch:
        raise HmapsearchError("uavs.launch and [[uavs.aircraft]] both given: with aircraft "
                              "entries each gives its own launch")
    if u.aircraft:
        if len(u.aircraft) > 64:
            raise HmapsearchError(f"uavs.aircraft lists {len(u.aircraft)} aircraft; at "
                                  "most 64")
    elif isinstance(u.launch, (list, tuple)) and not u.launch:
        raise HmapsearchError("uavs.launch is required: [[lon, lat], ...] per UAV (or "
                              "[[uavs.aircraft]] entries, each with its launch)")
    elif not isinstance(u.launch, (list, tuple)):
        raise HmapsearchError(f"uavs.launch must list [lon, lat] per UAV, got "
                              f"{u.launch!r}")
    elif len(u.launch) > 64:
        raise HmapsearchError(f"uavs.launch lists {len(u.launch)} UAVs; at most 64")
    object.__setattr__(u, "launch", tuple(lonlat(p, f"uavs.launch[{i}]")
                                             for i, p in enumerate(u.launch)))
