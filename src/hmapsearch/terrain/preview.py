"""A preview figure of a terrain map and its factor layers."""

from __future__ import annotations

from pathlib import Path

from hmapsearch.terrain.build import TerrainMap


def preview(tm: TerrainMap, path: str | Path) -> Path:
    from hmapsearch.viz.plot import pyplot, save_figure

    plt = pyplot()
    layers = [("H", tm.hmap.values, "viridis")]
    for key, cmap in (("roads", "Reds"), ("w_landcover", "YlGn"), ("slope_deg", "magma"),
                      ("water", "Blues")):
        if key in tm.factors:
            layers.append((key, tm.factors[key], cmap))
    fig, axes = plt.subplots(1, len(layers), figsize=(3.6 * len(layers), 3.8), squeeze=False)
    x0, y0, x1, y1 = tm.extent
    for ax, (name, arr, cmap) in zip(axes[0], layers, strict=True):
        im = ax.imshow(arr, origin="lower", cmap=cmap, extent=(x0, x1, y0, y1),
                       interpolation="nearest")
        ax.set_title(name)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(im, ax=ax, shrink=0.7)
    return save_figure(fig, path)
