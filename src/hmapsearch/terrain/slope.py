"""Slope from a DEM, in degrees, measured over true ground distances.

A DEM's cell size is ground metres only in a metric projection such as UTM. In Web Mercator
(EPSG:3857) a "metre" is ``1 / cos(latitude)`` ground metres (2 at 60° N, so slopes would come
out half as steep), in a geographic CRS a cell is degrees, in some national grids feet. Here a
CRS whose cell sizes match the ground within :data:`METRIC_TOLERANCE` is used as it stands;
any other gets the geodesic distance (on the CRS's ellipsoid) between neighbouring cells.
"""

from __future__ import annotations

import math

import numpy as np

from hmapsearch.errors import HmapsearchError

#: A projected CRS whose cell sizes match the ground distances within this fraction is taken
#: as metric as it stands (UTM, national grids); any other gets the true ground distances.
METRIC_TOLERANCE = 1e-3


def _centres_lonlat(transform, crs, rows: np.ndarray, cols: np.ndarray):
    from pyproj import CRS, Transformer

    c = CRS.from_wkt(crs.to_wkt())
    x = transform.a * cols + transform.b * rows + transform.c
    y = transform.d * cols + transform.e * rows + transform.f
    to_geo = Transformer.from_crs(c, c.geodetic_crs, always_xy=True)
    lon, lat = to_geo.transform(x, y)
    return np.asarray(lon), np.asarray(lat), c.get_geod()


def ground_spacing(transform, crs, shape: tuple[int, int], rows=None, cols=None):
    """Ground distances in metres on the ellipsoid between neighbouring cell centres:
    ``(dx, dy)``, ``dx[i, j]`` from cell ``(i, j)`` to ``(i, j + 1)`` and ``dy[i, j]`` to
    ``(i + 1, j)`` (at the given rows and columns only, when given)."""
    h, w = shape
    rows = np.arange(h) if rows is None else np.asarray(rows)
    cols = np.arange(w) if cols is None else np.asarray(cols)
    rr, cc = np.meshgrid(rows + 0.5, cols + 0.5, indexing="ij")
    lon, lat, geod = _centres_lonlat(transform, crs, rr, cc)
    lon_e, lat_e, _ = _centres_lonlat(transform, crs, rr, cc + 1)
    lon_n, lat_n, _ = _centres_lonlat(transform, crs, rr + 1, cc)
    dx = geod.inv(lon, lat, lon_e, lat_e)[2]
    dy = geod.inv(lon, lat, lon_n, lat_n)[2]
    return np.asarray(dx, dtype=np.float64), np.asarray(dy, dtype=np.float64)


def _is_metric(transform, crs, shape: tuple[int, int]) -> bool:
    """Whether the CRS's cell sizes are ground metres (within :data:`METRIC_TOLERANCE`),
    judged on a 9 x 9 lattice of cells over the raster."""
    if crs.is_geographic:
        return False
    h, w = shape
    rows = np.unique(np.linspace(0, h - 1, 9).round().astype(int))
    cols = np.unique(np.linspace(0, w - 1, 9).round().astype(int))
    dx, dy = ground_spacing(transform, crs, shape, rows, cols)
    nx_, ny_ = math.hypot(transform.a, transform.d), math.hypot(transform.b, transform.e)
    return bool(np.all(np.abs(dx / nx_ - 1) <= METRIC_TOLERANCE)
                and np.all(np.abs(dy / ny_ - 1) <= METRIC_TOLERANCE))


def _gradient(z: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.gradient`` with a spacing per cell pair: centred differences over the two
    neighbours' distances inside, one-sided ones on the edges."""
    gx = np.empty_like(z)
    gy = np.empty_like(z)
    gx[:, 1:-1] = (z[:, 2:] - z[:, :-2]) / (dx[:, 1:-1] + dx[:, :-2])
    gx[:, 0] = (z[:, 1] - z[:, 0]) / dx[:, 0]
    gx[:, -1] = (z[:, -1] - z[:, -2]) / dx[:, -2]
    gy[1:-1] = (z[2:] - z[:-2]) / (dy[1:-1] + dy[:-2])
    gy[0] = (z[1] - z[0]) / dy[0]
    gy[-1] = (z[-1] - z[-2]) / dy[-2]
    return gy, gx


#: Ground distances are computed exactly every this many cells and interpolated linearly in
#: between (they vary smoothly: the relative error is below 1e-9 on a 10 km DEM).
LATTICE = 8


def _lattice(n: int) -> np.ndarray:
    return np.unique(np.r_[np.arange(0, n, LATTICE), n - 1])


def _interp2(rows: np.ndarray, cols: np.ndarray, d: np.ndarray, h: int, w: int
             ) -> np.ndarray:
    """Bilinear interpolation of lattice values ``d`` onto every cell (separably)."""
    allc, allr = np.arange(w), np.arange(h)
    along = np.stack([np.interp(allc, cols, row) for row in d])  # (lattice rows, w)
    return np.stack([np.interp(allr, rows, along[:, j]) for j in range(w)], axis=1)


def _spacing_everywhere(transform, crs, shape: tuple[int, int]):
    """:func:`ground_spacing` at every cell, exact on a lattice and interpolated between."""
    h, w = shape
    rows, cols = _lattice(h), _lattice(w)
    dx, dy = ground_spacing(transform, crs, shape, rows, cols)
    if rows.size == h and cols.size == w:
        return dx, dy
    return _interp2(rows, cols, dx, h, w), _interp2(rows, cols, dy, h, w)


def slope_degrees(dem: np.ndarray, transform, crs) -> np.ndarray:
    """Slope in degrees on the DEM's own grid, from true ground distances.

    A projected CRS whose cell size is ground metres (UTM, national grids: within
    :data:`METRIC_TOLERANCE`) uses its cell size as it stands. Any other CRS (geographic,
    Web Mercator, whose metres are ``1 / cos(latitude)`` ground metres, a CRS in feet) gets the
    geodesic distance between neighbouring cell centres, cell by cell. Elevations are metres.

    Raises:
        HmapsearchError: a DEM with fewer than 2 cells along an axis.
    """
    if min(dem.shape) < 2:
        raise HmapsearchError(f"dem: a slope needs at least 2 x 2 DEM cells, got {dem.shape}")
    if _is_metric(transform, crs, dem.shape):
        gy, gx = np.gradient(dem, abs(transform.e), abs(transform.a))
    else:
        dx, dy = _spacing_everywhere(transform, crs, dem.shape)
        gy, gx = _gradient(dem, dx, dy)
    return np.degrees(np.arctan(np.hypot(gx, gy)))
