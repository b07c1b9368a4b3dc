"""The particle cloud beside the diffusion: one trial's density under each model, a few steps.

A grid of panels, one row per density model and one column per step. A diffusion row draws
the density ``p(k)`` on a log colour scale (as Fig. 3); a particle row draws the cloud itself,
one point per particle coloured and sized by its weight, over the map. Every panel marks the
true target (and its path so far), the last sighting, the vehicles (and their paths so far),
the cells looked at before the step, and the detection once it has happened; a panel past the
end of its trial shows the trial's last state and says so in its title.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmapsearch.hmap import HospitabilityMap
from hmapsearch.viz.plot import MODE_STYLE, cells_xy, mode_handles, pyplot, save_figure

#: The colour of the cells looked at (as Fig. 3).
LOOKED = "#00e5ff"
#: The colour of a converging vehicle's path so far.
PATH = "#00606b"


@dataclass(frozen=True, kw_only=True, slots=True)
class CloudPanel:
    """One trial's state at one step, as a panel draws it.

    Attributes:
        step: The step asked for.
        shown: The step whose state this is: ``step``, or the trial's last step when the trial
            ended before it (at the detection, or at its horizon).
        density: The density ``p(shown)`` on the grid.
        particles: The cloud then, ``(positions (N, 2) in cells x / y, weights (N,))``
            (:attr:`hmapsearch.sim.engine.Trial.particles`), or ``None`` for a diffusion.
        paths: ``(shown + 1, m, 2)`` the vehicles' cells ``(row, col)`` at steps ``0 .. shown``.
        target_path: ``(shown + 1, 2)`` the true target's world ``(x, y)`` at those steps.
        looked: Boolean map of the cells looked at before ``shown`` (the looks that lowered
            the density).
        found_at: The step of the detection, when it happened before ``step`` (the look of
            step ``k`` comes after the state ``p(k)``). A trial that stops on the detection
            stopped there: the drawn state is the one the detecting look was taken from
            (``shown == found_at``).
        weights: A mixture's ``(component, weight)`` pairs then (its row draws the binned
            mixture), or ``None``.
    """

    step: int
    shown: int
    density: np.ndarray
    particles: tuple[np.ndarray, np.ndarray] | None
    paths: np.ndarray
    target_path: np.ndarray
    looked: np.ndarray
    found_at: int | None = None
    weights: tuple[tuple[str, float], ...] | None = None

    def title(self) -> str:
        """``step k = ...``, a mixture's component weights, and what stopped the trial
        before it."""
        text = f"step k = {self.step}"
        if self.weights is not None:  # two components a line: a panel is narrow
            parts = [f"{name.replace(' particles', '').replace('random-heading', 'heading')} "
                     f"{w:.2f}" for name, w in self.weights]
            text += "\nw: " + ",\n".join(", ".join(parts[i:i + 2])
                                          for i in range(0, len(parts), 2))
        if self.found_at is not None:
            return text + f"\nfound at step {self.found_at}" + (
                " (state then)" if self.shown < self.step else "")
        if self.shown < self.step:
            return text + f"\ntrial ended at step {self.shown}"
        return text


@dataclass(frozen=True, kw_only=True, slots=True)
class CloudRow:
    """A row of panels: one density model of the trial.

    Attributes:
        label: The row's name (the variant), drawn beside its first panel.
        panels: One panel per column, all with particles or all without.
        modes: Each vehicle's mode (``"converging"`` or ``"drive"``).
    """

    label: str
    panels: tuple[CloudPanel, ...]
    modes: tuple[str, ...]

    @property
    def cloud(self) -> bool:
        return self.panels[0].particles is not None


def _density_norm(rows: Sequence[CloudRow]):
    from matplotlib.colors import LogNorm

    vals = [float(p.density.max()) for r in rows if not r.cloud for p in r.panels]
    vmax = max(max(vals, default=1.0), 1e-300)
    return LogNorm(vmin=vmax * 1e-6, vmax=vmax)


def _weight_norm(rows: Sequence[CloudRow]):
    """One log scale for every cloud panel: weight times ``N``, 1 (a uniform cloud) in the
    middle of at least ``0.5 .. 2``."""
    from matplotlib.colors import LogNorm

    rel = [p.particles[1] * p.particles[1].size for r in rows if r.cloud for p in r.panels]
    hi = max((float(w.max()) for w in rel), default=1.0)
    lo = min((float(w[w > 0].min()) for w in rel if np.any(w > 0)), default=1.0)
    spread = max(hi, 1.0 / lo, 2.0)
    return LogNorm(vmin=1.0 / spread, vmax=spread)


def _draw_cloud(ax, panel: CloudPanel, g, norm, cmap):
    """The particles, the heaviest on top, the area growing with the weight; zero weights (a
    look's negative information, until the next resampling) small, in the 'bad' grey."""
    xy, w = panel.particles
    order = np.argsort(w, kind="stable")
    rel = w[order] * w.size
    size = np.where(rel > 0, np.clip(6.0 * rel, 3.0, 40.0), 2.5)
    return ax.scatter(xy[order, 0] * g.dx, xy[order, 1] * g.dy, c=rel, s=size, cmap=cmap,
                      norm=norm, linewidths=0, zorder=4)


def _draw_marks(ax, panel: CloudPanel, g, modes: Sequence[str], last_known) -> None:
    """Looked-at cells, vehicles and their paths, the target and its path, the detection."""
    import matplotlib.patheffects as pe
    from matplotlib.colors import ListedColormap

    if panel.looked.any():
        ax.imshow(np.ma.masked_where(~panel.looked, panel.looked), origin="lower",
                  cmap=ListedColormap([LOOKED]), alpha=0.45, extent=g.extent,
                  interpolation="nearest", zorder=2)
    for v, mode in enumerate(modes):
        st = MODE_STYLE[mode]
        xs, ys = cells_xy(panel.paths[:, v], g)
        # a converging path is the looked-at cells' route: thin and dark over them
        drive = mode == "drive"
        ax.plot(xs, ys, st["ls"], color=st["color"] if drive else PATH, lw=0.7 if drive else 0.6,
                alpha=0.5 if drive else 0.8, zorder=5)
        ax.plot(xs[-1], ys[-1], st["marker"], color=st["color"], mec="k", mew=0.6, ms=6,
                zorder=7)
    tp = panel.target_path
    halo = [pe.Stroke(linewidth=2.6, foreground="k"), pe.Normal()]
    ax.plot(tp[:, 0], tp[:, 1], "-", color="w", lw=1.4, zorder=6, path_effects=halo)
    ax.plot(*tp[-1], "o", color="w", mec="k", ms=6, zorder=8)
    if last_known is not None:
        ax.plot(*last_known, "x", color="k", ms=8, mew=1.8, zorder=8)
    if panel.found_at is not None:
        ax.plot(*tp[min(panel.found_at, len(tp) - 1)], "*", color="yellow", mec="k", ms=15,
                zorder=9)


def _handles(modes: Sequence[str], last_known, found: bool, looked: bool) -> list:
    import matplotlib.patheffects as pe
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    out = mode_handles(modes)
    out.append(Line2D([], [], ls="-", marker="o", color="w", mec="k", lw=1.4,
                      path_effects=[pe.Stroke(linewidth=2.6, foreground="k"), pe.Normal()],
                      label="target (and its path so far)"))
    if last_known is not None:
        out.append(Line2D([], [], ls="", marker="x", color="k", mew=1.8, label="last sighting"))
    if looked:
        out.append(Patch(color=LOOKED, alpha=0.45, label="cells looked at so far"))
    if found:
        out.append(Line2D([], [], ls="", marker="*", color="yellow", mec="k", ms=12,
                          label="detection"))
    return out


def fig_cloud(hmap: HospitabilityMap, rows: Sequence[CloudRow], path: str | Path, *,
              last_known: tuple[float, float] | None = None,
              title: str = "", binned: bool = False) -> Path:
    """The figure: one row per density model, one column per step.

    Args:
        hmap: The map (drawn faint under every panel).
        rows: The rows, each with the same number of panels.
        last_known: World ``(x, y)`` of the last sighting.
        title: The figure's title.
        binned: Draw a particle row's binned density faint under its cloud.
    """
    plt = pyplot()
    g = hmap.grid
    n = len(rows[0].panels)
    fig, axes = plt.subplots(len(rows), n, figsize=(3.1 * n + 1.6, 3.3 * len(rows) + 1.0),
                             squeeze=False, layout="constrained")
    dnorm, wnorm = _density_norm(rows), _weight_norm(rows)
    wcmap = plt.get_cmap("viridis").with_extremes(bad="0.2", under="0.2")
    floor = dnorm.vmin
    for r, row in enumerate(rows):
        mappable = None
        for c, panel in enumerate(row.panels):
            ax = axes[r, c]
            ax.imshow(hmap.values > 0, origin="lower", cmap="Greys", alpha=0.25,
                      extent=g.extent, interpolation="nearest", zorder=0)
            if not row.cloud or binned:
                im = ax.imshow(np.ma.masked_less_equal(panel.density, floor), origin="lower",
                               cmap="inferno", norm=dnorm, extent=g.extent,
                               interpolation="nearest", alpha=0.35 if row.cloud else 1.0,
                               zorder=1)
                mappable = mappable if row.cloud else im
            if row.cloud:
                mappable = _draw_cloud(ax, panel, g, wnorm, wcmap)
            _draw_marks(ax, panel, g, row.modes, last_known)
            ax.set_title(panel.title(), fontsize=9)
            ax.set_xlim(0, g.extent[1])
            ax.set_ylim(0, g.extent[3])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        axes[r, 0].set_ylabel(row.label, fontsize=9)
        label = ("particle weight x N (log; 1 = uniform,\ngrey = 0: looked at)" if row.cloud
                 else "p (log)")
        cb = fig.colorbar(mappable, ax=list(axes[r]), shrink=0.85, label=label)
        if row.cloud:  # plain numbers around 1, not powers of ten
            ticks = sorted({wnorm.vmin, 0.5, 1.0, 2.0, wnorm.vmax})
            cb.set_ticks(ticks, labels=[f"{t:.3g}" for t in ticks])
            cb.ax.minorticks_off()
    if title:
        fig.suptitle(title, fontsize=10)
    panels = [p for row in rows for p in row.panels]
    modes = sorted({m for row in rows for m in row.modes})
    handles = _handles(modes, last_known, any(p.found_at is not None for p in panels),
                       any(p.looked.any() for p in panels))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 4),
               fontsize=8)
    return save_figure(fig, path)
