"""Figures of the paper (Figs. 1-4) and an animation of a search.

matplotlib is imported inside each function, so importing hmapsearch stays light and works on a
machine without a display (the Agg backend is used).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hmapsearch.hmap import HospitabilityMap


def pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "cairo"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _road_cmap():
    from matplotlib.colors import ListedColormap

    return ListedColormap(["#2b5aa8", "#d62728"])  # blue off-road, red road, as the paper


def save_figure(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
    pyplot().close(fig)
    return path


def _is_binary(h: HospitabilityMap) -> bool:
    return np.unique(h.values).size <= 2


def _draw_map(ax, h: HospitabilityMap, alpha: float = 1.0) -> None:
    """Binary road maps as the paper draws them (roads red on blue), others as a grey scale."""
    if _is_binary(h):
        ax.imshow(h.values > 0, origin="lower", cmap=_road_cmap(), extent=h.grid.extent,
                  interpolation="nearest", vmin=0, vmax=1, alpha=alpha)
    else:
        ax.imshow(h.values, origin="lower", cmap="Greys_r", extent=h.grid.extent,
                  interpolation="nearest", vmin=0, vmax=h.c, alpha=alpha)


def fig1_hmaps(maps: Sequence[HospitabilityMap], path: str | Path,
               titles: Sequence[str] = ("a) two roads", "b) three roads")) -> Path:
    """Fig. 1: hospitability maps, roads in red on blue."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(maps), figsize=(4 * len(maps), 4), squeeze=False)
    for ax, h, title in zip(axes[0], maps, titles, strict=False):
        _draw_map(ax, h)
        ax.set_title(title)
        ax.set_xlabel("x1")
        ax.set_ylabel("x2")
    return save_figure(fig, path)


def fig2_maps(prior: np.ndarray, real: np.ndarray, path: str | Path) -> Path:
    """Fig. 2: (a) the static prior map ``Mp`` of eq. 9, (b) the real target map ``Mt``."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    im = axes[0].imshow(prior, origin="lower", cmap="viridis")
    fig.colorbar(im, ax=axes[0], shrink=0.8)
    axes[0].set_title("a) prior information map Mp")
    axes[1].imshow(real, origin="lower", cmap="gray_r", interpolation="nearest")
    axes[1].set_title("b) real target map Mt")
    return save_figure(fig, path)


def fig3_density(snapshots: Sequence[np.ndarray], times: Sequence[float], hmap: HospitabilityMap,
                 path: str | Path, vehicles: Sequence[np.ndarray] | None = None) -> Path:
    """Fig. 3: the density at several times over the road map (log colour scale)."""
    plt = pyplot()
    from matplotlib.colors import LogNorm

    n = len(snapshots)
    fig, axes = plt.subplots(1, n, figsize=(3.4 * n, 3.6), squeeze=False)
    vmax = max(float(s.max()) for s in snapshots)
    norm = LogNorm(vmin=vmax * 1e-6, vmax=vmax)
    for k, (ax, p, t) in enumerate(zip(axes[0], snapshots, times, strict=True)):
        ax.imshow(hmap.values > 0, origin="lower", cmap="Greys", alpha=0.25,
                  extent=hmap.grid.extent, interpolation="nearest")
        shown = np.ma.masked_less_equal(p, vmax * 1e-6)
        im = ax.imshow(shown, origin="lower", cmap="inferno", norm=norm, extent=hmap.grid.extent,
                       interpolation="nearest")
        if vehicles is not None:
            pos = np.asarray(vehicles[k])
            xs = (pos[:, 1] + 0.5) * hmap.grid.dx
            ys = (pos[:, 0] + 0.5) * hmap.grid.dy
            ax.plot(xs, ys, "c^", ms=6)
        ax.set_title(f"t = {t:g}")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=list(axes[0]), shrink=0.8, label="p (log)")
    return save_figure(fig, path)


def fig4_paths(hmap: HospitabilityMap, paths: np.ndarray, modes: Sequence[str], path: str | Path,
               last_known: tuple[float, float] | None = None,
               target_path: np.ndarray | None = None, found_at: int | None = None) -> Path:
    """Fig. 4: the vehicles' paths over the road map.

    Args:
        paths: ``(steps + 1, m, 2)`` vehicle cells ``(row, col)`` over time.
        modes: Mode of each vehicle (``"converging"`` or ``"drive"``).
        target_path: ``(steps + 1, 2)`` world ``(x, y)`` of the true target.
    """
    plt = pyplot()
    g = hmap.grid
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    _draw_map(ax, hmap, alpha=0.55)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for v in range(paths.shape[1]):
        xs = (paths[:, v, 1] + 0.5) * g.dx
        ys = (paths[:, v, 0] + 0.5) * g.dy
        ls = "-" if modes[v] == "converging" else ":"
        ax.plot(xs, ys, ls, color=colours[v % len(colours)], lw=1.4,
                label=f"UAV{v + 1} ({modes[v]})")
        ax.plot(xs[0], ys[0], "o", color=colours[v % len(colours)])
    if target_path is not None:
        ax.plot(target_path[:, 0], target_path[:, 1], "-", color="w" if _is_binary(hmap) else "m",
                lw=2, label="target")
    if last_known is not None:
        ax.plot(*last_known, "kx", ms=10, mew=2, label="last known")
    if found_at is not None and target_path is not None:
        ax.plot(*target_path[found_at], "y*", ms=16, mec="k", label="detection")
    ax.set_xlim(0, g.extent[1])
    ax.set_ylim(0, g.extent[3])
    ax.set_xlabel("x1")
    ax.set_ylabel("x2")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_title("Paths of the UAVs")
    return save_figure(fig, path)


def search_canvas(hmap: HospitabilityMap, figsize: tuple[float, float] = (4.5, 4.5)):
    """The picture of a search at one step, as the animation draws it: the road map, the
    density, the vehicles and the true target.

    Returns:
        ``(fig, draw)``: the figure, and ``draw(density, positions, target, k)`` that shows
        step ``k`` on it (``positions`` ``(m, 2)`` vehicle cells, ``target`` world ``(x, y)``)
        and returns the artists it changed. :func:`animate_search` and the reinforcement
        learning environment's ``rgb_array`` render both draw with it.
    """
    plt = pyplot()
    g = hmap.grid
    fig, ax = plt.subplots(figsize=figsize)
    ax.imshow(hmap.values > 0, origin="lower", cmap="Greys", alpha=0.3, extent=g.extent,
              interpolation="nearest")
    im = ax.imshow(np.zeros(hmap.values.shape), origin="lower", cmap="inferno", extent=g.extent,
                   interpolation="nearest", alpha=0.85)
    (veh,) = ax.plot([], [], "c^", ms=7)
    (tgt,) = ax.plot([], [], "w*", ms=10, mec="k")
    title = ax.set_title("")
    ax.set_xticks([])
    ax.set_yticks([])

    def draw(density, positions, target, k):
        im.set_data(density)
        im.set_clim(0, max(float(density.max()), 1e-300))
        veh.set_data((positions[:, 1] + 0.5) * g.dx, (positions[:, 0] + 0.5) * g.dy)
        tgt.set_data([target[0]], [target[1]])
        title.set_text(f"k = {k}")
        return im, veh, tgt, title

    return fig, draw


def canvas_rgb(fig) -> np.ndarray:
    """The figure rendered to an ``(height, width, 3)`` uint8 array."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def animate_search(hmap: HospitabilityMap, densities: Sequence[np.ndarray], paths: np.ndarray,
                   target_path: np.ndarray, path: str | Path, fps: int = 10) -> Path:
    """An animated GIF of a search: density, vehicles and target at every recorded step."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, draw = search_canvas(hmap)

    def frame(k):
        return draw(densities[k], paths[k], target_path[k], k)

    anim = FuncAnimation(fig, frame, frames=len(densities), blit=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path
