"""hmapsearch: find a moving target with a team of UAVs on hospitability maps.

The target's position is a density propagated by a Fokker-Planck equation and shaped by a
hospitability map of the terrain (Kanchanavally, Ordóñez and Layne, ACC 2004).
"""

from hmapsearch import _jitcache

_jitcache.configure()  # before any kernel is compiled

from hmapsearch.errors import HmapsearchError, StabilityError, ZeroMassError  # noqa: E402
from hmapsearch.grid import Grid  # noqa: E402
from hmapsearch.hmap import HospitabilityMap, RoadNetwork, cross, three_roads, time_varying  # noqa: E402

__version__ = "0.1.0"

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
