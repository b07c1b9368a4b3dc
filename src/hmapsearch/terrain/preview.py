"""A preview figure of a terrain map and its factor layers, and the two files ``hmap build``
writes: the map as a GeoTIFF and its preview beside it, both written or neither."""

from __future__ import annotations

import os
from pathlib import Path

from hmapsearch.errors import HmapsearchError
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


def preview_path(out: str | Path, flag: str = "--out") -> Path:
    """The preview's path beside the GeoTIFF ``out`` (its name with ``.png``), checked before
    any work: another file than ``out`` (on a file system that ignores case too), and no
    folder.

    Raises:
        HmapsearchError: naming ``flag``, ``out`` and the preview.
    """
    out = Path(out)
    png = out.with_suffix(".png")
    same = out.suffix.lower() == ".png" or (
        out.exists() and png.exists() and os.path.samefile(out, png))
    if same:
        raise HmapsearchError(f"{flag} {str(out)!r}: the preview {png.name!r} would be the same "
                              "file as the map: name the map .tif")
    if png.is_dir():
        raise HmapsearchError(f"{flag} {str(out)!r}: the preview {str(png)!r} is a folder")
    return png


def write_map(tm: TerrainMap, out: str | Path) -> tuple[Path, Path]:
    """The map as a GeoTIFF at ``out`` and its preview (:func:`preview_path`), each made in a
    temporary file beside its own and both renamed in only when both are complete: an error
    leaves the earlier pair, or none.

    Returns:
        ``(map, preview)``.
    """
    from hmapsearch.common.outputs import atomic_path
    from hmapsearch.terrain.io import write_geotiff

    out = Path(out)
    png = preview_path(out)
    with atomic_path(png) as tmp_png, atomic_path(out) as tmp_map:
        write_geotiff(tmp_map, tm.hmap.values, tm, ["hospitability"])
        preview(tm, tmp_png)
    return out, png
