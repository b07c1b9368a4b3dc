"""KML of a plan: OGC KML 2.2, valid against the OGC schema (``ogckml22.xsd``).

One folder per UAV: the route as a ``LineString`` (with the sortie's ``TimeSpan``) and a
folder of its vertices, each a ``Point`` with the ``TimeStamp`` at which the UAV gets there
(a time slider shows the UAV move); then the last sighting and the launch points. Written
with the standard library in the schema's element order, every ``id`` an ``xs:ID`` (a letter
first), no extension elements; atomically (:mod:`hmapsearch.common.outputs`); the names come cleaned
from the mission (:mod:`hmapsearch.common.names`). Heights: ``absolute`` (above mean sea level)
where
the plan knows the home elevation, else ``relativeToGround`` (see
:func:`hmapsearch.field.outputs.altitude_reference`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from hmapsearch.common.outputs import atomic_path
from hmapsearch.errors import HmapsearchError

KML_NS = "http://www.opengis.net/kml/2.2"
COLOURS = ("ff1f77b4", "ff0e7fff", "ff2ca02c", "ff2827d6", "ffbd6794", "ff4b568c")  # aabbggrr
ALTITUDE_MODES = ("absolute", "relativeToGround")


@dataclass(frozen=True, kw_only=True, slots=True)
class Route:
    """A UAV's planned route: ``(lon, lat)`` vertices, their ISO times, the height written
    (metres, in the document's altitude mode) and a name."""

    name: str
    lonlat: Sequence[tuple[float, float]]
    times: Sequence[str]
    altitude: float


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    e = ET.SubElement(parent, tag, attrib)
    if text is not None:
        e.text = text
    return e


def _coords(points) -> str:
    return " ".join(",".join(f"{float(v):.8f}".rstrip("0").rstrip(".") for v in p)
                    for p in points)


def _line_style(parent: ET.Element, ident: str, colour: str, width: float) -> None:
    style = _sub(parent, "Style", id=ident)
    ls = _sub(style, "LineStyle")
    _sub(ls, "color", colour)
    _sub(ls, "width", f"{width:g}")


def _point(parent: ET.Element, ident: str, name: str, lonlat, *, when: str | None = None,
           style: str | None = None, z: float | None = None, mode: str | None = None) -> None:
    pm = _sub(parent, "Placemark", id=ident)
    _sub(pm, "name", name)
    if when is not None:
        ts = _sub(pm, "TimeStamp")
        _sub(ts, "when", when)
    if style is not None:
        _sub(pm, "styleUrl", f"#{style}")
    pt = _sub(pm, "Point")
    if mode is not None:
        _sub(pt, "altitudeMode", mode)
    _sub(pt, "coordinates", _coords([(*lonlat, z) if z is not None else lonlat]))


def _route(doc: ET.Element, i: int, r: Route, mode: str) -> None:
    uid = f"uav{i + 1}"
    folder = _sub(doc, "Folder", id=uid)
    _sub(folder, "name", r.name)
    line = _sub(folder, "Placemark", id=f"{uid}-route")
    _sub(line, "name", f"{r.name} route")
    span = _sub(line, "TimeSpan")
    _sub(span, "begin", r.times[0])
    _sub(span, "end", r.times[-1])
    _sub(line, "styleUrl", f"#style-{uid}")
    data = _sub(line, "ExtendedData")
    for key, value in (("waypoints", str(len(r.lonlat))), ("altitude_m", f"{r.altitude:g}"),
                       ("altitude_mode", mode)):
        _sub(_sub(data, "Data", name=key), "value", value)
    ls = _sub(line, "LineString")
    _sub(ls, "altitudeMode", mode)
    _sub(ls, "coordinates", _coords([(lon, lat, r.altitude) for lon, lat in r.lonlat]))
    timed = _sub(folder, "Folder", id=f"{uid}-timed")
    _sub(timed, "name", f"{r.name} timed")
    for k, (ll, t) in enumerate(zip(r.lonlat, r.times, strict=True)):
        _point(timed, f"{uid}-v{k}", f"{r.name} {k + 1}", ll, when=t, style=f"style-{uid}",
               z=r.altitude, mode=mode)


def kml_document(title: str, routes: Sequence[Route], sighting: tuple[float, float],
                 sighting_time: str, launches: Sequence[tuple[float, float]], *,
                 altitude_mode: str = "relativeToGround") -> ET.Element:
    """The ``<kml>`` element of a plan (see the module docstring)."""
    if altitude_mode not in ALTITUDE_MODES:
        raise HmapsearchError(f"KML altitude mode must be one of {ALTITUDE_MODES}, got "
                              f"{altitude_mode!r}")
    root = ET.Element("kml", xmlns=KML_NS)
    doc = _sub(root, "Document", id="plan")
    _sub(doc, "name", title)
    for i in range(len(routes)):
        _line_style(doc, f"style-uav{i + 1}", COLOURS[i % len(COLOURS)], 3)
    style = _sub(doc, "Style", id="style-sighting")
    _sub(_sub(style, "IconStyle"), "color", "ff0000ff")
    for i, r in enumerate(routes):
        _route(doc, i, r, altitude_mode)
    marks = _sub(doc, "Folder", id="points")
    _sub(marks, "name", "points")
    _point(marks, "sighting", "last sighting", sighting, when=sighting_time,
           style="style-sighting")
    for i, ll in enumerate(launches):
        _point(marks, f"launch{i + 1}", f"UAV {i + 1} launch", ll)
    return root


def write_kml(path: str | Path, title: str, routes: Sequence[Route],
              sighting: tuple[float, float], sighting_time: str,
              launches: Sequence[tuple[float, float]], *,
              altitude_mode: str = "relativeToGround") -> Path:
    """Write the routes, the last sighting and the launch points as KML."""
    root = kml_document(title, routes, sighting, sighting_time, launches,
                        altitude_mode=altitude_mode)
    ET.indent(root, space="  ")
    path = Path(path)
    with atomic_path(path) as tmp:
        ET.ElementTree(root).write(tmp, encoding="UTF-8", xml_declaration=True)
    return path
