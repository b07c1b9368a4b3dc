"""QGroundControl ``.plan`` missions (JSON), following QGC's documented plan-file format.

The file (QGroundControl developer guide, "Plan File Format"): ``fileType = "Plan"``,
``version = 1``, ``groundStation``, a ``mission`` (``version = 2``, ``firmwareType`` as MAVLink
``MAV_AUTOPILOT``, ``vehicleType`` as ``MAV_TYPE``, ``cruiseSpeed``, ``hoverSpeed``,
``plannedHomePosition = [lat, lon, alt AMSL]`` and ``items``), an empty ``geoFence`` and
``rallyPoints``. Every item is a ``SimpleItem`` ``MAV_CMD_NAV_WAYPOINT`` (16) in
``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (3): ``params = [hold s, acceptance radius m, pass radius m,
yaw (NaN, written null), lat, lon, alt]``, the altitude relative to the home position.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from hmapsearch.errors import HmapsearchError
from hmapsearch.outputs import write_text

MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
ALTITUDE_MODE_RELATIVE = 1  # QGC's AltitudeMode: relative to the launch (home) altitude
FIRMWARE_TYPE = {"px4": 12, "ardupilot": 3}  # MAV_AUTOPILOT_PX4, MAV_AUTOPILOT_ARDUPILOTMEGA
VEHICLE_TYPE = {"multirotor": 2, "fixedwing": 1}  # MAV_TYPE_QUADROTOR, MAV_TYPE_FIXED_WING


def waypoint_item(seq: int, lat: float, lon: float, alt: float, *, hold: float = 0.0,
                  acceptance: float = 0.0) -> dict:
    """One ``SimpleItem``: ``MAV_CMD_NAV_WAYPOINT`` at ``alt`` metres above home."""
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": alt,
        "AltitudeMode": ALTITUDE_MODE_RELATIVE,
        "autoContinue": True,
        "command": MAV_CMD_NAV_WAYPOINT,
        "doJumpId": seq,
        "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
        "params": [hold, acceptance, 0.0, None, round(lat, 8), round(lon, 8), alt],
        "type": "SimpleItem",
    }


def plan_document(lonlat: Sequence[tuple[float, float]], altitude: float,
                  home: tuple[float, float, float], *, speed: float, firmware: str = "px4",
                  vehicle: str = "multirotor", acceptance: float = 0.0) -> dict:
    """The ``.plan`` document of one vehicle.

    Args:
        lonlat: The waypoints, ``(lon, lat)`` in degrees.
        altitude: Their altitude above home, metres.
        home: ``(lon, lat, alt AMSL)`` of the launch point.
        speed: Cruise (and hover) speed, m/s.
        firmware: ``px4`` or ``ardupilot``.
        vehicle: ``multirotor`` or ``fixedwing``.
        acceptance: Waypoint acceptance radius, metres (0: the autopilot's default).
    """
    if not lonlat:
        raise HmapsearchError("a .plan mission needs at least one waypoint")
    if firmware not in FIRMWARE_TYPE or vehicle not in VEHICLE_TYPE:
        raise HmapsearchError(f"uavs.firmware/vehicle: unknown {firmware!r}/{vehicle!r}")
    alt = round(float(altitude), 3)
    items = [waypoint_item(i + 1, lat, lon, alt, acceptance=acceptance)
             for i, (lon, lat) in enumerate(lonlat)]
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
