"""Figures of the paper (Figs. 1-4) and an animation of a search.

matplotlib is imported inside each function, so importing hmapsearch stays light and works on a
machine without a display (the Agg backend is used).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hmapsearch.common.outputs import atomic_path
from hmapsearch.hmap import HospitabilityMap
from hmapsearch.viz.animation import animation_frames, write_gif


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
    try:
        with atomic_path(path) as tmp, warnings.catch_warnings():
            # a name from a file in a script the font lacks: boxes in a title, not an error
            warnings.filterwarnings("ignore", "Glyph .* missing from font", UserWarning)
            fig.savefig(tmp, dpi=110, bbox_inches="tight", metadata={"Software": None})
    finally:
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


#: How each mode's vehicles are drawn (markers in Fig. 3 and the animation, lines in Fig. 4).
MODE_STYLE = {"converging": {"marker": "^", "color": "#00e5ff", "ls": "-",
                              "label": "converging UAV"},
               "drive": {"marker": "s", "color": "#ff9f1c", "ls": ":",
                         "label": "drive-search UAV"}}


def cells_xy(cells: np.ndarray, g) -> tuple[np.ndarray, np.ndarray]:
    """World ``x, y`` of cell centres ``(..., 2)`` ``(row, col)``."""
    cells = np.asarray(cells)
    return (cells[..., 1] + 0.5) * g.dx, (cells[..., 0] + 0.5) * g.dy


def _empty_note(ax, arr: np.ndarray, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9,
            color="0.3")
    ax.set_xlim(-0.5, arr.shape[1] - 0.5)
    ax.set_ylim(-0.5, arr.shape[0] - 0.5)


def fig2_maps(prior: np.ndarray, real: np.ndarray, path: str | Path) -> Path:
    """Fig. 2: (a) the static prior map ``Mp`` of eq. 9, (b) the real target map ``Mt``.

    An all-zero map (a scenario without static targets) is drawn empty and says so, without a
    colour bar that would scale nothing.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    if float(np.max(prior, initial=0.0)) > 0:
        im = axes[0].imshow(prior, origin="lower", cmap="viridis")
        fig.colorbar(im, ax=axes[0], shrink=0.8)
    else:
        _empty_note(axes[0], prior, "Mp = 0 everywhere:\nno static-target prior")
    axes[0].set_title("a) prior information map Mp")
    if float(np.max(real, initial=0.0)) > 0:
        axes[1].imshow(real, origin="lower", cmap="gray_r", interpolation="nearest")
    else:
        _empty_note(axes[1], real, "Mt = 0 everywhere:\nno static targets")
    axes[1].set_title("b) real target map Mt")
    return save_figure(fig, path)


def mode_handles(modes: Sequence[str], lines: bool = False) -> list:
    from matplotlib.lines import Line2D

    out = []
    for mode in ("converging", "drive"):
        if mode in modes:
            st = MODE_STYLE[mode]
            out.append(Line2D([], [], color=st["color"], ls=st["ls"] if lines else "",
                              marker=None if lines else st["marker"], label=st["label"]))
    return out


def fig3_density(snapshots: Sequence[np.ndarray], times: Sequence[float], hmap: HospitabilityMap,
                 path: str | Path, vehicles: Sequence[np.ndarray] | None = None,
                 modes: Sequence[str] | None = None,
                 looked: Sequence[np.ndarray] | None = None) -> Path:
    """Fig. 3: the density at several times over the road map (log colour scale).

    Args:
        vehicles: Per snapshot, the vehicles' cells ``(m, 2)`` then.
        modes: Each vehicle's mode, to tell converging and drive-search vehicles apart.
        looked: Per snapshot, a boolean map of the cells looked at before it whose looks lower
            the density (eq. 13; for the particles, their weights), drawn over it.
    """
    plt = pyplot()
    from matplotlib.colors import ListedColormap, LogNorm
    from matplotlib.patches import Patch

    n = len(snapshots)
    fig, axes = plt.subplots(1, n, figsize=(3.4 * n, 3.9), squeeze=False, layout="constrained")
    vmax = max(float(s.max()) for s in snapshots)
    norm = LogNorm(vmin=vmax * 1e-6, vmax=vmax)
    ext = hmap.grid.extent
    modes = list(modes) if modes is not None else ["converging"] * (
        0 if vehicles is None else len(vehicles[0]))
    for k, (ax, p, t) in enumerate(zip(axes[0], snapshots, times, strict=True)):
        ax.imshow(hmap.values > 0, origin="lower", cmap="Greys", alpha=0.25, extent=ext,
                  interpolation="nearest")
        im = ax.imshow(np.ma.masked_less_equal(p, vmax * 1e-6), origin="lower", cmap="inferno",
                       norm=norm, extent=ext, interpolation="nearest")
        if looked is not None:
            ax.imshow(np.ma.masked_where(~looked[k], looked[k]), origin="lower",
                      cmap=ListedColormap(["#00e5ff"]), alpha=0.45, extent=ext,
                      interpolation="nearest")
        if vehicles is not None:
            xs, ys = cells_xy(vehicles[k], hmap.grid)
            for v, mode in enumerate(modes):
                st = MODE_STYLE[mode]
                ax.plot(xs[v], ys[v], st["marker"], color=st["color"], mec="k", mew=0.6, ms=6)
        ax.set_title(f"t = {t:g}")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(im, ax=list(axes[0]), shrink=0.8, label="p (log)")
    handles = mode_handles(modes)
    if looked is not None:
        handles.append(Patch(color="#00e5ff", alpha=0.45,
                             label="cells looked at so far (p lowered there)"))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    return save_figure(fig, path)


def _split_at(xs: np.ndarray, ys: np.ndarray, k: int | None):
    """The path up to step ``k`` and from it on (``None`` after when ``k`` is ``None``)."""
    if k is None or k >= len(xs) - 1:
        return (xs, ys), None
    return (xs[:k + 1], ys[:k + 1]), (xs[k:], ys[k:])


def fig4_paths(hmap: HospitabilityMap, paths: np.ndarray, modes: Sequence[str], path: str | Path,
               last_known: tuple[float, float] | None = None,
               target_path: np.ndarray | None = None, found_at: int | None = None,
               static: Sequence[tuple[float, float]] = ()) -> Path:
    """Fig. 4: the vehicles' paths over the road map.

    Paths are solid (converging) or dotted (drive-search) up to the detection and faint and
    dashed after it. Each vehicle's path is offset by a fraction of a cell, so that vehicles
    flying one lane stay visible side by side.

    Args:
        paths: ``(steps + 1, m, 2)`` vehicle cells ``(row, col)`` over time.
        modes: Mode of each vehicle (``"converging"`` or ``"drive"``).
        target_path: ``(steps + 1, 2)`` world ``(x, y)`` of the true target.
        found_at: Step of the detection.
        static: World ``(x, y)`` of the static targets.
    """
    plt = pyplot()
    import matplotlib.patheffects as pe
    from matplotlib.lines import Line2D

    g = hmap.grid
    fig, ax = plt.subplots(figsize=(8.2, 5.5))
    _draw_map(ax, hmap, alpha=0.55)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    m = paths.shape[1]
    conv = [v for v in range(m) if modes[v] == "converging"]
    for v in range(m):
        off = (v - (m - 1) / 2) * 0.22
        xs, ys = cells_xy(paths[:, v], g)
        xs, ys = xs + off * 0.85 * g.dx, ys + off * 0.5 * g.dy
        col = colours[v % len(colours)]
        before, after = _split_at(xs, ys, found_at)
        # converging paths nested: the first widest, each next thinner and on top
        rank = conv.index(v) if v in conv else -1
        lw = 1.3 + 1.0 * (len(conv) - 1 - rank) if rank >= 0 else 1.1
        ax.plot(*before, MODE_STYLE[modes[v]]["ls"], color=col, lw=lw, zorder=3 + rank,
                label=f"UAV{v + 1} ({modes[v]})")
        if after is not None:
            ax.plot(*after, "--", color=col, lw=0.8, alpha=0.35, zorder=1)
        ax.plot(xs[0], ys[0], "o", color=col, mec="k", ms=7, zorder=9, clip_on=False)
    handles, _ = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], ls="", marker="o", color="w", mec="k", ms=7,
                          label="start (UAV colour)"))
    if found_at is not None and found_at < len(paths) - 1:
        handles.append(Line2D([], [], ls="--", color="0.4", alpha=0.6, label="after the detection"))
    if target_path is not None:
        tp = target_path if found_at is None else target_path[:found_at + 1]
        handles += ax.plot(tp[:, 0], tp[:, 1], "-", color="w" if _is_binary(hmap) else "m",
                           lw=2.2, zorder=8, label="target" + (" (to the detection)"
                                                               if found_at is not None else ""),
                           path_effects=[pe.Stroke(linewidth=3.6, foreground="k"), pe.Normal()])
    if len(static):
        st = np.asarray(static, dtype=float)
        handles += ax.plot(st[:, 0], st[:, 1], "D", color="w", mec="k", ms=7, zorder=9, ls="",
                           label="static target")
    if last_known is not None:
        handles += ax.plot(*last_known, "kx", ms=10, mew=2, zorder=9, label="last known")
    if found_at is not None and target_path is not None:
        handles += ax.plot(*target_path[found_at], "y*", ms=16, mec="k", zorder=10,
                           label=f"detection (step {found_at})")
    ax.set_xlim(0, g.extent[1])
    ax.set_ylim(0, g.extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x1")
    ax.set_ylabel("x2")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0,
              fontsize=8, title="paths offset by up to 0.3 cell,\nconverging ones nested "
              "wide to\nthin: shared lanes stay visible", title_fontsize=7)
    ax.set_title("Paths of the UAVs")
    return save_figure(fig, path)


def search_animation(hmap: HospitabilityMap, densities: Sequence[np.ndarray], paths: np.ndarray,
                     target_path: np.ndarray, *, steps: Sequence[int] | None = None,
                     modes: Sequence[str] | None = None,
                     detection: tuple[int, tuple[float, float]] | None = None):
    """The figure of an animated search and its frame function ``update(i)``, which returns
    the artists it changed.

    The density has one log colour scale for every frame (with its colour bar); each frame's
    title gives its step; converging and drive-search vehicles have their own markers; from the
    detection on, the detection is marked.

    Args:
        densities: The density of each frame.
        paths: ``(frames, m, 2)`` vehicle cells of each frame.
        target_path: ``(frames, 2)`` world ``(x, y)`` of the target in each frame.
        steps: The step of each frame (default ``0, 1, ...``).
        modes: Each vehicle's mode (default: all converging).
        detection: The detection's step and world ``(x, y)``.
    """
    plt = pyplot()
    from matplotlib.colors import LogNorm
    from matplotlib.lines import Line2D

    g = hmap.grid
    steps = list(range(len(densities))) if steps is None else [int(s) for s in steps]
    modes = ["converging"] * paths.shape[1] if modes is None else list(modes)
    fig, ax = plt.subplots(figsize=(5.4, 5.4), layout="constrained")
    ax.imshow(hmap.values > 0, origin="lower", cmap="Greys", alpha=0.3, extent=g.extent,
              interpolation="nearest")
    vmax = max(max(float(d.max()) for d in densities), 1e-300)
    floor = vmax * 1e-6
    im = ax.imshow(np.ma.masked_less_equal(densities[0], floor), origin="lower", cmap="inferno",
                   norm=LogNorm(vmin=floor, vmax=vmax), extent=g.extent,
                   interpolation="nearest", alpha=0.9)
    fig.colorbar(im, ax=ax, shrink=0.8, label="p (log, one scale for all frames)")
    groups = {}
    for mode in ("converging", "drive"):
        st = MODE_STYLE[mode]
        idx = [v for v, md in enumerate(modes) if md == mode]
        if idx:
            (line,) = ax.plot([], [], st["marker"], color=st["color"], mec="k", mew=0.6, ms=7,
                              ls="", label=st["label"])
            groups[mode] = (idx, line)
    (tgt,) = ax.plot([], [], "o", color="w", mec="k", ms=6, ls="", label="target")
    det = None
    if detection is not None:
        (det,) = ax.plot(*detection[1], "*", color="yellow", mec="k", ms=16, ls="",
                         label=f"detection (step {detection[0]})", visible=False)
    title = ax.set_title("")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_xlim(0, g.extent[1])
    ax.set_ylim(0, g.extent[3])
    # proxies: the detection marker is hidden until the detection, its legend entry is not
    handles = [Line2D([], [], ls="", marker=h.get_marker(), color=h.get_color(), mec="k", ms=7,
                      label=h.get_label())
               for h in [line for _, line in groups.values()] + [tgt] + ([det] if det else [])]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8)

    def update(i: int):
        im.set_data(np.ma.masked_less_equal(densities[i], floor))
        for idx, line in groups.values():
            xs, ys = cells_xy(paths[i, idx], g)
            line.set_data(xs, ys)
        tgt.set_data([target_path[i, 0]], [target_path[i, 1]])
        found = detection is not None and steps[i] >= detection[0]
        if det is not None:
            det.set_visible(found)
        title.set_text(f"step k = {steps[i]}"
                       + (f"  (target detected at step {detection[0]})" if found else ""))
        return [im, *(line for _, line in groups.values()), tgt, title] + ([det] if det else [])

    return fig, update


def canvas_rgb(fig) -> np.ndarray:
    """The figure rendered to an ``(height, width, 3)`` uint8 array."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def animate_search(hmap: HospitabilityMap, densities: Sequence[np.ndarray], paths: np.ndarray,
                   target_path: np.ndarray, path: str | Path, fps: int = 10, *,
                   steps: Sequence[int] | None = None, modes: Sequence[str] | None = None,
                   detection: tuple[int, tuple[float, float]] | None = None) -> Path:
    """An animated GIF of a search (see :func:`search_animation` for what it shows)."""
    fig, update = search_animation(hmap, densities, paths, target_path, steps=steps,
                                   modes=modes, detection=detection)
    try:
        frames = list(animation_frames(fig, update, len(densities)))
    finally:
        pyplot().close(fig)
    return write_gif(frames, path, fps)


#: Bars of the reproduction chart in their order within a group: our planner, or the paper's
#: figure (``("paper", method)``) drawn beside the planners that read it.
_CHART_BARS = (("exhaustive-road", "C0"), ("exhaustive-expanding", "C9"),
               (("paper", "exhaustive"), "#7f7f7f"), ("ppp", "C3"), (("paper", "ppp"), "#e8a0a0"),
               ("lawnmower", "C2"))


def reproduce_chart(rows: Sequence[dict], paper: dict, titles: dict, path: str | Path) -> Path:
    """The reproduction of Tables I and II as bars with 95 % intervals.

    Our mean ``T`` with its t interval and ``P`` with its Wilson interval, per converging count;
    the paper's figures (hatched, no interval: the paper gives none) only beside the planners
    that read the paper's two (both exhaustive readings, PPP).

    Args:
        rows: Summary rows of :func:`hmapsearch.experiments.reproduce.rows_of`.
        paper: The paper's ``{table: {converging: {method: (T, P)}}}``.
        titles: A title per table.
    """
    plt = pyplot()
    from matplotlib.patches import Patch

    tables = sorted({r["table"] for r in rows})
    fig, axes = plt.subplots(2, len(tables), figsize=(6.5 * len(tables), 7.5), squeeze=False,
                             constrained_layout=True)
    present = {r["planner"] for r in rows}
    bars = [(b, c) for b, c in _CHART_BARS if isinstance(b, tuple) or b in present]
    bars += [(p, f"C{4 + i}") for i, p in enumerate(sorted(present - {b for b, _ in bars}))]
    width = 0.8 / len(bars)
    for col, table in enumerate(tables):
        sub = [r for r in rows if r["table"] == table]
        counts = sorted({r["converging"] for r in sub})
        trials = sorted({r["trials"] for r in sub})
        for row_i, key in enumerate(("T", "P")):
            ax = axes[row_i, col]
            for k in counts:
                for j, (bar, colour) in enumerate(bars):
                    x = k + (j - (len(bars) - 1) / 2) * width
                    if isinstance(bar, tuple):
                        ref = paper[table].get(k, {}).get(bar[1])
                        if ref is not None:
                            ax.bar(x, ref[0 if key == "T" else 1], width, color=colour,
                                   hatch="//", edgecolor="k", linewidth=0.3)
                        continue
                    r = next((x_ for x_ in sub if x_["converging"] == k and x_["planner"] == bar),
                             None)
                    if r is None:
                        continue
                    if r[key] is None:  # no trial found the target: no T to draw
                        ax.plot(x, 0, "x", color=colour, ms=6, mew=1.5, clip_on=False)
                        continue
                    lo, hi = (r["T_lo"], r["T_hi"]) if key == "T" else (r["P_lo"], r["P_hi"])
                    err = None if lo is None else [[r[key] - lo], [hi - r[key]]]
                    ax.bar(x, r[key], width, color=colour, yerr=err, capsize=2,
                           error_kw={"lw": 0.8})
            ax.set_xticks(counts)
            if key == "P":
                ax.set_ylim(0, 1.05)
                ax.set_ylabel("P (Wilson 95 % CI)")
                ax.set_xlabel("converging UAVs")
            else:
                ax.set_ylabel("mean T over found trials (t 95 % CI)")
                n = "/".join(str(t) for t in trials)
                ax.set_title(f"{titles.get(table, table)}\nours: N = {n} trials per bar; "
                             "paper: N = 50", fontsize=10)
    from matplotlib.lines import Line2D

    handles = [Patch(color=c, label=b) for b, c in bars if not isinstance(b, tuple)]
    handles += [Patch(facecolor=c, hatch="//", edgecolor="k", label=f"paper {b[1]}")
                for b, c in bars if isinstance(b, tuple)]
    handles.append(Line2D([], [], ls="", marker="x", color="k", label="T: none found"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8)
    return save_figure(fig, path)
