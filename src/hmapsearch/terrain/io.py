"""GIS outputs: GeoTIFF (maps, density snapshots), NetCDF (density over time), GeoJSON (paths).

Arrays come in the package's orientation (row 0 at the south edge) and are written north-up.
Each file is written atomically (:mod:`hmapsearch.common.outputs`). A GeoTIFF is made in memory and
written by plain I/O (GDAL reports a full disk on stderr and goes on, leaving a broken file);
a failed NetCDF write is reported with its real cause
(:func:`~hmapsearch.common.outputs.write_failure`).
"""

from __future__ import annotations

import json
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

from hmapsearch.common.outputs import atomic_path, write_bytes, write_failure, write_text
from hmapsearch.errors import HmapsearchError
from hmapsearch.terrain.build import TerrainMap


def save_raster(path: str | Path, stack: np.ndarray, *, crs, transform,
                descriptions: list[str] | None = None, **profile) -> Path:
    """A ``(bands, rows, cols)`` raster (north-up) as a GeoTIFF: made in memory, then written
    atomically with plain I/O (so a full disk is an ``OSError``, never a broken file)."""
    from rasterio.io import MemoryFile

    with MemoryFile() as mem:
        with mem.open(driver="GTiff", height=stack.shape[1], width=stack.shape[2],
                      count=stack.shape[0], dtype=stack.dtype.name, crs=crs,
                      transform=transform, **profile) as dst:
            dst.write(stack)
            for i, d in enumerate(descriptions or []):
                dst.set_band_description(i + 1, d)
        data = mem.read()
    return write_bytes(path, data)


def write_geotiff(path: str | Path, bands: np.ndarray | list[np.ndarray], tm: TerrainMap,
                  descriptions: list[str] | None = None) -> Path:
    """One or several bands (each ``(ny, nx)``, package orientation) as a GeoTIFF."""
    stack = np.asarray(bands, dtype=np.float64)
    if stack.ndim == 2:
        stack = stack[None]
    return save_raster(path, tm.to_raster(stack), crs=tm.crs, transform=tm.transform,
                       descriptions=descriptions, compress="deflate")


def read_geotiff(path: str | Path) -> tuple[np.ndarray, object, object]:
    """``(bands, transform, crs)`` of a GeoTIFF, bands in the package's orientation."""
    import rasterio

    with rasterio.open(path) as src:
        return src.read()[..., ::-1, :].astype(np.float64), src.transform, src.crs


def _times(start: str, step_seconds: float, steps) -> list[str]:
    try:
        t0 = datetime.fromisoformat(start.replace("Z", "+00:00"))
    except ValueError:
        raise HmapsearchError(f"map.start_time must be an ISO 8601 time, got {start!r}") from None
    return [(t0 + timedelta(seconds=float(k) * step_seconds)).isoformat().replace("+00:00", "Z")
            for k in steps]


def write_netcdf(path: str | Path, snapshots: dict[int, np.ndarray], tm: TerrainMap, *,
                 start_time: str, step_seconds: float) -> Path:
    """Density snapshots as NetCDF: ``density(time, y, x)`` with the CRS (CF grid mapping)."""
    import xarray as xr
    from pyproj import CRS

    steps = sorted(snapshots)
    data = np.stack([snapshots[k][::-1] for k in steps])  # north-up
    ny, nx = data.shape[1:]
    x0, _, _, y1 = tm.extent
    x = x0 + (np.arange(nx) + 0.5) * tm.cell
    y = y1 - (np.arange(ny) + 0.5) * tm.cell
    times = np.array([np.datetime64(t.replace("Z", "")) for t in
                      _times(start_time, step_seconds, steps)], dtype="datetime64[ns]")
    crs = CRS.from_wkt(tm.crs)
    ds = xr.Dataset(
        {"density": (("time", "y", "x"), data, {"long_name": "target position density",
                                                "units": "1", "grid_mapping": "spatial_ref"}),
         "step": (("time",), np.asarray(steps, dtype=np.int64))},
        coords={"time": times, "y": ("y", y, {"units": "m", "standard_name":
                                                "projection_y_coordinate"}),
                "x": ("x", x, {"units": "m", "standard_name": "projection_x_coordinate"}),
                "spatial_ref": ((), 0, {**crs.to_cf(), "crs_wkt": tm.crs,
                                        "spatial_ref": tm.crs})},
        attrs={"title": "hmapsearch density snapshots", "Conventions": "CF-1.8"},
    )
    path = Path(path)
    with atomic_path(path) as tmp:
        try:
            ds.to_netcdf(tmp, engine="netcdf4")
        except (RuntimeError, OSError) as exc:  # HDF5 hides the cause: find it
            raise write_failure(path, tmp, data.nbytes, exc, "the NetCDF library") from None
    return path


def write_geojson(path: str | Path, tm: TerrainMap, paths: np.ndarray, modes: list[str],
                  target_path: np.ndarray, k_detect: int | None, *, start_time: str,
                  step_seconds: float) -> Path:
    """Vehicle and target tracks (LineStrings in WGS 84 with a time per vertex, RFC 7946) and
    the detection point.

    Args:
        paths: ``(steps, m, 2)`` vehicle cells ``(row, col)``.
        target_path: ``(steps, 2)`` target ``(x, y)`` in cell units.
    """
    steps = np.arange(paths.shape[0])
    times = _times(start_time, step_seconds, steps)
    features = []
    for v in range(paths.shape[1]):
        lon, lat = tm.cell_to_lonlat(paths[:, v, 1] + 0.5, paths[:, v, 0] + 0.5)
        features.append({"type": "Feature",
                         "properties": {"kind": "vehicle", "vehicle": v + 1, "mode": modes[v],
                                        "times": times},
                         "geometry": {"type": "LineString",
                                      "coordinates": np.round(np.c_[lon, lat], 8).tolist()}})
    lon, lat = tm.cell_to_lonlat(target_path[:, 0], target_path[:, 1])
    features.append({"type": "Feature", "properties": {"kind": "target", "times": times},
                     "geometry": {"type": "LineString",
                                  "coordinates": np.round(np.c_[lon, lat], 8).tolist()}})
    if k_detect is not None:
        features.append({"type": "Feature",
                         "properties": {"kind": "detection", "step": int(k_detect),
                                        "time": times[k_detect]},
                         "geometry": {"type": "Point", "coordinates":
                                      [round(float(lon[k_detect]), 8),
                                       round(float(lat[k_detect]), 8)]}})
    return write_text(path, json.dumps({"type": "FeatureCollection", "features": features})
                      + "\n")
