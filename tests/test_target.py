import math

import numpy as np
import pytest

from hmapsearch import cross, three_roads
from hmapsearch import target as tgt


def drive(h, seed, steps=3000, speed=0.1):
    roads = h.roads
    dirs = tgt.directions(roads.angles)
    jx, jy = roads.junction
    half = max(roads.width, 1.0) / 2
    rng = np.random.default_rng(seed)
    state = np.zeros(tgt.N_STATE)
    tgt.target_start(state, h.values, dirs, jx, jy, half, True, speed, rng)
    out = [state.copy()]
    for _ in range(steps):
        tgt.target_step(state, h.values, dirs, jx, jy, half + 0.5, True, speed, rng)
        out.append(state.copy())
    return np.array(out)


@pytest.mark.parametrize("make", [lambda: cross(41, 1), lambda: three_roads(56, 1),
                                  lambda: three_roads(56, 4), lambda: cross(40, 4)])
def test_target_never_leaves_the_roads_and_keeps_its_speed(make):
    h = make()
    for seed in range(5):
        tr = drive(h, seed)
        rows, cols = tr[:, 1].astype(int), tr[:, 0].astype(int)
        assert (h.values[rows, cols] > 0).all()
        step = np.hypot(np.diff(tr[:, 0]), np.diff(tr[:, 1]))
        assert np.allclose(step, 0.1, atol=1e-12)  # continuous motion at v_t, never stuck
        # it starts inside the junction square
        jx, jy = h.roads.junction
        half = max(h.roads.width, 1) / 2
        assert abs(tr[0, 0] - jx) <= half and abs(tr[0, 1] - jy) <= half


def test_target_takes_road_directions_and_turns_at_ends_and_junction():
    h = three_roads(56, 1)
    arms = set(np.round(h.roads.angles, 6))
    seen_dirs = set()
    turns = 0
    for seed in range(20):
        tr = drive(h, seed, steps=1500)
        theta = np.round(np.degrees(tr[:, 2]) % 360, 6)
        seen_dirs |= set(theta)
        turns += int((np.diff(theta) != 0).sum())
    assert seen_dirs <= arms
    assert len(seen_dirs) == 6  # every arm is taken by some target
    assert turns > 20


def test_target_start_is_random_and_deterministic_per_seed():
    h = three_roads(56, 4)
    a, b, c = drive(h, 3, 10), drive(h, 3, 10), drive(h, 4, 10)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_directions_default_to_sixteen():
    d = tgt.directions(None)
    assert d.size == 16 and math.isclose(d[1], math.radians(22.5))
