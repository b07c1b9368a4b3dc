"""``plan.html``: the plan as one self-contained page (no network, no map library).

An inline SVG map in map metres: the base map's land cover, water and roads as vectors
(:mod:`hmapsearch.field.basemap`), the density at launch as an image overlay on the quantile
scale of ``map.png`` with its 50 % and 90 % regions outlined, the segments, the numbered routes
with their take-off, end of search, way home and landing, the sighting. The page's own script
(:data:`SCRIPT`, a few dozen lines) pans (drag), zooms (wheel, buttons) and shows each route's
time at the point under the pointer; below the map, the routes and the segment table.

The script writes any error (an exception, ``console.error``) into ``#errors`` and sets
``data-ready`` on ``<body>`` when it has set the page up: a headless browser's DOM says whether
the page ran (``tests/field/test_planpage.py``).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from datetime import timedelta
from pathlib import Path

import numpy as np

from hmapsearch.field.basemap import LAND_GROUPS, ROAD_COLOUR, WATER_COLOUR, base_map, cell_outlines
from hmapsearch.field.mapfig import LEVELS, hdr_levels
from hmapsearch.field.mission import iso

COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")

SCRIPT = r"""
(function () {
  var errors = document.getElementById('errors');
  function report(msg) { errors.textContent += msg + '\n'; errors.hidden = false; }
  window.addEventListener('error', function (e) { report('error: ' + e.message); });
  var cerr = console.error;
  console.error = function () {
    report('console.error: ' + Array.prototype.join.call(arguments, ' '));
    cerr.apply(console, arguments);
  };
  var svg = document.getElementById('map');
  var W = +svg.dataset.width, H = +svg.dataset.height;
  var view = {x: 0, y: 0, w: W, h: H};
  function apply() { svg.setAttribute('viewBox', [view.x, view.y, view.w, view.h].join(' ')); }
  function toMap(ev) {
    var pt = svg.createSVGPoint(); pt.x = ev.clientX; pt.y = ev.clientY;
    return pt.matrixTransform(svg.getScreenCTM().inverse());
  }
  function zoom(f, c) {
    c = c || {x: view.x + view.w / 2, y: view.y + view.h / 2};
    view.x = c.x - (c.x - view.x) * f; view.y = c.y - (c.y - view.y) * f;
    view.w *= f; view.h *= f; apply();
  }
  svg.addEventListener('wheel', function (ev) {
    ev.preventDefault(); zoom(ev.deltaY > 0 ? 1.25 : 0.8, toMap(ev));
  }, {passive: false});
  var drag = null;
  svg.addEventListener('pointerdown', function (ev) { drag = toMap(ev); });
  window.addEventListener('pointerup', function () { drag = null; });
  var tip = document.getElementById('tip');
  var routes = JSON.parse(document.getElementById('route-data').textContent);
  svg.addEventListener('pointermove', function (ev) {
    var p = toMap(ev);
    if (drag) { view.x += drag.x - p.x; view.y += drag.y - p.y; apply(); return; }
    var best = null, bd = Infinity;
    routes.forEach(function (r) {
      for (var i = 0; i < r.x.length; i++) {
        var d = Math.hypot(r.x[i] - p.x, r.y[i] - p.y);
        if (d < bd) { bd = d; best = [r, i]; }
      }
    });
    if (best && bd < view.w / 40) {
      var r = best[0], i = best[1];
      tip.textContent = 'route ' + r.uav + ': ' + r.t[i] + ' (+' + r.min[i].toFixed(1) + ' min)';
      tip.style.left = (ev.pageX + 12) + 'px'; tip.style.top = (ev.pageY + 12) + 'px';
      tip.hidden = false;
    } else { tip.hidden = true; }
  });
  document.getElementById('zoom-in').onclick = function () { zoom(0.8); };
  document.getElementById('zoom-out').onclick = function () { zoom(1.25); };
  document.getElementById('zoom-reset').onclick = function () {
    view = {x: 0, y: 0, w: W, h: H}; apply();
  };
  apply();
  document.body.dataset.ready = String(routes.length);
})();
"""

STYLE = """
body { font: 14px sans-serif; margin: 1em; color: #222; }
#wrap { display: flex; gap: 1em; align-items: flex-start; }
#map { width: 900px; max-width: 70vw; border: 1px solid #999; background: #f7f7f4;
       cursor: grab; touch-action: none; }
#tip { position: absolute; background: #fff; border: 1px solid #444; padding: 2px 5px;
       font-size: 12px; pointer-events: none; }
#errors { color: #b00; white-space: pre; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
td, th { border: 1px solid #bbb; padding: 2px 8px; text-align: right; }
td:first-child, th:first-child { text-align: left; }
.legend div { margin: 2px 0; } .sw { display: inline-block; width: 22px; height: 10px;
  margin-right: 6px; vertical-align: middle; }
"""


def _path(rings, y_flip: float) -> str:
    """SVG path data of rings or lines in map metres (``y`` flipped to the page's down)."""
    parts = []
    for a in rings:
        pts = " L".join(f"{x:.1f},{y_flip - y:.1f}" for x, y in a)
        parts.append(f"M{pts}")
    return " ".join(parts)


def _density_png(p: np.ndarray) -> str:
    """The density's quantile levels as a north-up RGBA PNG (a data URI)."""
    from matplotlib import colormaps
    from matplotlib.image import imsave

    levels = hdr_levels(p)
    rgba = colormaps["magma"](levels)
    rgba[..., 3] = np.where(levels < 0.99, 0.55, 0.0)
    buf = io.BytesIO()
    imsave(buf, rgba[::-1], format="png")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _svg(plan, seconds: np.ndarray, segments, table) -> tuple[str, list[dict]]:
    fm = plan.fmap
    tm = fm.tm
    ny, nx = fm.shape
    cell = fm.cell
    W, H = nx * cell, ny * cell
    bm = base_map(plan.mission, fm)
    out = [f'<svg id="map" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {W:.1f} {H:.1f}" '
           f'data-width="{W:.1f}" data-height="{H:.1f}">']
    for group in bm.groups:
        rings = [r for g, r in bm.land if g == group]
        out.append(f'<path class="land" data-group="{group}" fill="{LAND_GROUPS[group][0]}" '
                   f'fill-rule="evenodd" d="{_path(rings, H)}"/>')
    closed = [r for r in bm.water if np.allclose(r[0], r[-1])]
    lines = [r for r in bm.water if not np.allclose(r[0], r[-1])]
    if closed:
        out.append(f'<path class="water" fill="{WATER_COLOUR}" fill-rule="evenodd" '
                   f'd="{_path(closed, H)}"/>')
    if lines:
        out.append(f'<path class="water" fill="none" stroke="{WATER_COLOUR}" stroke-width="2" '
                   f'vector-effect="non-scaling-stroke" d="{_path(lines, H)}"/>')
    out.append(f'<image class="density" x="0" y="0" width="{W:.1f}" height="{H:.1f}" '
               f'preserveAspectRatio="none" style="image-rendering: pixelated" '
               f'href="{_density_png(plan.shown_density())}"/>')
    if bm.roads:  # over the density, as in map.png
        out.append(f'<path class="road" fill="none" stroke="{ROAD_COLOUR}" stroke-width="1" '
                   f'vector-effect="non-scaling-stroke" d="{_path(bm.roads, H)}"/>')
    levels = hdr_levels(plan.shown_density())
    for level, dash in zip(LEVELS, ("none", "6 4"), strict=True):
        rings = cell_outlines(levels < level, cell)
        out.append(f'<path class="region" data-level="{level}" fill="none" stroke="#000" '
                   f'stroke-width="1.6" stroke-dasharray="{dash}" '
                   f'vector-effect="non-scaling-stroke" d="{_path(rings, H)}"/>')
    out += _segments_svg(segments, table, H)
    routes = []
    t0 = plan.timing.launch
    for v in range(plan.paths.shape[1]):
        c = COLOURS[v % len(COLOURS)]
        xs = (plan.paths[:, v, 1] + 0.5) * cell
        ys = (plan.paths[:, v, 0] + 0.5) * cell
        col, row = tm.lonlat_to_cell(*plan.mission.uavs.launches[v])
        hx, hy = col * cell, row * cell
        line = np.c_[np.r_[hx, xs], np.r_[hy, ys]]
        out.append(f'<path class="route" data-uav="{v + 1}" fill="none" stroke="{c}" '
                   f'stroke-width="2.2" vector-effect="non-scaling-stroke" '
                   f'd="{_path([line], H)}"/>')
        out.append(f'<path class="home" fill="none" stroke="{c}" stroke-width="1.8" '
                   f'stroke-dasharray="2 3" vector-effect="non-scaling-stroke" '
                   f'd="{_path([np.array([[xs[-1], ys[-1]], [hx, hy]])], H)}"/>')
        s = 0.012 * max(W, H)
        out.append(f'<path class="takeoff" fill="{c}" stroke="#000" d="M{hx:.1f},'
                   f'{H - hy - s:.1f} L{hx + s:.1f},{H - hy + s * 0.8:.1f} L{hx - s:.1f},'
                   f'{H - hy + s * 0.8:.1f} Z"/>')
        out.append(f'<rect class="landing" x="{hx - 1.4 * s:.1f}" y="{H - hy - 1.4 * s:.1f}" '
                   f'width="{2.8 * s:.1f}" height="{2.8 * s:.1f}" fill="none" stroke="#000"/>')
        out.append(f'<circle class="end" cx="{xs[-1]:.1f}" cy="{H - ys[-1]:.1f}" '
                   f'r="{0.5 * s:.1f}" fill="{c}" stroke="#000"/>')
        k = min(len(xs) - 1, 3)
        out.append(f'<circle cx="{xs[k]:.1f}" cy="{H - ys[k]:.1f}" r="{0.9 * s:.1f}" '
                   f'fill="{c}" stroke="#000"/><text x="{xs[k]:.1f}" y="{H - ys[k]:.1f}" '
                   f'font-size="{1.1 * s:.1f}" text-anchor="middle" dominant-baseline="central"'
                   f' fill="#fff" font-weight="bold">{v + 1}</text>')
        secs = seconds[:, v]
        routes.append({"uav": v + 1, "x": [round(float(a), 1) for a in xs],
                       "y": [round(float(H - b), 1) for b in ys],
                       "t": [iso(t0 + timedelta(seconds=round(float(q), 1)))[11:19]
                             for q in secs],
                       "min": [round(float(q) / 60.0, 2) for q in secs]})
    col, row = tm.lonlat_to_cell(*plan.mission.sighting.lonlat)
    sx, sy, r = col * cell, H - row * cell, 0.018 * max(W, H)
    star = " L".join(f"{sx + (r if i % 2 == 0 else r / 2.5) * math.sin(i * math.pi / 5):.1f},"
                     f"{sy - (r if i % 2 == 0 else r / 2.5) * math.cos(i * math.pi / 5):.1f}"
                     for i in range(10))
    out.append(f'<path class="sighting" fill="deepskyblue" stroke="#000" d="M{star} Z"/>')
    out.append("</svg>")
    return "\n".join(out), routes


def _segments_svg(segments, table, H: float) -> list[str]:
    if segments is None:
        return []
    pos = {} if table is None else {r.name: r.pos for r in table.rows}
    size = 0.014 * H
    out = []
    for name, rings, (lx, ly) in zip(segments.names, segments.outlines, segments.anchors,
                                     strict=True):
        label = html.escape(name) + (f" · POS {100 * pos[name]:.1f} %" if name in pos else "")
        out.append(f'<g class="segment" data-name="{html.escape(name, quote=True)}">'
                   f'<path fill="none" stroke="#1f5fa8" stroke-width="1.2" '
                   f'vector-effect="non-scaling-stroke" d="{_path(rings, H)}"/>'
                   f'<text x="{lx:.1f}" y="{H - ly:.1f}" font-size="{size:.1f}" fill="#1f5fa8" '
                   f'text-anchor="middle">{label}</text></g>')
    return out


def _legend(bm) -> str:
    items = [(f'background:{LAND_GROUPS[g][0]}', f"land: {g}") for g in bm.groups]
    if bm.water:
        items.append((f"background:{WATER_COLOUR}", "water"))
    if bm.roads:
        items.append((f"border-top:2px solid {ROAD_COLOUR};height:0", "road"))
    items += [
        ("background:linear-gradient(90deg,#000004,#b73779,#fcfdbf)",
         "density at launch (share of the probability in denser cells, 0 to 1)"),
        ("border-top:2px solid #000;height:0", "50 % region at launch"),
        ("border-top:2px dashed #000;height:0", "90 % region at launch"),
        ("border-top:2px solid #1f5fa8;height:0", "segment (POS this sortie)"),
        ("border-top:3px solid #1f77b4;height:0", "route (numbered)"),
        ("border-top:2px dotted #1f77b4;height:0", "way home"),
        ("background:#1f77b4;clip-path:polygon(50% 0,100% 100%,0 100%)", "take-off"),
        ("border:1px solid #000", "landing"),
        ("background:#1f77b4;border-radius:50%;width:10px", "end of search"),
        ("background:deepskyblue", "last sighting"),
    ]
    rows = "".join(f'<div><span class="sw" style="{s}"></span>{html.escape(t)}</div>'
                   for s, t in items)
    return f'<div class="legend"><b>Legend</b>{rows}</div>'


def _tables(plan, seconds: np.ndarray, table) -> str:
    t = plan.timing
    rows = []
    for v in range(plan.paths.shape[1]):
        end = float(seconds[-1, v])
        rows.append(f"<tr><td>route {v + 1}</td><td>{iso(t.launch)}</td>"
                    f"<td>{iso(t.launch + timedelta(seconds=round(end)))}</td>"
                    f"<td>{end / 60:.1f}</td></tr>")
    out = ['<h2>Routes</h2><table id="routes"><tr><th>route</th><th>take-off</th>'
           '<th>end of search</th><th>search (min)</th></tr>', *rows, "</table>"]
    if table is not None:
        out.append(f'<h2>Segments (sortie {table.sortie})</h2><table id="segments"><tr>'
                   "<th>segment</th><th>area (km²)</th><th>POA at launch</th><th>POD</th>"
                   "<th>POS</th><th>cumulative POS</th></tr>")
        for r in table.rows:
            area = "" if math.isnan(r.area_km2) else f"{r.area_km2:.3f}"
            out.append(f'<tr class="seg"><td>{html.escape(r.name)}</td><td>{area}</td>'
                       f"<td>{100 * r.poa:.2f} %</td><td>{100 * r.pod:.1f} %</td>"
                       f"<td>{100 * r.pos:.2f} %</td><td>{100 * r.cumulative:.2f} %</td></tr>")
        out.append("</table>")
    return "\n".join(out)


def plan_page(plan, seconds: np.ndarray, segments=None, table=None) -> str:
    """The page's HTML text (see the module docstring)."""
    svg, routes = _svg(plan, seconds, segments, table)
    m = plan.mission
    title = html.escape(f"{m.name}: {plan.paths.shape[1]} route(s), launch "
                        f"{iso(plan.timing.launch)}")
    data = json.dumps(routes).replace("</", "<\\/")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{title}</title><style>{STYLE}</style></head>\n<body>"
            f"<h1>{title}</h1><p>{100 * plan.success[-1]:.1f} % success under the model at "
            f"the end of the sortie. Drag to pan, wheel to zoom; hover a route for its time."
            f'</p><pre id="errors" hidden></pre>'
            f'<p><button id="zoom-in">+</button> <button id="zoom-out">&minus;</button> '
            f'<button id="zoom-reset">reset</button></p>'
            f'<div id="wrap">{svg}{_legend(base_map(m, plan.fmap))}</div>'
            f'<div id="tip" hidden></div>'
            f"{_tables(plan, seconds, table)}"
            f'<script type="application/json" id="route-data">{data}</script>'
            f"<script>{SCRIPT}</script></body></html>\n")


def write_plan_page(path: Path, plan, seconds: np.ndarray, segments=None, table=None) -> Path:
    """Write ``plan.html`` (whole, or not at all)."""
    from hmapsearch.common.outputs import write_text

    return write_text(path, plan_page(plan, seconds, segments, table))


def check_page(page: Path, routes: int, segment_rows: int | None = None):
    """Load ``page`` in headless Chromium and check it ran: no console message, nothing in
    ``#errors``, ``data-ready`` set to the route count, ``routes`` route paths and (when
    given) ``segment_rows`` rows in the segment table; returns the
    :class:`hmapsearch.field.browser.Loaded` page.

    Raises:
        HmapsearchError: naming what does not hold.
    """
    import re

    from hmapsearch.errors import HmapsearchError
    from hmapsearch.field import browser

    loaded = browser.load(page)
    dom = loaded.dom
    problems = [f"console: {m}" for m in browser.console_messages(loaded.log)]
    errors = re.search(r'<pre id="errors"[^>]*>(.*?)</pre>', dom, re.S)
    if errors is None or errors.group(1).strip():
        problems.append(f"#errors: {errors.group(1).strip() if errors else 'missing'}")
    ready = re.search(r'<body[^>]*data-ready="(\d+)"', dom)
    if ready is None or int(ready.group(1)) != routes:
        problems.append(f"data-ready {ready.group(1) if ready else 'not set'} (the script did "
                        f"not finish), {routes} routes expected")
    drawn = dom.count('class="route"')
    if drawn != routes:
        problems.append(f"{drawn} route paths, {routes} expected")
    rows = dom.count('<tr class="seg">')
    if segment_rows is not None and rows != segment_rows:
        problems.append(f"{rows} segment table rows, {segment_rows} expected")
    if problems:
        raise HmapsearchError(f"{page}: " + "; ".join(problems))
    return loaded
