import math

import numpy as np
import pytest

from hmapsearch.field.flight import (
    FLYABLE,
    Flight,
    bisector,
    fillet_curve,
    fixed_wing_turn,
    move_seconds,
    tightest_radius,
    turn_angles,
    turn_radius,
    waypoints_xy,
)


def test_turn_radius_of_a_coordinated_turn():
    # 20 m/s at 30 deg: 400 / (9.80665 tan 30) = 400 / 5.6619 = 70.65 m
    assert turn_radius(20.0, 30.0) == pytest.approx(70.648, abs=1e-3)
    assert turn_radius(20.0, 45.0) == pytest.approx(400 / 9.80665)


def _flight(cells, heads, radius, size=100.0, speed=20.0):
    secs = [0.0]
    for i in range(1, len(cells)):
        secs.append(secs[-1] + move_seconds(tuple(cells[i - 1]), heads[i - 1], tuple(cells[i]),
                                            heads[i], size, speed, radius))
    secs = np.array(secs)
    return Flight(cells=np.array(cells), heads=np.array(heads), seconds=secs,
                  steps=np.floor(secs / (size / speed) + 0.5).astype(int), size=size,
                  speed=speed, radius=radius)


# east along row 5, a turn north (90 deg), then north-east (45 deg), then east (45 deg)
CELLS = [(5, 5), (5, 6), (5, 7), (6, 7), (7, 7), (8, 8), (8, 9)]
HEADS = [0, 0, 0, 2, 2, 1, 0]


def test_move_times_straight_diagonal_and_a_turn_the_cell_cannot_hold():
    r = turn_radius(20.0, 30.0)
    f = _flight(CELLS, HEADS, r)
    dt = np.diff(f.seconds)
    assert dt[0] == pytest.approx(5.0) and dt[1] == pytest.approx(5.0)  # 100 m at 20 m/s
    assert dt[2] > 4 * 5.0  # 90 deg within 100 m at r = 71 m: a loop of more than 400 m
    m = _flight(CELLS, HEADS, 0.0)  # a multirotor turns on the spot
    np.testing.assert_allclose(np.diff(m.seconds), [5, 5, 5, 5, 5 * math.sqrt(2), 5])


def test_fixed_wing_waypoints_are_flyable_at_the_radius_and_cover_the_cells():
    r = turn_radius(20.0, 30.0)
    f = _flight(CELLS, HEADS, r)
    w = waypoints_xy(f)
    assert tightest_radius(w[:, :2]) == pytest.approx(r, rel=1e-9)
    assert np.all(turn_angles(w[:, :2]) <= math.pi / 4 + 1e-9)
    assert np.all(np.diff(w[:, 2]) >= 0)  # their times run forward
    # the curve an aircraft flies along them at r passes through every planned cell's centre
    curve = fillet_curve(w[:, :2], r, 1.0)
    centres = (np.array(CELLS)[:, ::-1] + 0.5) * 100.0
    d = np.hypot(curve[:, None, 0] - centres[None, :, 0], curve[:, None, 1] - centres[None, :, 1])
    assert d.min(axis=0).max() < 1.0
    # and it is as long as the Dubins moves (their times at 20 m/s)
    assert np.hypot(*np.diff(curve, axis=0).T).sum() == pytest.approx(20.0 * f.seconds[-1],
                                                                      rel=2e-3)


def test_multirotor_waypoints_are_the_turns():
    w = waypoints_xy(_flight(CELLS, HEADS, 0.0))
    cells = [(int(y // 100), int(x // 100)) for x, y, _ in w]
    assert cells == [(5, 5), (5, 7), (7, 7), (8, 8), (8, 9)]
    # its tightest pair of legs: 200 m from the 90 deg corner to the 45 deg one, whose tangent
    # points need R (tan 45 + tan 22.5) = 200 m
    assert tightest_radius(w[:, :2]) == pytest.approx(200 / (1 + math.tan(math.pi / 8)))


def test_tightest_radius_of_a_right_angle():
    # legs of 100 m with a 90 deg turn in the middle: the tangent points r tan 45 = r from the
    # corner fit on the 100 m legs up to r = 100 m
    xy = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    assert tightest_radius(xy) == pytest.approx(100.0)
    assert math.isinf(tightest_radius(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])))


def _ask(cells, heads, psi, want):
    r = turn_radius(20.0, 30.0)  # 70.6 m over 100 m cells
    return fixed_wing_turn(want, cells, heads, psi, 100.0, r, (50, 50))


def test_a_fixed_wing_turns_through_the_bisector_and_makes_only_flyable_moves():
    # from a diagonal to a straight move (45 deg): on the grid headings a sideways step,
    # flown as a loop 5.4 times the move; through the bisector (22.5 deg at the cell) an arc
    cells, heads = [(0, 0), (1, 1)], [1, 1]
    assert move_seconds((1, 1), 1, (1, 2), 0, 100.0, 20.0, turn_radius(20.0, 30.0)) > 5 * 5.0
    mv = _ask(cells, heads, [math.pi / 4, math.pi / 4], -1)
    assert (mv.turn, mv.cell, mv.head) == (-1, (1, 2), 0)
    assert mv.psi == pytest.approx(math.pi / 8)
    assert mv.ahead <= FLYABLE * 100.0 and mv.back <= FLYABLE * 100.0 * math.sqrt(2)
    # a 90 deg turn between 100 m cells cannot be made: the nearest flyable turn, 45 deg
    cells, heads = [(5, 4), (5, 5)], [0, 0]
    assert _ask(cells, heads, [0.0, 0.0], 2).turn == 1
    assert _ask(cells, heads, [0.0, 0.0], -3).turn == -1
    # after a turn right (flown through 22.5 deg), a turn back left is an S in one cell: a
    # loop; the nearest flyable is straight on
    cells, heads = [(0, 0), (1, 1), (1, 2)], [1, 1, 0]
    mv = _ask(cells, heads, [math.pi / 4, math.pi / 8, 0.0], 1)
    assert mv.turn == 0 and mv.psi == pytest.approx(0.0)
    # at the map's edge (row 49, flying north) with no flyable move on the map: the shortest
    edge = fixed_wing_turn(0, [(48, 10), (49, 10)], [2, 2], [math.pi / 2] * 2, 100.0,
                           turn_radius(20.0, 30.0), (50, 50))
    assert edge.turn in (-3, 3, -2, 2) and 0 <= edge.cell[0] < 50
    assert edge.back is None and edge.psi == pytest.approx(math.pi / 2)  # its time stands


def test_bisector():
    assert bisector(0.0, math.pi / 2) == pytest.approx(math.pi / 4)
    assert bisector(7 * math.pi / 4, math.pi / 4) == pytest.approx(2 * math.pi)
    assert bisector(0.0, math.pi) == 0.0  # a U-turn keeps the heading in
