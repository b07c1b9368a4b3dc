import numpy as np
import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.grid import Grid
from hmapsearch.vehicle import (
    HEADING_STEPS,
    VehicleStart,
    admissible_turns,
    corner_starts,
    footprint_bounds,
    next_cell,
)


def test_seven_moves_never_straight_back():
    g = Grid.square(9)
    for heading in range(8):
        turns = admissible_turns(4, 4, heading, g)
        assert sorted(turns) == [-3, -2, -1, 0, 1, 2, 3]
        cells = {next_cell(4, 4, heading, t, 9, 9)[:2] for t in turns}
        back = (4 - HEADING_STEPS[heading, 0], 4 - HEADING_STEPS[heading, 1])
        assert len(cells) == 7 and back not in cells
        # every move is one cell, diagonal or straight
        assert all(max(abs(r - 4), abs(c - 4)) == 1 for r, c in cells)


def test_moves_off_the_map_are_not_admissible():
    g = Grid.square(5)
    # at the lower-left corner heading south-west: only the moves that stay on the map
    turns = admissible_turns(0, 0, 5, g)
    for t in turns:
        r, c, _, ok = next_cell(0, 0, 5, t, 5, 5)
        assert ok and 0 <= r < 5 and 0 <= c < 5
    assert len(turns) == 2  # north-west is off, south... only N (+3) and E (-3) remain


def test_corner_starts_head_to_the_centre():
    g = Grid.square(56)
    starts = corner_starts(g, 4)
    assert [(s.row, s.col) for s in starts] == [(0, 0), (0, 55), (55, 55), (55, 0)]
    assert [s.heading for s in starts] == [1, 3, 5, 7]


def test_footprint_is_clipped():
    assert footprint_bounds(0, 0, 3, 10, 10) == (0, 2, 0, 2)
    assert footprint_bounds(5, 5, 1, 10, 10) == (5, 6, 5, 6)


def test_start_off_the_map_is_named():
    with pytest.raises(HmapsearchError, match=r"start \(row 9, col 2\) lies off the 5 x 5 map"):
        VehicleStart(row=9, col=2, heading=0).check(Grid.square(5))


def test_heading_steps_are_the_eight_compass_directions():
    ang = np.degrees(np.arctan2(HEADING_STEPS[:, 0], HEADING_STEPS[:, 1])) % 360
    np.testing.assert_allclose(ang, np.arange(8) * 45.0)
