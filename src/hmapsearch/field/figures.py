"""Figures of a plan: the map in metres (roads, density, tracks, sighting, scale bar) and the
probability of success over time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hmapsearch.field.plan import Plan


def _nice(length: float) -> float:
    """A round scale-bar length near ``length`` (1, 2 or 5 times a power of ten)."""
    e = 10 ** np.floor(np.log10(length))
    return float(max(m * e for m in (1, 2, 5) if m * e <= length))


def map_figure(plan: Plan, path: str | Path) -> Path:
    """The map in metres from its south-west corner: hospitability (grey), roads (dark), the
    density at launch (log colour), the planned tracks, flown tracks (dashed), the last
    sighting and the launch points, and a scale bar."""
    from matplotlib.colors import LogNorm
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from hmapsearch.plot import pyplot, save_figure

    plt = pyplot()
    fm = plan.fmap
    tm = fm.tm
    ny, nx = fm.shape
    cell = fm.cell
    ext = (0.0, nx * cell, 0.0, ny * cell)
    fig, ax = plt.subplots(figsize=(7, 7 * ny / nx + 0.6))
    ax.imshow(tm.hmap.values, origin="lower", cmap="Greys", alpha=0.3, extent=ext,
              interpolation="nearest", vmin=0, vmax=2 * tm.hmap.c)
    roads = np.ma.masked_where(~fm.roads, np.ones(fm.shape))
    ax.imshow(roads, origin="lower", cmap="Greys", vmin=0, vmax=2.5, extent=ext,
              interpolation="nearest")
    p = plan.p_launch
    vmax = float(p.max())
    shown = np.ma.masked_less_equal(p, vmax * 1e-4)
    im = ax.imshow(shown, origin="lower", cmap="YlOrRd", norm=LogNorm(vmax * 1e-4, vmax),
                   extent=ext, interpolation="nearest", alpha=0.8)
    fig.colorbar(im, ax=ax, shrink=0.7, label="density at launch")
    x0, y0 = tm.extent[0], tm.extent[1]
    for xy in plan.flown:
        ax.plot(xy[:, 0] - x0, xy[:, 1] - y0, "--", color="0.35", lw=1.2)
    if plan.flown:
        ax.plot([], [], "--", color="0.35", label="flown before")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for v in range(plan.paths.shape[1]):
        xs = (plan.paths[:, v, 1] + 0.5) * cell
        ys = (plan.paths[:, v, 0] + 0.5) * cell
        c = colours[v % len(colours)]
        ax.plot(xs, ys, "-", color=c, lw=1.3, label=f"UAV {v + 1}")
        ax.plot(xs[0], ys[0], "^", color=c, ms=9, mec="k")
    col, row = tm.lonlat_to_cell(*plan.mission.sighting.lonlat)
    ax.plot(col * cell, row * cell, "*", color="deepskyblue", ms=17, mec="k",
            label="last sighting")
    ax.set_xlim(*ext[:2])
    ax.set_ylim(*ext[2:])
    ax.set_xlabel("x (m, from the map's south-west corner)")
    ax.set_ylabel("y (m)")
    bar = _nice(nx * cell / 5)
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, f"{bar:g} m" if bar < 1000 else
                                  f"{bar / 1000:g} km", "lower left", pad=0.5, sep=4,
                                  frameon=True, size_vertical=cell / 3))
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    ax.set_title(f"{plan.mission.name}: planned tracks ({100 * plan.success[-1]:.0f} % "
                 "success under the model)")
    return save_figure(fig, path)


def success_figure(curves: Sequence[tuple[str, np.ndarray, np.ndarray]], path: str | Path
                   ) -> Path:
    """Probability of success against minutes after launch, one curve per ``(label, minutes,
    success)``, with the 50 % and 90 % levels marked."""
    from hmapsearch.plot import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for label, minutes, s in curves:
        (line,) = ax.plot(minutes, 100 * s, lw=1.8, label=label)
        for level in (0.5, 0.9):
            hit = np.flatnonzero(s >= level)
            if hit.size:
                ax.plot(minutes[hit[0]], 100 * level, "o", color=line.get_color(), ms=5)
    for level in (50, 90):
        ax.axhline(level, color="0.6", lw=0.8, ls=":")
    ax.set_ylim(0, 100)
    right = max(float(m[-1]) for _, m, _ in curves)
    if right > 0:  # a sortie of one step has no time axis to stretch
        ax.set_xlim(0, right)
    ax.set_xlabel("minutes after launch")
    ax.set_ylabel("probability of success (%)")
    ax.set_title("Probability that the plan has seen the target (model)")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)
