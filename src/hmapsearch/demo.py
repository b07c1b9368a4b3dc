"""The demo run by ``make demo``: the paper's Fig. 1 maps and Fig. 3 density snapshots."""

from __future__ import annotations

from pathlib import Path

from hmapsearch import cross, three_roads
from hmapsearch.density import gaussian_initial, propagate
from hmapsearch.plot import fig1_hmaps, fig3_density


def run_demo(out: Path) -> int:
    n, dt, sigma = 56, 0.5, 1.0
    h = cross(n, 1)
    p = gaussian_initial(h.grid, h.roads.junction, 1.0, h)
    snaps, times, t = [], (20, 40, 60, 80), 0
    for target in times:
        p = propagate(p, steps=int((target - t) / dt), dt=dt, sigma=sigma, hmap=h)
        t = target
        snaps.append(p)
    written = [
        fig1_hmaps([h, three_roads(n, 1)], out / "fig1_hmaps.png"),
        fig3_density(snaps, times, h, out / "fig3_density.png"),
    ]
    print(f"Fig. 1a density on a {n}x{n} cross, dt={dt}, sigma={sigma}:")
    for ti, s in zip(times, snaps, strict=True):
        print(f"  t={ti:>3}: mass={s.sum():.12f}, off-road mass={s[h.values == 0].sum():.1e}")
    for w in written:
        print(f"wrote {w}")
    return 0
