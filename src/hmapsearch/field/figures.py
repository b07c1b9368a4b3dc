"""Figures of a plan: the probability of success over time (the map is
:mod:`hmapsearch.field.mapfig`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def nice_length(length: float) -> float:
    """A round scale-bar length near ``length`` (1, 2 or 5 times a power of ten)."""
    e = 10 ** np.floor(np.log10(length))
    return float(max(m * e for m in (1, 2, 5) if m * e <= length))


def success_figure(curves: Sequence[tuple[str, np.ndarray, np.ndarray]], path: str | Path
                   ) -> Path:
    """Probability of success against minutes after launch, one curve per ``(label, minutes,
    success)``, with the 50 % and 90 % levels marked."""
    from hmapsearch.viz.plot import pyplot, save_figure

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
