"""Real terrain: hospitability maps from elevation, land cover and road vectors; GIS in and out.

Everything here needs the optional ``geo`` extra (``pip install 'hmapsearch[geo]'``: rasterio,
pyproj, shapely, geopandas with pyogrio, pyrosm, xarray). The core package works without it;
a call that needs it says which extra to install.
"""

from __future__ import annotations

from hmapsearch.errors import HmapsearchError

GEO_MODULES = ("rasterio", "pyproj", "shapely", "geopandas", "xarray")


def require_geo(what: str = "this") -> None:
    """Raise a one-line error naming the extra when the GIS stack is not installed."""
    import importlib.util

    missing = [m for m in GEO_MODULES if importlib.util.find_spec(m) is None]
    if missing:
        raise HmapsearchError(
            f"{what} needs the geo extra ({', '.join(missing)} missing): "
            "pip install 'hmapsearch[geo]'"
        )


__all__ = ["require_geo"]
