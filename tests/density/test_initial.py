"""The initial density of a sighting whose sigma0 is tiny."""

from __future__ import annotations

import warnings

import numpy as np

from hmapsearch import cross
from hmapsearch.density import gaussian_initial


def test_a_sigma0_whose_square_underflows_puts_all_mass_on_the_sighted_cell():
    h = cross(11, width=1)
    centre = h.roads.junction
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no divide-by-zero or invalid-value warning
        p = gaussian_initial(h.grid, centre, 1e-300, h)
    assert np.isfinite(p).all() and p.sum() == 1.0
    assert p[h.grid.cell_of(*centre)] == 1.0
