"""hmapsearch: find a moving target with a team of UAVs on hospitability maps.

The target's position is a density propagated by a Fokker-Planck equation and shaped by a
hospitability map of the terrain (Kanchanavally, Ordóñez and Layne, ACC 2004).
"""

from hmapsearch.common import jitcache

jitcache.configure()  # before any kernel is compiled

from hmapsearch.errors import HmapsearchError, StabilityError, ZeroMassError  # noqa: E402

__version__ = "0.1.0"

# imported on first use, so that the command line starts (and takes Ctrl-C) before NumPy loads
_LAZY = {"Grid": "hmapsearch.grid", "HospitabilityMap": "hmapsearch.hmap",
         "RoadNetwork": "hmapsearch.hmap", "cross": "hmapsearch.hmap",
         "three_roads": "hmapsearch.hmap", "time_varying": "hmapsearch.hmap"}


def __getattr__(name: str) -> object:
    if name not in _LAZY:
        raise AttributeError(f"module 'hmapsearch' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


__all__ = [
    "Grid",
    "HmapsearchError",
    "HospitabilityMap",
    "RoadNetwork",
    "StabilityError",
    "ZeroMassError",
    "__version__",
    "cross",
    "three_roads",
    "time_varying",
]
