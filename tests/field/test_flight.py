import math

import numpy as np
import pytest

from hmapsearch.field.flight import (
    Flight,
    fillet_curve,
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
