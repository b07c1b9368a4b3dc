"""A check of ``.plan`` files: QGroundControl's plan schema and the MAVLink command table.

``hmapsearch check-plan FILE|FOLDER ...`` (and the tests) run :func:`check_document` on each
file: the document's structure (QGC developer guide, "Plan File Format": keys, types,
versions, the home position), each item against :data:`COMMANDS` (the MAVLink ``common.xml``
definition of each command this package writes: its id, the frames it is given in, the
meaning and range of each of its seven parameters, and which must be empty), and the mission
as a whole: a take-off first, exactly one, to an altitude above home; a return-to-launch or a
landing at the home position last; a fixed-wing landing sequence where a fixed-wing lands;
``doJumpId`` numbering the items from 1. Each problem is one line naming the item and the
parameter.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hmapsearch.common.guards import check_json_memory
from hmapsearch.errors import HmapsearchError

#: A home position and a landing point are one place within this distance (m).
HOME_TOLERANCE_M = 1.0
#: ``MAV_AUTOPILOT`` and ``MAV_TYPE`` values a plan may name (common.xml).
AUTOPILOTS = {0: "generic", 3: "ArduPilot", 12: "PX4"}
VEHICLE_TYPES = {1: "fixed wing", 2: "quadrotor", 13: "hexarotor", 14: "octorotor"}
FRAMES = {2: "MAV_FRAME_MISSION", 3: "MAV_FRAME_GLOBAL_RELATIVE_ALT"}


def _empty(v) -> bool:
    return v == 0


def _yaw(v) -> bool:  # NaN (written null): the autopilot's yaw mode
    return v is None or (_num(v) and -360.0 <= v <= 360.0)


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _ge0(v) -> bool:
    return _num(v) and v >= 0


def _lat(v) -> bool:
    return _num(v) and -90.0 <= v <= 90.0 and v != 0


def _lon(v) -> bool:
    return _num(v) and -180.0 <= v <= 180.0 and v != 0


def _alt_above(v) -> bool:
    return _num(v) and 0 < v <= 10_000


@dataclass(frozen=True)
class Param:
    """One parameter: its meaning (common.xml) and the test a value must pass."""

    meaning: str
    ok: Callable[[object], bool]
    rule: str


EMPTY = Param("empty", _empty, "0")
YAW = Param("yaw, deg (NaN: the autopilot's yaw mode)", _yaw, "null or -360..360")
LAT = Param("latitude, deg", _lat, "-90..90, not 0")
LON = Param("longitude, deg", _lon, "-180..180, not 0")


@dataclass(frozen=True)
class Command:
    """A MAVLink command: id, name, the frames it is written in, its seven parameters."""

    id: int
    name: str
    frames: tuple[int, ...]
    params: tuple[Param, ...]


COMMANDS = {c.id: c for c in (
    Command(16, "MAV_CMD_NAV_WAYPOINT", (3,), (
        Param("hold, s (ignored by fixed wing)", _ge0, ">= 0"),
        Param("acceptance radius, m", _ge0, ">= 0"),
        Param("pass radius, m (0: through the waypoint)", _empty, "0 (fly through)"),
        YAW, LAT, LON, Param("altitude, m above home", _alt_above, "> 0"))),
    Command(19, "MAV_CMD_NAV_LOITER_TIME", (3,), (
        Param("loiter time, s", lambda v: _num(v) and v > 0, "> 0"),
        EMPTY, Param("loiter radius, m (0: the default)", _num, "a number"),
        Param("exit xtrack location", lambda v: v in (0, 1), "0 or 1"), LAT, LON,
        Param("altitude, m above home", _alt_above, "> 0"))),
    Command(20, "MAV_CMD_NAV_RETURN_TO_LAUNCH", (2,), (EMPTY,) * 7),
    Command(21, "MAV_CMD_NAV_LAND", (3,), (
        Param("abort altitude, m (0: the default)", _ge0, ">= 0"),
        Param("precision land mode (0: off)", lambda v: v in (0, 1, 2), "0, 1 or 2"),
        EMPTY, YAW, LAT, LON,
        Param("landing altitude, m (the ground in the frame)", _empty, "0 (home's ground)"))),
    Command(22, "MAV_CMD_NAV_TAKEOFF", (3,), (
        Param("minimum pitch, deg (fixed wing)", lambda v: _num(v) and 0 <= v <= 45, "0..45"),
        EMPTY, Param("option flags", _empty, "0"), YAW, LAT, LON,
        Param("altitude, m above home", _alt_above, "> 0"))),
    Command(31, "MAV_CMD_NAV_LOITER_TO_ALT", (3,), (
        Param("heading required (leave towards the next waypoint)", lambda v: v in (0, 1),
              "0 or 1"),
        Param("loiter radius, m (fixed wing)", lambda v: _num(v) and v != 0, "non-zero"),
        EMPTY, Param("exit xtrack location", lambda v: v in (0, 1), "0 or 1"), LAT, LON,
        Param("altitude, m above home", _alt_above, "> 0"))),
    Command(189, "MAV_CMD_DO_LAND_START", (2,), (
        EMPTY, EMPTY, EMPTY, EMPTY, LAT, LON, EMPTY)),
)}
TAKEOFF, WAYPOINT, RTL, LAND, LOITER_TO_ALT, LAND_START = 22, 16, 20, 21, 31, 189
ITEM_KEYS = {"autoContinue", "command", "doJumpId", "frame", "params", "type"}
POSITION_KEYS = {"AMSLAltAboveTerrain", "Altitude", "AltitudeMode"}


def _metres(lat0: float, lon0: float, lat1: float, lon1: float) -> float:
    k = 6_371_008.8 * math.pi / 180.0
    return math.hypot((lat1 - lat0) * k, (lon1 - lon0) * k * math.cos(math.radians(lat0)))


def _check_top(doc) -> list[str]:
    if not isinstance(doc, dict):
        return [f"the document is a {type(doc).__name__}, not a JSON object"]
    bad = []
    for key, want in (("fileType", "Plan"), ("version", 1), ("groundStation", None)):
        if key not in doc or (want is not None and doc[key] != want):
            bad.append(f"{key} must be {want!r}, got {doc.get(key)!r}" if want is not None
                       else f"{key} is missing")
    for key, inner in (("geoFence", ("circles", "polygons")), ("rallyPoints", ("points",))):
        part = doc.get(key)
        if not isinstance(part, dict) or part.get("version") != 2 or any(
                not isinstance(part.get(k), list) for k in inner):
            bad.append(f"{key} must be an object with version 2 and lists {', '.join(inner)}")
    return bad


def _check_mission(m) -> list[str]:
    if not isinstance(m, dict):
        return ["mission must be an object"]
    bad = []
    if m.get("version") != 2:
        bad.append(f"mission.version must be 2, got {m.get('version')!r}")
    if m.get("firmwareType") not in AUTOPILOTS:
        bad.append(f"mission.firmwareType {m.get('firmwareType')!r} is not a MAV_AUTOPILOT "
                   f"this package writes ({sorted(AUTOPILOTS)})")
    if m.get("vehicleType") not in VEHICLE_TYPES:
        bad.append(f"mission.vehicleType {m.get('vehicleType')!r} is not a MAV_TYPE of an "
                   f"aircraft ({sorted(VEHICLE_TYPES)})")
    for key in ("cruiseSpeed", "hoverSpeed"):
        if not (_num(m.get(key)) and m[key] > 0):
            bad.append(f"mission.{key} must be a speed > 0 m/s, got {m.get(key)!r}")
    home = m.get("plannedHomePosition")
    if not (isinstance(home, list) and len(home) == 3 and _lat(home[0]) and _lon(home[1])
            and _num(home[2])):
        bad.append(f"mission.plannedHomePosition must be [lat, lon, alt AMSL], got {home!r}")
    if not isinstance(m.get("items"), list) or not m["items"]:
        bad.append("mission.items must be a non-empty list")
    return bad


def check_item(i: int, item) -> list[str]:
    """The problems of item ``i`` (0-based) against the command table."""
    where = f"item {i + 1}"
    if not isinstance(item, dict):
        return [f"{where} is not an object"]
    missing = ITEM_KEYS - set(item)
    if missing:
        return [f"{where} lacks {', '.join(sorted(missing))}"]
    if item["type"] != "SimpleItem":
        return [f"{where}: type {item['type']!r}: only SimpleItem is written"]
    cmd = COMMANDS.get(item["command"])
    if cmd is None:
        return [f"{where}: command {item['command']!r} is not in the table"]
    where = f"{where} ({cmd.name})"
    bad = []
    if item["frame"] not in cmd.frames:
        bad.append(f"{where}: frame {item['frame']!r} must be "
                   f"{' or '.join(f'{f} ({FRAMES[f]})' for f in cmd.frames)}")
    if item["autoContinue"] is not True:
        bad.append(f"{where}: autoContinue must be true")
    params = item["params"]
    if not isinstance(params, list) or len(params) != 7:
        return [*bad, f"{where}: params must be a list of 7, got {params!r}"]
    for k, (p, v) in enumerate(zip(cmd.params, params, strict=True)):
        if not p.ok(v):
            bad.append(f"{where}: param{k + 1} ({p.meaning}) must be {p.rule}, got {v!r}")
    if item["frame"] == 3:
        if not POSITION_KEYS <= set(item):
            bad.append(f"{where}: a positioned item needs {', '.join(sorted(POSITION_KEYS))}")
        elif item["Altitude"] != params[6] or item["AltitudeMode"] != 1:
            bad.append(f"{where}: Altitude must equal param7 with AltitudeMode 1 (relative to "
                       f"home), got {item['Altitude']!r}, {item['AltitudeMode']!r}")
    return bad


def _check_sequence(items: list, home, vehicle) -> list[str]:
    cmds = [it.get("command") if isinstance(it, dict) else None for it in items]
    bad = [f"item {i + 1}: doJumpId must be {i + 1}, got {it.get('doJumpId')!r}"
           for i, it in enumerate(items) if isinstance(it, dict) and it.get("doJumpId") != i + 1]
    if cmds[0] != TAKEOFF:
        bad.append(f"item 1 must be MAV_CMD_NAV_TAKEOFF (22), got {cmds[0]!r}")
    if cmds.count(TAKEOFF) != 1:
        bad.append(f"the mission must take off once, it has {cmds.count(TAKEOFF)} take-offs")
    if cmds[-1] not in (RTL, LAND):
        bad.append(f"the last item must be MAV_CMD_NAV_RETURN_TO_LAUNCH (20) or "
                   f"MAV_CMD_NAV_LAND (21), got {cmds[-1]!r}")
    ends = [i for i, c in enumerate(cmds) if c in (RTL, LAND)]
    if ends and ends[0] != len(cmds) - 1:
        bad.append(f"item {ends[0] + 1} ends the mission before its last item")
    if WAYPOINT not in cmds:
        bad.append("the mission has no waypoint")
    if cmds[-1] == LAND and isinstance(home, list) and len(home) == 3:
        p = items[-1]["params"]
        if _num(p[4]) and _num(p[5]) and _num(home[0]) and _num(home[1]):
            d = _metres(home[0], home[1], p[4], p[5])
            if d > HOME_TOLERANCE_M:
                bad.append(f"item {len(cmds)}: the landing is {d:.1f} m from the home position")
    if cmds[-1] == LAND and vehicle == 1 and cmds[-3:-1] != [LAND_START, LOITER_TO_ALT]:
        bad.append("a fixed-wing landing must be DO_LAND_START (189), NAV_LOITER_TO_ALT (31), "
                   "NAV_LAND (21)")
    if LAND_START in cmds and cmds[-3:] != [LAND_START, LOITER_TO_ALT, LAND]:
        bad.append("DO_LAND_START (189) must begin the landing sequence at the mission's end")
    return bad


def check_document(doc) -> list[str]:
    """Every problem of a ``.plan`` document, one line each (empty: it passes)."""
    bad = _check_top(doc)
    if bad and not isinstance(doc, dict):
        return bad
    m = doc.get("mission")
    mission_bad = _check_mission(m)
    bad += mission_bad
    if not isinstance(m, dict) or not isinstance(m.get("items"), list) or not m["items"]:
        return bad
    for i, item in enumerate(m["items"]):
        bad += check_item(i, item)
    return bad + _check_sequence(m["items"], m.get("plannedHomePosition"),
                                 m.get("vehicleType"))


def describe(doc: dict) -> str:
    """One line: what a passing document holds."""
    m = doc["mission"]
    cmds = [it["command"] for it in m["items"]]
    names = {TAKEOFF: "take-off", RTL: "return to launch", LAND: "landing at home"}
    return (f"{AUTOPILOTS[m['firmwareType']]} {VEHICLE_TYPES[m['vehicleType']]}: take-off to "
            f"{m['items'][0]['params'][6]:g} m, {cmds.count(WAYPOINT)} waypoints, "
            f"{names[cmds[-1]]}")


def plan_files(paths) -> list[Path]:
    """The ``.plan`` files of the given files and folders (a folder's, sorted).

    Raises:
        HmapsearchError: a path that does not exist, or a folder without ``.plan`` files.
    """
    out = []
    for given in paths:
        p = Path(given)
        if p.is_dir():
            found = sorted(p.glob("*.plan"))
            if not found:
                raise HmapsearchError(f"check-plan: {str(p)!r} holds no .plan file")
            out += found
        elif p.is_file():
            out.append(p)
        elif p.exists():
            raise HmapsearchError(f"check-plan: {str(p)!r} is not a regular file (a device "
                                  "or a pipe): name a .plan file or a folder")
        else:
            raise HmapsearchError(f"check-plan: {str(p)!r} does not exist")
    return out


def check_file(path: Path) -> tuple[list[str], dict | None]:
    """``(problems, document)`` of a ``.plan`` file; an unreadable file is one problem."""
    try:
        check_json_memory(path, "reading it", "a mission's .plan file is far smaller")
        doc = json.loads(path.read_text(encoding="utf-8"))
    except HmapsearchError as exc:
        return [str(exc)], None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return [f"not a readable JSON file: {exc}"], None
    except RecursionError:
        return ["not a readable JSON file: nested too deeply to read"], None
    return check_document(doc), doc


def run_check(paths) -> int:
    """``check-plan``: print each file's verdict; 0 when every file passes, else 1."""
    failed = 0
    for path in plan_files(paths):
        bad, doc = check_file(path)
        if bad:
            failed += 1
            print(f"FAIL {path}: {len(bad)} problem(s)")
            for line in bad:
                print(f"  {line}")
        else:
            print(f"ok   {path}: {describe(doc)}")
    return 1 if failed else 0
