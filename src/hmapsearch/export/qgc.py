"""QGroundControl ``.plan`` missions (JSON), following QGC's documented plan-file format.

The file (QGroundControl developer guide, "Plan File Format"): ``fileType = "Plan"``,
``version = 1``, ``groundStation``, a ``mission`` (``version = 2``, ``firmwareType`` as MAVLink
``MAV_AUTOPILOT``, ``vehicleType`` as ``MAV_TYPE``, ``cruiseSpeed``, ``hoverSpeed``,
``plannedHomePosition = [lat, lon, alt AMSL]`` and ``items``), an empty ``geoFence`` and
``rallyPoints``. Every item is a ``SimpleItem`` whose ``params`` are the MAVLink command's
seven (``common.xml``; a NaN yaw is written ``null``, as QGC does); positions in
``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (3), the altitude relative to the home position:

1. ``MAV_CMD_NAV_TAKEOFF`` (22) to the UAV's altitude: ``[pitch, 0, 0, yaw, lat, lon, alt]``,
   at the launch point for a multirotor (it climbs vertically; the pitch is unused, 0); for a
   fixed-wing at the end of its climb-out, with a 15° minimum pitch (PX4 flies towards the
   take-off waypoint; ArduPlane climbs on its heading and ignores the position).
2. ``MAV_CMD_NAV_WAYPOINT`` (16) per turn of the search leg: ``[hold s, acceptance radius m,
   pass radius m (0: through), yaw, lat, lon, alt]``; the first one holds a multirotor until
   the search's start.
3. A UAV that waits for its shared launch point to clear holds over it at its altitude with
   ``MAV_CMD_NAV_LOITER_TIME`` (19: ``[time s, 0 (empty), radius m (0: the default),
   0 (exit at the centre), lat, lon, alt]``), over the approach's start for a fixed-wing that lands.
4. The finish: ``MAV_CMD_NAV_RETURN_TO_LAUNCH`` (20, every param empty, ``MAV_FRAME_MISSION``
   = 2); or ``MAV_CMD_NAV_LAND`` (21) at the launch point, ``[abort altitude 0 (the
   default), precision mode 0 (off), 0, yaw, lat, lon, 0 (the ground)]``; a fixed-wing lands
   through the sequence both firmwares use: ``MAV_CMD_DO_LAND_START`` (189, its position the
   approach's), ``MAV_CMD_NAV_LOITER_TO_ALT`` (31: ``[1 (leave heading to the next waypoint),
   radius m, 0, 0 (exit at the centre), lat, lon, approach altitude]``) and ``NAV_LAND``.

:mod:`hmapsearch.export.plancheck` checks a document against this and the command table.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from hmapsearch.common.outputs import write_text
from hmapsearch.errors import HmapsearchError

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LOITER_TO_ALT = 31
MAV_CMD_DO_LAND_START = 189
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
ALTITUDE_MODE_RELATIVE = 1  # QGC's AltitudeMode: relative to the launch (home) altitude
FIRMWARE_TYPE = {"px4": 12, "ardupilot": 3}  # MAV_AUTOPILOT_PX4, MAV_AUTOPILOT_ARDUPILOTMEGA
VEHICLE_TYPE = {"multirotor": 2, "fixedwing": 1}  # MAV_TYPE_QUADROTOR, MAV_TYPE_FIXED_WING
#: A fixed-wing's minimum take-off pitch (degrees, ``NAV_TAKEOFF`` param 1).
FW_TAKEOFF_PITCH = 15.0


def _item(seq: int, command: int, params: list, *, frame: int = MAV_FRAME_GLOBAL_RELATIVE_ALT
          ) -> dict:
    item = {"autoContinue": True, "command": command, "doJumpId": seq, "frame": frame,
            "params": params, "type": "SimpleItem"}
    if frame == MAV_FRAME_GLOBAL_RELATIVE_ALT:
        item.update({"AMSLAltAboveTerrain": None, "Altitude": params[6],
                     "AltitudeMode": ALTITUDE_MODE_RELATIVE})
    return dict(sorted(item.items()))


def waypoint_item(seq: int, lat: float, lon: float, alt: float, *, hold: float = 0.0,
                  acceptance: float = 0.0) -> dict:
    """One ``SimpleItem``: ``MAV_CMD_NAV_WAYPOINT`` at ``alt`` metres above home."""
    return _item(seq, MAV_CMD_NAV_WAYPOINT,
                 [hold, acceptance, 0.0, None, round(lat, 8), round(lon, 8), alt])


def _finish_items(seq: int, finish: str, vehicle: str, home: tuple[float, float, float],
                  approach: tuple[float, float, float, float] | None) -> list[dict]:
    if finish == "rtl":
        return [_item(seq, MAV_CMD_NAV_RETURN_TO_LAUNCH, [0.0] * 7, frame=MAV_FRAME_MISSION)]
    land = _item(seq, MAV_CMD_NAV_LAND,
                 [0.0, 0.0, 0.0, None, round(home[1], 8), round(home[0], 8), 0.0])
    if vehicle == "multirotor":
        return [land]
    if approach is None:
        raise HmapsearchError("a fixed-wing landing needs its approach point")
    lon, lat, alt, radius = approach
    start = _item(seq, MAV_CMD_DO_LAND_START,
                  [0.0, 0.0, 0.0, 0.0, round(lat, 8), round(lon, 8), 0.0],
                  frame=MAV_FRAME_MISSION)
    loiter = _item(seq + 1, MAV_CMD_NAV_LOITER_TO_ALT,
                   [1.0, round(radius, 1), 0.0, 0.0, round(lat, 8), round(lon, 8), alt])
    land["doJumpId"] = seq + 2
    return [start, loiter, land]


def plan_document(lonlat: Sequence[tuple[float, float]], altitude: float,
                  home: tuple[float, float, float], *, speed: float, firmware: str = "px4",
                  vehicle: str = "multirotor", acceptance: float = 0.0, hold: float = 0.0,
                  takeoff: tuple[float, float] | None = None, finish: str = "rtl",
                  approach: tuple[float, float, float, float] | None = None,
                  land_hold: float = 0.0) -> dict:
    """The ``.plan`` document of one vehicle: take-off, the search leg, the finish.

    Args:
        lonlat: The search leg's waypoints, ``(lon, lat)`` in degrees.
        altitude: Their altitude above home, metres (the take-off's too).
        home: ``(lon, lat, alt AMSL)`` of the launch point.
        speed: Cruise (and hover) speed, m/s.
        firmware: ``px4`` or ``ardupilot``.
        vehicle: ``multirotor`` or ``fixedwing``.
        acceptance: Waypoint acceptance radius, metres (0: the autopilot's default).
        hold: A multirotor's hold at the first waypoint, seconds.
        takeoff: A fixed-wing's take-off waypoint ``(lon, lat)`` (default the launch point).
        finish: ``rtl`` or ``land`` (at the launch point).
        approach: A fixed-wing landing's approach ``(lon, lat, alt above home, loiter
            radius)``.
        land_hold: Seconds to hold over home (or the approach) before the finish, waiting
            for a shared launch point to clear.
    """
    if not lonlat:
        raise HmapsearchError("a .plan mission needs at least one waypoint")
    if firmware not in FIRMWARE_TYPE or vehicle not in VEHICLE_TYPE:
        raise HmapsearchError(f"uavs.firmware/vehicle: unknown {firmware!r}/{vehicle!r}")
    if finish not in ("rtl", "land"):
        raise HmapsearchError(f"uavs.finish: unknown {finish!r}")
    alt = round(float(altitude), 3)
    tlon, tlat = takeoff if takeoff is not None else home[:2]
    pitch = FW_TAKEOFF_PITCH if vehicle == "fixedwing" else 0.0
    items = [_item(1, MAV_CMD_NAV_TAKEOFF,
                   [pitch, 0.0, 0.0, None, round(tlat, 8), round(tlon, 8), alt])]
    for i, (lon, lat) in enumerate(lonlat):
        wait = round(float(hold), 1) if i == 0 and vehicle == "multirotor" else 0.0
        items.append(waypoint_item(i + 2, lat, lon, alt, hold=wait, acceptance=acceptance))
    if land_hold > 0.0:
        lon, lat = approach[:2] if approach is not None else home[:2]
        items.append(_item(len(items) + 1, MAV_CMD_NAV_LOITER_TIME,
                           [round(float(land_hold), 1), 0.0, 0.0, 0.0, round(lat, 8),
                            round(lon, 8), alt]))
    items += _finish_items(len(items) + 1, finish, vehicle, home, approach)
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": float(speed),
            "firmwareType": FIRMWARE_TYPE[firmware],
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "hoverSpeed": float(speed),
            "items": items,
            "plannedHomePosition": [round(home[1], 8), round(home[0], 8), round(home[2], 3)],
            "vehicleType": VEHICLE_TYPE[vehicle],
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


def write_plan_file(path: str | Path, doc: dict) -> Path:
    """Write a ``.plan`` document (QGC's own layout: 4-space indent), atomically."""
    return write_text(path, json.dumps(doc, indent=4, allow_nan=False) + "\n")
