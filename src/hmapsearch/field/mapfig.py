"""``map.png``: the map a search manager reads.

The base map (roads, water and land cover from the layers, :mod:`hmapsearch.field.basemap`),
the density at launch on a quantile scale (each cell coloured by the share of the probability
held by the cells denser than it: the contrast shows whatever the density's range) with the
50 % and 90 % regions outlined, the numbered routes with their take-off, end of search, way
home and landing, the segments with their POS, the last sighting, latitude and longitude
ticks (a graticule of the grid's CRS), a scale bar, true north and a legend of every symbol.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hmapsearch.field.basemap import LAND_GROUPS, ROAD_COLOUR, WATER_COLOUR, base_map

#: The regions outlined: the smallest sets of cells that hold these shares of the density.
LEVELS = (0.5, 0.9)


def hdr_levels(p: np.ndarray) -> np.ndarray:
    """Per cell, the mass of the cells strictly denser than it (0 at the peak; a cell is in
    the highest-density region of mass ``a`` when its level is below ``a``); ties share the
    level of their group."""
    flat = np.asarray(p, dtype=np.float64).ravel()
    total = flat.sum()
    if not total > 0:
        return np.ones(p.shape)
    order = np.argsort(-flat, kind="stable")
    v = flat[order]
    before = np.r_[0.0, np.cumsum(v)[:-1]] / total
    first = np.r_[True, v[1:] != v[:-1]]
    group_start = np.maximum.accumulate(np.where(first, np.arange(v.size), 0))
    out = np.empty_like(flat)
    out[order] = before[group_start]
    return out.reshape(p.shape)


def nice_step(span: float, target: int = 4) -> float:
    """A round step (1, 2 or 5 times a power of ten) giving about ``target`` ticks."""
    raw = span / max(target, 1)
    e = 10 ** math.floor(math.log10(raw))
    return min((m * e for m in (1, 2, 5, 10)), key=lambda s: abs(s - raw))


def graticule(tm, width: float, height: float, n: int = 60):
    """``(lons, lats, lon_lines, lat_lines)``: round longitudes and latitudes over the map,
    and each one's line in map metres (``(n, 2)``), from the grid's CRS."""
    from pyproj import Transformer

    to_ll = Transformer.from_crs(tm.crs, "EPSG:4326", always_xy=True)
    to_xy = Transformer.from_crs("EPSG:4326", tm.crs, always_xy=True)
    x0, y0 = tm.extent[0], tm.extent[1]
    xs = x0 + np.array([0, width, 0, width])
    ys = y0 + np.array([0, 0, height, height])
    lon, lat = to_ll.transform(xs, ys)
    lo0, lo1, la0, la1 = min(lon), max(lon), min(lat), max(lat)
    out = []
    for a, b, fixed_lon in ((lo0, lo1, True), (la0, la1, False)):
        step = nice_step(b - a)
        vals = np.arange(math.ceil(a / step) * step, b + 1e-12, step)
        lines = []
        for v in vals:
            t = np.linspace(la0 if fixed_lon else lo0, la1 if fixed_lon else lo1, n)
            ll = (np.full(n, v), t) if fixed_lon else (t, np.full(n, v))
            gx, gy = to_xy.transform(*ll)
            lines.append(np.c_[np.asarray(gx) - x0, np.asarray(gy) - y0])
        out.append((vals, lines))
    return out[0][0], out[1][0], out[0][1], out[1][1]


def _edge_ticks(lines, vals, axis: int, limit: float):
    """Where each line crosses the bottom (``axis`` 0) or left (``axis`` 1) edge."""
    pos, labels = [], []
    other = 1 - axis
    for v, line in zip(vals, lines, strict=True):
        c = line[:, other]
        if not (c.min() <= 0.0 <= c.max()):
            continue
        order = np.argsort(c)
        at = float(np.interp(0.0, c[order], line[order, axis]))
        if 0.0 <= at <= limit:
            pos.append(at)
            labels.append(v)
    return pos, labels


def _deg(v: float, pos: str, neg: str, step: float) -> str:
    digits = max(0, -math.floor(math.log10(step)) + (0 if step * 10 ** math.floor(
        -math.log10(step)) == 1 else 1)) if step < 1 else 0
    return f"{abs(v):.{digits}f}°{pos if v >= 0 else neg}"


def true_north(tm, width: float, height: float) -> float:
    """The angle (radians, anticlockwise from the map's +y) of true north at the centre."""
    from pyproj import Transformer

    x, y = tm.extent[0] + width / 2, tm.extent[1] + height / 2
    lon, lat = Transformer.from_crs(tm.crs, "EPSG:4326", always_xy=True).transform(x, y)
    x1, y1 = Transformer.from_crs("EPSG:4326", tm.crs, always_xy=True).transform(lon,
                                                                                 lat + 1e-3)
    return math.atan2(-(x1 - x), y1 - y)


def _base(ax, bm) -> list:
    from matplotlib.patches import Patch, Polygon

    handles = []
    for group in bm.groups:
        colour = LAND_GROUPS[group][0]
        for g, ring in bm.land:
            if g == group:
                ax.add_patch(Polygon(ring, closed=True, fc=colour, ec="none", zorder=1))
        handles.append(Patch(fc=colour, label=f"land: {group}"))
    closed = [r for r in bm.water if np.allclose(r[0], r[-1])]
    for ring in closed:
        ax.add_patch(Polygon(ring, closed=True, fc=WATER_COLOUR, ec="none", zorder=1.1))
    for line in bm.water:
        if not np.allclose(line[0], line[-1]):
            ax.plot(line[:, 0], line[:, 1], color=WATER_COLOUR, lw=1.5, zorder=1.1)
    if bm.water:
        handles.append(Patch(fc=WATER_COLOUR, label="water"))
    for line in bm.roads:
        ax.plot(line[:, 0], line[:, 1], color=ROAD_COLOUR, lw=0.8, zorder=2.5)  # over the density
    if bm.roads:
        handles.append(ax.plot([], [], color=ROAD_COLOUR, lw=0.8, label="road")[0])
    return handles


def _density(ax, fig, p: np.ndarray, ext) -> list:
    levels = hdr_levels(p)
    shown = np.ma.masked_greater_equal(levels, 0.99)
    im = ax.imshow(shown, origin="lower", cmap="magma", vmin=0.0, vmax=1.0, extent=ext,
                   interpolation="nearest", alpha=0.55, zorder=2)
    cb = fig.colorbar(im, ax=ax, shrink=0.6, pad=0.02)
    cb.set_label("density at launch: share of the probability in denser cells")
    cb.set_ticks([0, 0.25, 0.5, 0.75, 0.9, 0.99])
    cb.ax.invert_yaxis()
    ny, nx = p.shape
    cx = ext[0] + (np.arange(nx) + 0.5) * (ext[1] - ext[0]) / nx
    cy = ext[2] + (np.arange(ny) + 0.5) * (ext[3] - ext[2]) / ny
    handles = []
    for level, ls in zip(LEVELS, ("-", "--"), strict=True):
        if levels.min() < level < levels.max() or (levels < level).any():
            ax.contour(cx, cy, (levels < level).astype(float), levels=[0.5], colors="k",
                       linewidths=1.4, linestyles=ls, zorder=3)
        handles.append(ax.plot([], [], color="k", ls=ls, lw=1.4,
                               label=f"{100 * level:.0f} % region at launch")[0])
    return handles


def _routes(ax, plan, colours, home_xy) -> list:
    cell = plan.fmap.cell
    handles = []
    for v in range(plan.paths.shape[1]):
        xs = (plan.paths[:, v, 1] + 0.5) * cell
        ys = (plan.paths[:, v, 0] + 0.5) * cell
        c = colours[v % len(colours)]
        hx, hy = home_xy[v]
        ax.plot([hx, xs[0]], [hy, ys[0]], "-", color=c, lw=1.6, zorder=4)
        handles.append(ax.plot(xs, ys, "-", color=c, lw=1.6, zorder=4,
                               label=f"route {v + 1}")[0])
        ax.plot([xs[-1], hx], [ys[-1], hy], ":", color=c, lw=1.4, zorder=4)
        ax.plot(xs[-1], ys[-1], "o", color=c, mec="k", ms=6, zorder=5)
        ax.plot(hx, hy, "^", color=c, mec="k", ms=11, zorder=5)
        ax.plot(hx, hy, "s", mfc="none", mec="k", ms=15, mew=1.2, zorder=5)
        k = min(len(xs) - 1, 3)
        ax.annotate(str(v + 1), (xs[k], ys[k]), fontsize=9, fontweight="bold", ha="center",
                    va="center", zorder=6, color="white",
                    bbox={"boxstyle": "circle,pad=0.2", "fc": c, "ec": "k", "lw": 0.8})
    handles += [
        ax.plot([], [], "^", color="0.5", mec="k", ms=9, ls="none", label="take-off")[0],
        ax.plot([], [], "o", color="0.5", mec="k", ms=6, ls="none", label="end of search")[0],
        ax.plot([], [], ":", color="0.3", lw=1.4, label="way home")[0],
        ax.plot([], [], "s", mfc="none", mec="k", ms=11, ls="none", label="landing")[0],
    ]
    return handles


def _segments(ax, segments, table) -> list:
    if segments is None:
        return []
    pos = {} if table is None else {r.name: r.pos for r in table.rows}
    for name, rings, (lx, ly) in zip(segments.names, segments.outlines, segments.anchors,
                                     strict=True):
        for ring in rings:
            ax.plot(ring[:, 0], ring[:, 1], color="#1f5fa8", lw=1.1, zorder=3.5)
        label = name if name not in pos else f"{name}\nPOS {100 * pos[name]:.1f} %"
        ax.text(lx, ly, label, fontsize=6.5, ha="center", va="center", color="#1f5fa8",
                zorder=3.6, bbox={"fc": "white", "ec": "none", "alpha": 0.6, "pad": 0.8})
    return [ax.plot([], [], color="#1f5fa8", lw=1.1, label="segment (POS this sortie)")[0]]


def _furniture(ax, tm, width: float, height: float, cell: float) -> None:
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from hmapsearch.field.figures import nice_length

    lons, lats, lon_lines, lat_lines = graticule(tm, width, height)
    for line in (*lon_lines, *lat_lines):
        ax.plot(line[:, 0], line[:, 1], color="0.55", lw=0.4, zorder=1.5)
    xp, xl = _edge_ticks(lon_lines, lons, 0, width)
    yp, yl = _edge_ticks(lat_lines, lats, 1, height)
    sx = lons[1] - lons[0] if len(lons) > 1 else 0.01
    sy = lats[1] - lats[0] if len(lats) > 1 else 0.01
    ax.set_xticks(xp, [_deg(v, "E", "W", sx) for v in xl])
    ax.set_yticks(yp, [_deg(v, "N", "S", sy) for v in yl])
    ax.tick_params(labelsize=8)
    bar = nice_length(width / 5)
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, f"{bar:g} m" if bar < 1000 else
                                  f"{bar / 1000:g} km", "lower left", pad=0.5, sep=4,
                                  frameon=True, size_vertical=cell / 3))
    a = true_north(tm, width, height)
    x, y = 0.94, 0.90
    dx, dy = -0.06 * math.sin(a), 0.06 * math.cos(a)
    ax.annotate("", xy=(x + dx, y + dy), xytext=(x, y), xycoords="axes fraction",
                arrowprops={"arrowstyle": "-|>", "lw": 1.6, "color": "k"}, zorder=7)
    ax.text(x + 1.35 * dx, y + 1.35 * dy, "N", transform=ax.transAxes, ha="center",
            va="center", fontsize=11, fontweight="bold", zorder=7)


def map_figure(plan, path: str | Path, *, segments=None, table=None) -> Path:
    """Draw ``map.png`` of a plan (see the module docstring); ``segments`` and their
    ``table`` (:mod:`hmapsearch.field.segments`) add the outlines and their POS."""
    from hmapsearch.viz.plot import pyplot, save_figure

    plt = pyplot()
    fm = plan.fmap
    tm = fm.tm
    ny, nx = fm.shape
    cell = fm.cell
    width, height = nx * cell, ny * cell
    ext = (0.0, width, 0.0, height)
    fig, ax = plt.subplots(figsize=(9.5, 7.5 * ny / nx + 1.2))
    ax.set_facecolor("#f7f7f4")
    handles = _base(ax, base_map(plan.mission, fm))
    handles += _density(ax, fig, plan.shown_density(), ext)
    x0, y0 = tm.extent[0], tm.extent[1]
    for xy in plan.flown:
        ax.plot(xy[:, 0] - x0, xy[:, 1] - y0, "--", color="0.35", lw=1.2, zorder=3.8)
    if plan.flown:
        handles.append(ax.plot([], [], "--", color="0.35", label="flown before")[0])
    home = []
    for ll in plan.mission.uavs.launches:
        c, r = tm.lonlat_to_cell(*ll)
        home.append((c * cell, r * cell))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    handles += _routes(ax, plan, colours, home)
    handles += _segments(ax, segments, table)
    col, row = tm.lonlat_to_cell(*plan.mission.sighting.lonlat)
    handles.append(ax.plot(col * cell, row * cell, "*", color="deepskyblue", ms=17, mec="k",
                           ls="none", zorder=6, label="last sighting")[0])
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    _furniture(ax, tm, width, height, cell)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.18, 1.0), fontsize=7.5,
              framealpha=0.9, title="legend", title_fontsize=8)
    s = plan.success[-1]
    ax.set_title(f"{plan.mission.name}: {plan.paths.shape[1]} route(s), launch "
                 f"{plan.timing.launch:%Y-%m-%d %H:%M} UTC; {100 * s:.1f} % success under the "
                 "model", fontsize=9)
    return save_figure(fig, path)
