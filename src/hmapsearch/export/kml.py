"""KML of a plan, with simplekml (the optional ``field`` extra).

One folder per UAV: the route as a ``LineString`` (altitude relative to the ground, with the
sortie's time span) and the same route as a ``gx:Track`` with a time per vertex (Google Earth's
time slider); then the last sighting and the launch points. Written atomically
(:mod:`hmapsearch.outputs`); the names come cleaned from the mission (:mod:`hmapsearch.names`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hmapsearch.errors import HmapsearchError
from hmapsearch.outputs import atomic_path

COLOURS = ("ff1f77b4", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c")  # aabbggrr


def require_kml():
    """simplekml, or a one-line error naming the extra."""
    try:
        import simplekml
    except ImportError:
        raise HmapsearchError("KML output needs simplekml: pip install 'hmapsearch[field]'"
                              ) from None
    return simplekml


@dataclass(frozen=True, kw_only=True, slots=True)
class Route:
    """A UAV's planned route: ``(lon, lat)`` vertices, their ISO times, the altitude (m above
    the ground) and a name."""

    name: str
    lonlat: Sequence[tuple[float, float]]
    times: Sequence[str]
    altitude: float


def write_kml(path: str | Path, title: str, routes: Sequence[Route],
              sighting: tuple[float, float], sighting_time: str,
              launches: Sequence[tuple[float, float]]) -> Path:
    """Write the routes, the last sighting and the launch points as KML."""
    sk = require_kml()
    kml = sk.Kml(name=title)
    for i, r in enumerate(routes):
        folder = kml.newfolder(name=r.name)
        coords = [(lon, lat, r.altitude) for lon, lat in r.lonlat]
        line = folder.newlinestring(name=f"{r.name} route", coords=coords)
        line.altitudemode = sk.AltitudeMode.relativetoground
        line.timespan.begin = r.times[0]
        line.timespan.end = r.times[-1]
        line.style.linestyle.color = COLOURS[i % len(COLOURS)]
        line.style.linestyle.width = 3
        line.extendeddata.newdata("waypoints", str(len(coords)))
        line.extendeddata.newdata("altitude_m", f"{r.altitude:g}")
        track = folder.newgxtrack(name=f"{r.name} timed", altitudemode=sk.AltitudeMode.
                                  relativetoground)
        track.newwhen(list(r.times))
        track.newgxcoord(coords)
        track.style.linestyle.color = COLOURS[i % len(COLOURS)]
    marks = kml.newfolder(name="points")
    p = marks.newpoint(name="last sighting", coords=[sighting])
    p.timestamp.when = sighting_time
    p.style.iconstyle.color = "ff0000ff"
    for i, ll in enumerate(launches):
        marks.newpoint(name=f"UAV {i + 1} launch", coords=[ll])
    path = Path(path)
    with atomic_path(path) as tmp:
        kml.save(str(tmp))
    return path
