"""The initial density of a sighting whose sigma0 is tiny, and sigma0s that are no number."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from hmapsearch import cross
from hmapsearch.density import gaussian_initial
from hmapsearch.errors import HmapsearchError


def test_a_sigma0_whose_square_underflows_puts_all_mass_on_the_sighted_cell():
    h = cross(11, width=1)
    centre = h.roads.junction
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no divide-by-zero or invalid-value warning
        p = gaussian_initial(h.grid, centre, 1e-300, h)
    assert np.isfinite(p).all() and p.sum() == 1.0
    assert p[h.grid.cell_of(*centre)] == 1.0


@pytest.mark.parametrize("sigma0", [10**400, True, float("inf"), 0, "1"])
def test_a_sigma0_that_is_no_finite_positive_number_is_one_line(sigma0):
    """An integer past a float's range was Python's OverflowError; True was taken as 1."""
    h = cross(11, width=1)
    with pytest.raises(HmapsearchError, match=r"^sigma0 must be a finite number > 0, got "):
        gaussian_initial(h.grid, h.roads.junction, sigma0, h)
