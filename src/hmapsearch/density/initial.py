"""The initial density: a Gaussian at the last sighting, times ``H``, normalised (SPEC §3)."""

from __future__ import annotations

import numpy as np

from hmapsearch.common.validate import finite
from hmapsearch.errors import HmapsearchError, ZeroMassError
from hmapsearch.grid import Grid
from hmapsearch.hmap import HospitabilityMap, as_array


def gaussian_initial(grid: Grid, centre: tuple[float, float], sigma0: float = 1.0,
                     hmap: HospitabilityMap | np.ndarray | None = None) -> np.ndarray:
    """Normalised ``N(centre, sigma0²) ⊙ H`` on the grid.

    Args:
        grid: The grid.
        centre: World ``(x, y)`` of the last sighting.
        sigma0: Standard deviation of the sighting, in world units.
        hmap: Hospitability map; the Gaussian is multiplied by it.

    Raises:
        HmapsearchError: centre off the map or ``sigma0 <= 0``; ZeroMassError if the Gaussian
            has no mass on hospitable cells.
    """
    grid.cell_of(*centre)  # raises when off the map
    if isinstance(sigma0, bool) or not (isinstance(sigma0, (int, float)) and finite(sigma0)
                                        and sigma0 > 0):
        raise HmapsearchError(f"sigma0 must be a finite number > 0, got {sigma0!r}")
    x, y = grid.centres()
    r2 = (x - centre[0]) ** 2 + (y - centre[1]) ** 2
    two_var = 2.0 * sigma0 * sigma0
    with np.errstate(under="ignore", over="ignore"):  # far tails round to zero, as they
        # should; a sigma0 so small that its square is 0 divides twice (0 / 0 would be NaN)
        p = np.exp(-r2 / two_var) if two_var > 0 else np.exp(-(r2 / sigma0 / sigma0) / 2.0)
        if hmap is not None:
            p = p * as_array(hmap, grid.shape)
        s = p.sum()
        if s > 0:
            p = p / s
    if not s > 0:
        raise ZeroMassError(
            f"the initial density at {centre!r} with sigma0={sigma0!r} has no mass on "
            "hospitable cells: the last sighting is too far from any cell with H > 0"
        )
    return p
