import math

import numpy as np
import pytest

from hmapsearch.field.dubins import WORDS, advance, candidates, shortest

PI = math.pi


@pytest.mark.parametrize(("goal", "length", "word"), [
    ((5.0, 0.0, 0.0), 5.0, None),  # straight on: one straight segment
    ((1.0, 1.0, PI / 2), PI / 2, None),  # a quarter circle to the left
    ((1.0, -1.0, -PI / 2), PI / 2, None),  # and to the right
    ((0.0, 2.0, PI), PI, None),  # a half circle: the U-turn
    # a quarter left to (1, 1) facing north, 2 straight to (1, 3), a quarter left to (0, 4)
    ((0.0, 4.0, PI), PI + 2.0, "LSL"),
    ((0.0, -4.0, -PI), PI + 2.0, "RSR"),  # its mirror image
    # a quarter left to (1, 1), 2 straight to (1, 3), a quarter right to (2, 4) facing east
    ((2.0, 4.0, 0.0), PI + 2.0, "LSR"),
    ((2.0, -4.0, 0.0), PI + 2.0, "RSL"),
])
def test_hand_worked_paths_at_unit_radius(goal, length, word):
    p = shortest((0.0, 0.0, 0.0), goal, 1.0)
    assert p.length == pytest.approx(length, abs=1e-9)
    if word is not None:
        assert p.word == word
    np.testing.assert_allclose(p.pose_at(p.length)[:2], goal[:2], atol=1e-9)


def test_a_close_goal_facing_back_takes_three_arcs():
    # 1 r ahead, facing back. LRL: the first circle's centre C1 = (0, 1), the last's
    # C3 = (1, -1), |C1 C3| = √5; the middle circle touches both (|C1 C2| = |C2 C3| = 2), so
    # the angle C1 C2 C3 has cos = (4 + 4 - 5) / 8 = 3/8 and the middle arc turns
    # 2π - acos(3/8); no CSC word is shorter (RLR is its mirror image, as long)
    p = shortest((0.0, 0.0, 0.0), (1.0, 0.0, PI), 1.0)
    csc = [c for c in candidates((0.0, 0.0, 0.0), (1.0, 0.0, PI), 1.0) if "S" in c.word]
    assert p.word == "LRL"
    assert p.lengths[1] == pytest.approx(2 * PI - math.acos(3 / 8), abs=1e-9)
    assert p.length < min(c.length for c in csc)


def test_scaled_radius_scales_the_length():
    a = shortest((0.0, 0.0, 0.3), (3.0, 1.0, 2.0), 1.0)
    b = shortest((0.0, 0.0, 0.3), (300.0, 100.0, 2.0), 100.0)
    assert b.length == pytest.approx(100.0 * a.length) and a.word == b.word


def test_random_pairs_reach_the_goal_and_every_word_is_sometimes_best():
    rng = np.random.default_rng(7)
    best = set()
    for _ in range(400):
        s = (*rng.uniform(-3, 3, 2), rng.uniform(-PI, PI))
        g = (*rng.uniform(-3, 3, 2), rng.uniform(-PI, PI))
        c = candidates(s, g, 1.0)
        assert c and c[0].length >= math.hypot(g[0] - s[0], g[1] - s[1]) - 1e-9
        x, y, th = c[0].pose_at(c[0].length)
        assert math.hypot(x - g[0], y - g[1]) < 1e-6
        assert abs((th - g[2] + PI) % (2 * PI) - PI) < 1e-6
        best.add(c[0].word)
    assert best == set(WORDS)


def test_advance_left_and_right_arcs():
    x, y, th = advance((0.0, 0.0, 0.0), "L", PI / 2 * 2.0, 2.0)
    assert (x, y, th) == pytest.approx((2.0, 2.0, PI / 2))
    x, y, th = advance((0.0, 0.0, 0.0), "R", PI * 2.0, 2.0)
    assert (x, y) == pytest.approx((0.0, -4.0), abs=1e-12) and th == pytest.approx(-PI)


def test_a_radius_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match="turn radius"):
        candidates((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.0)
