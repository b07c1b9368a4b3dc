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


def _deterministic_per_seed(walk, steps):
    h = three_roads(56, 4)
    a, b, c = walk(h, 3, steps), walk(h, 3, steps), walk(h, 4, steps)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_target_start_is_random_and_deterministic_per_seed():
    _deterministic_per_seed(drive, 10)


def test_directions_default_to_sixteen():
    d = tgt.directions(None)
    assert d.size == 16 and math.isclose(d[1], math.radians(22.5))


# ---------------------------------------------------------------------------- random heading
def wander(h, seed, steps=3000, speed=0.1, half=1.0):
    """A random-heading target started at the map's junction (or centre)."""
    values = h.values
    if h.roads is not None:
        (jx, jy), box = h.roads.junction, True
        half = max(h.roads.width, 1.0) / 2
    else:
        jx, jy, box = values.shape[1] / 2, values.shape[0] / 2, False
    rng = np.random.default_rng(seed)
    dirs = tgt.directions(None)
    state = np.zeros(tgt.N_STATE)
    tgt.target_start(state, values, dirs, jx, jy, half, box, speed, rng, tgt.RANDOM_HEADING)
    out = [state.copy()]
    for _ in range(steps):
        tgt.target_step(state, values, dirs, jx, jy, 0.0, False, speed, rng, tgt.RANDOM_HEADING)
        out.append(state.copy())
    return np.array(out)


def blotchy_map():
    from hmapsearch.hmap import HospitabilityMap

    v = (np.random.default_rng(7).random((30, 30)) > 0.35).astype(float)
    v[15, 15] = 1.0
    return HospitabilityMap(values=v)


@pytest.mark.parametrize("make", [lambda: cross(41, 1), lambda: three_roads(56, 1),
                                  lambda: three_roads(56, 4), blotchy_map])
def test_random_heading_target_never_leaves_h_and_keeps_its_speed(make):
    h = make()
    for seed in range(4):
        tr = wander(h, seed, speed=0.3 if h.roads is None else 0.1)
        rows, cols = tr[:, 1].astype(int), tr[:, 0].astype(int)
        assert (h.values[rows, cols] > 0).all()
        step = np.hypot(np.diff(tr[:, 0]), np.diff(tr[:, 1]))
        assert np.allclose(step, 0.3 if h.roads is None else 0.1, atol=1e-12)
        np.testing.assert_allclose(tr[:, tgt.COS], np.cos(tr[:, tgt.THETA]), atol=1e-15)
        np.testing.assert_allclose(tr[:, tgt.SIN], np.sin(tr[:, tgt.THETA]), atol=1e-15)
        turns = np.count_nonzero(np.diff(tr[:, tgt.THETA]))
        assert turns > 10  # it bounces off the road edges, with new headings


def test_random_heading_start_headings_are_uniform():
    from scipy.stats import kstest

    h = np.ones((20, 20))
    rng = np.random.default_rng(11)
    state = np.zeros(tgt.N_STATE)
    theta = np.empty(4000)
    for i in range(theta.size):
        tgt.target_start(state, h, tgt.directions(None), 10.0, 10.0, 2.0, False, 0.1, rng,
                         tgt.RANDOM_HEADING)
        theta[i] = state[tgt.THETA]
    assert kstest(theta / (2 * np.pi), "uniform").pvalue > 0.01


def test_random_heading_new_heading_is_uniform_over_the_open_ones():
    from scipy.stats import kstest

    h = np.ones((20, 20))
    h[:, :10] = 0.0  # a wall at x = 10; the target stands 0.05 to its right, heading into it
    rng = np.random.default_rng(12)
    state = np.zeros(tgt.N_STATE)
    theta = np.empty(4000)
    for i in range(theta.size):
        state[tgt.X], state[tgt.Y] = 10.05, 10.5
        tgt.set_heading(state, np.pi)
        tgt.heading_step(state, h, 0.1, rng)
        theta[i] = (state[tgt.THETA] + np.pi) % (2 * np.pi) - np.pi
    # open: 10.05 + 0.1 cos(theta) >= 10, i.e. |theta| <= 2 pi / 3
    assert np.abs(theta).max() <= 2 * np.pi / 3
    assert kstest((theta + 2 * np.pi / 3) / (4 * np.pi / 3), "uniform").pvalue > 0.01


def test_random_heading_is_deterministic_per_seed():
    _deterministic_per_seed(wander, 200)


def test_road_is_the_default_motion():
    h = three_roads(56, 1)
    dirs = tgt.directions(h.roads.angles)
    jx, jy = h.roads.junction
    paths = []
    for motion in ((), (tgt.ROAD,)):
        rng = np.random.default_rng(5)
        s = np.zeros(tgt.N_STATE)
        tgt.target_start(s, h.values, dirs, jx, jy, 0.5, True, 0.1, rng, *motion)
        path = [s.copy()]
        for _ in range(500):
            tgt.target_step(s, h.values, dirs, jx, jy, 1.0, True, 0.1, rng, *motion)
            path.append(s.copy())
        paths.append(np.array(path))
    np.testing.assert_array_equal(*paths)


def test_motion_names():
    from hmapsearch.config.sections import TARGET_MOTIONS, TargetConfig
    from hmapsearch.errors import HmapsearchError

    assert TARGET_MOTIONS == tgt.MOTIONS
    assert [tgt.motion_code(m) for m in tgt.MOTIONS] == [tgt.ROAD, tgt.RANDOM_HEADING]
    assert TargetConfig().motion == "road"
    from hmapsearch.config.scenario import Scenario

    road, walk = Scenario(), Scenario().override({"target.motion": "random-heading"})
    assert "motion" not in road.to_dict()["target"]  # digests of scenarios before the key stay
    assert walk.to_dict()["target"]["motion"] == "random-heading"
    assert road.digest() != walk.digest()
    with pytest.raises(HmapsearchError, match=r"target.motion must be one of road, "
                                              r"random-heading; got 'walk'"):
        TargetConfig(motion="walk")
    with pytest.raises(HmapsearchError, match=r"target.motion must be one of"):
        tgt.motion_code("walk")


def test_a_direction_table_drives_the_same_target():
    h = three_roads(56, 1)
    jx, jy = h.roads.junction
    angles = tgt.directions(h.roads.angles)
    table = tgt.direction_table(angles)
    assert table.shape == (6, 3)
    np.testing.assert_array_equal(table[:, 0], angles)
    paths = []
    for dirs in (angles, table):
        rng = np.random.default_rng(21)
        s = np.zeros(tgt.N_STATE)
        tgt.target_start(s, h.values, dirs, jx, jy, 0.5, True, 0.1, rng)
        path = [s.copy()]
        for _ in range(2000):
            tgt.target_step(s, h.values, dirs, jx, jy, 1.0, True, 0.1, rng)
            path.append(s.copy())
        paths.append(np.array(path))
    np.testing.assert_array_equal(*paths)
    assert len(set(np.round(paths[0][:, tgt.THETA], 9))) > 2  # it turned on the way


# ---------------------------------------------------------------- the road driver, pinned
def _py_on(h, x, y):
    ny, nx = h.shape
    return 0.0 <= x < nx and 0.0 <= y < ny and h[int(y), int(x)] > 0.0


def _py_pick(h, x, y, dirs, speed, exclude, rng):
    def admissible(t):
        c, s = math.cos(t), math.sin(t)
        return all(_py_on(h, x + d * c, y + d * s) for d in (speed, 1.0, 0.5))

    def same(a, b):
        d = (a - b) % (2 * math.pi)
        return d < 1e-6 or d > 2 * math.pi - 1e-6

    tiers = ([t for t in dirs if admissible(t) and not (exclude == exclude and same(t, exclude))],
             [t for t in dirs if admissible(t)],
             [t for t in dirs if _py_on(h, x + speed * math.cos(t), y + speed * math.sin(t))])
    for ok in tiers:
        if ok:
            return ok[rng.integers(0, len(ok))]
    return math.nan


def _py_drive(h, seed, speed, steps):
    """The road driver's rules in plain Python, as they were before the kernels were reworked
    for particles (same generator calls, in the same order)."""
    values, dirs = h.values, list(tgt.directions(h.roads.angles))
    (jx, jy), half = h.roads.junction, max(h.roads.width, 1.0) / 2
    rng = np.random.default_rng(seed)
    x, y = jx, jy
    for _ in range(10000):
        u, v = rng.random() * 2 - 1, rng.random() * 2 - 1
        if _py_on(values, jx + u * half, jy + v * half):
            x, y = jx + u * half, jy + v * half
            break
    th = _py_pick(values, x, y, dirs, speed, math.nan, rng)
    out = [(x, y, th)]
    for _ in range(steps):
        if th == th:
            c, s = math.cos(th), math.sin(th)
            nx_, ny_ = x + speed * c, y + speed * s
            if not _py_on(values, nx_, ny_):
                th = _py_pick(values, x, y, dirs, speed, math.nan, rng)
                c, s = math.cos(th), math.sin(th)
                nx_, ny_ = x + speed * c, y + speed * s
                if th != th or not _py_on(values, nx_, ny_):
                    nx_, ny_ = x, y
            prev, along = (jx - x) * c + (jy - y) * s, (jx - nx_) * c + (jy - ny_) * s
            if prev > 0 and along <= 0 and abs(-(jx - nx_) * s + (jy - ny_) * c) <= half + 0.5:
                new = _py_pick(values, nx_, ny_, dirs, speed, math.atan2(-s, -c), rng)
                th = new if new == new else th
            x, y = nx_, ny_
        out.append((x, y, th))
    return np.array(out)


@pytest.mark.parametrize("make", [lambda: cross(41, 1), lambda: three_roads(56, 1)])
@pytest.mark.parametrize("speed", [0.1, 0.35, 0.6, 1.0])
def test_road_driver_follows_its_rules_draw_for_draw(make, speed):
    h = make()
    for seed in range(6):
        np.testing.assert_array_equal(drive(h, seed, 1500, speed)[:, :3],
                                      _py_drive(h, seed, speed, 1500))
