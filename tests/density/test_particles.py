import math

import numpy as np
import pytest

from hmapsearch import HospitabilityMap, ZeroMassError, cross, three_roads
from hmapsearch import target as tgt
from hmapsearch.density import ParticleDensity, ParticleModel, gaussian_initial
from hmapsearch.density import particles as pt
from hmapsearch.density.cloud import initial_cdf
from hmapsearch.errors import HmapsearchError


def start(h, model=None, seed=1, centre=None, sigma0=1.0, **kw):
    if centre is None:
        centre = h.roads.junction if h.roads is not None else (h.shape[1] / 2, h.shape[0] / 2)
    p0 = gaussian_initial(h.grid, centre, sigma0, h)
    model = model or ParticleModel(**kw)
    return ParticleDensity.start(model, h, p0, np.random.default_rng(seed))


def cells_of(d):
    return d.state[:, tgt.Y].astype(int), d.state[:, tgt.X].astype(int)


def on_h(d, h):
    rows, cols = cells_of(d)
    values = h.values if isinstance(h, HospitabilityMap) else h
    return bool((values[rows, cols] > 0).all())


def open_map(n=100):
    return HospitabilityMap(values=np.ones((n, n)))


# ---------------------------------------------------------------------------- start
def test_initial_particles_follow_p0_on_hospitable_cells():
    h = three_roads(56, 4)
    d = start(h, sigma0=3.0, particles=100_000, motion="mixed", speed=(0.05, 0.25))
    p0 = gaussian_initial(h.grid, h.roads.junction, 3.0, h)
    assert on_h(d, h)
    assert np.abs(d.density() - p0).sum() < 0.06  # L1 distance of the histogram to p0
    np.testing.assert_array_equal(d.weights, np.full(100_000, 1e-5))
    speed = d.state[:, pt.SPEED]
    assert speed.min() >= 0.05 and speed.max() <= 0.25
    assert abs(speed.mean() - 0.15) < 0.002
    road = d.state[:, pt.MOTION] == tgt.ROAD
    assert road.sum() == 50_000  # road_share 0.5, exactly
    arms = np.radians(h.roads.angles)
    assert np.isin(np.round(d.state[road, tgt.THETA], 12), np.round(arms, 12)).all()
    theta = d.state[:, tgt.THETA]
    np.testing.assert_allclose(d.state[:, tgt.COS], np.cos(theta), atol=1e-15)
    np.testing.assert_allclose(d.state[:, tgt.SIN], np.sin(theta), atol=1e-15)


def test_initial_cdf_needs_mass_on_hospitable_cells():
    h = cross(30, 1)
    p0 = np.zeros(h.shape)
    p0[0, 0] = 1.0  # off the roads
    with pytest.raises(ZeroMassError, match="no mass on a cell with H > 0"):
        initial_cdf(p0, h.values)
    with pytest.raises(HmapsearchError, match="p0 must be a finite array"):
        initial_cdf(np.full(h.shape, np.nan), h.values)


# ---------------------------------------------------------------------------- motion
@pytest.mark.parametrize("motion", ["road", "random-heading", "mixed"])
def test_the_common_case_is_the_targets_own_step(motion):
    """Without turns on a binary map, the inline fast path changes nothing: one step equals
    the target's kernels run on every particle in turn, draw for draw."""
    h = three_roads(56, 1)
    d = start(h, sigma0=4.0, particles=3000, motion=motion)
    ref = d.state.copy()
    pr = d.params
    rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(60):
        pt.move_particles(d.state, d.w, d.dirs, d.params, rng_a)
        for row in ref:
            if row[pt.MOTION] == tgt.ROAD:
                tgt.road_step(row, d.w, d.dirs, pr[pt.P_JX], pr[pt.P_JY], pr[pt.P_JRAD], True,
                              row[pt.SPEED], rng_b)
            else:
                tgt.heading_step(row, d.w, row[pt.SPEED], rng_b)
        np.testing.assert_array_equal(d.state, ref)


@pytest.mark.parametrize("motion", ["road", "random-heading", "mixed"])
def test_no_particle_ever_on_h0_on_a_thin_road_map(motion):
    h = cross(56, width=1)
    d = start(h, particles=2000, motion=motion, turn_prob=0.05, speed=(0.05, 0.6), jitter=0.5)
    rng = np.random.default_rng(4)
    for k in range(400):
        d.step(rng)
        assert on_h(d, h), k
        if k % 5 == 0:  # looks, resampling with a wide jitter and re-seeds stay on the roads
            cells = np.argwhere(h.values > 0)[rng.choice(int((h.values > 0).sum()), 40)]
            d.look(cells, 0.9, rng)
            assert on_h(d, h), k
    assert d.resamples > 0


def test_no_particle_ever_on_h0_on_a_graded_map():
    g = np.random.default_rng(3).random((40, 40))
    g[g < 0.3] = 0.0
    g[20, 20] = 1.0
    h = HospitabilityMap(values=g)
    d = start(h, centre=(20.5, 20.5), particles=2000, motion="random-heading",
              speed=(0.2, 0.8), turn_prob=0.1)
    rng = np.random.default_rng(5)
    for k in range(300):
        d.step(rng)
        assert on_h(d, h), k


def test_barrier_rule_takes_a_move_with_probability_w():
    values = np.full((20, 20), 4.0)
    values[:, 10:] = 1.0  # w = 1 on the left, 0.25 on the right
    h = HospitabilityMap(values=values)
    d = start(h, centre=(5.5, 10.5), particles=40_000, motion="random-heading",
              speed=(0.1, 0.1))
    d.state[:, tgt.X] = 9.95  # all heading into the right half, 0.1 per step
    d.state[:20_000, tgt.X] = 10.05  # ... and half already inside it, moving within a cell
    d.state[:, tgt.Y] = 10.5
    for row in d.state:
        tgt.set_heading(row, 0.0)
    d.step(np.random.default_rng(6))
    crossed = d.state[20_000:, tgt.X] > 10.0
    assert abs(crossed.mean() - 0.25) < 0.015  # binomial sd 0.003
    np.testing.assert_allclose(d.state[20_000:, tgt.X][crossed], 10.05)
    np.testing.assert_allclose(d.state[20_000:, tgt.X][~crossed], 9.95)  # refused: stayed
    np.testing.assert_allclose(d.state[:20_000, tgt.X], 10.15)  # same cell: never refused


@pytest.mark.parametrize("motion", ["road", "random-heading"])
def test_mean_displacement_per_step_is_the_mean_speed(motion):
    h = open_map()
    d = start(h, particles=4000, motion=motion, speed=(0.1, 0.5))
    rng = np.random.default_rng(7)
    steps = []
    for _ in range(20):  # 10 cells at most: far from the walls
        before = d.state[:, :2].copy()
        d.step(rng)
        steps.append(np.hypot(*(d.state[:, :2] - before).T))
    steps = np.array(steps)
    np.testing.assert_allclose(steps, np.broadcast_to(d.state[:, pt.SPEED], steps.shape),
                               rtol=1e-9)
    assert abs(steps.mean() - 0.3) < 0.01  # the prior's mean; sd of the mean 0.0018


def test_random_turns_happen_at_their_rate_and_reverse_road_drivers():
    h = open_map()
    d = start(h, particles=20_000, motion="random-heading", turn_prob=0.1)
    rng = np.random.default_rng(8)
    before = d.state[:, tgt.THETA].copy()
    d.step(rng)
    assert abs(np.mean(d.state[:, tgt.THETA] != before) - 0.1) < 0.01
    road = cross(60, 1)  # drivers 10 cells out on the east arm: a turn is a reversal
    d = start(road, centre=(40.5, 30.5), particles=500, motion="road", turn_prob=1.0)
    for _ in range(3):
        before = d.state[:, tgt.THETA].copy()
        d.step(rng)
        np.testing.assert_allclose(np.abs(d.state[:, tgt.THETA] - before), math.pi)


# ---------------------------------------------------------------------------- looks
def test_a_look_removes_exactly_pd_times_the_weight_inside():
    h = three_roads(56, 4)
    d = start(h, sigma0=3.0, particles=5000)
    g = np.random.default_rng(10)
    d.weights[:] = g.random(5000)
    rows, cols = cells_of(d)
    jr, jc = int(h.roads.junction[1]), int(h.roads.junction[0])
    sensed = np.array([[jr, jc], [jr, jc + 1], [jr + 1, jc], [jr, jc]], dtype=np.int64)
    inside = np.zeros(5000, dtype=bool)
    for r, c in sensed:
        inside |= (rows == r) & (cols == c)
    assert 100 < inside.sum() < 4900
    before = d.weights.copy()
    removed = pt.look(d.state, d.weights, sensed, 4, 0.7, d.mark)
    assert removed == pytest.approx(0.7 * before[inside].sum(), rel=1e-13)
    np.testing.assert_array_equal(d.weights[~inside], before[~inside])
    np.testing.assert_allclose(d.weights[inside], 0.3 * before[inside], rtol=1e-15)
    assert d.weights.sum() + removed == pytest.approx(before.sum(), rel=1e-14)
    assert not d.mark.any()
    # Pd = 1 removes all of it, and only the first nsensed cells count
    removed = pt.look(d.state, d.weights, sensed, 1, 1.0, d.mark)
    first = (rows == jr) & (cols == jc)
    assert removed == pytest.approx(0.3 * before[first].sum(), rel=1e-13)
    assert (d.weights[first] == 0).all() and (d.weights[inside & ~first] > 0).all()


def test_update_normalises_and_resamples_below_the_ess_threshold():
    h = open_map(30)
    d = start(h, particles=1000, ess=0.5, sigma0=2.0)
    rng = np.random.default_rng(11)
    rows, cols = cells_of(d)
    cell = np.array([[rows[0], cols[0]]], dtype=np.int64)
    inside = (rows == rows[0]) & (cols == cols[0])
    assert d.look(cell, 0.5, rng) == pt.KEPT  # ESS stays above 500
    np.testing.assert_allclose(d.weights[inside], 0.5 / (1 - 0.5 * inside.mean()) / 1000)
    assert d.weights.sum() == pytest.approx(1.0, abs=1e-13)
    assert d.resamples == 0 and d.reseeds == 0
    # remove 60 % of the particles: ESS = 400 < 500
    d = start(h, particles=1000, ess=0.5, sigma0=2.0)
    order = np.argsort(d.state[:, tgt.X])
    d.weights[order[:600]] = 0.0
    assert pt.ess(d.weights) == pytest.approx(400.0)
    assert d.look(np.zeros((0, 2), np.int64), 1.0, rng) == pt.RESAMPLED
    assert d.resamples == 1
    np.testing.assert_array_equal(d.weights, np.full(1000, 1e-3))


def test_resampling_keeps_the_weighted_mean_position():
    h = open_map()
    d = start(h, particles=20_000, sigma0=8.0, jitter=0.3)
    x, y = d.state[:, tgt.X], d.state[:, tgt.Y]
    w = np.exp((x - 50.0) / 3.0)  # strongly skewed toward +x
    d.weights[:] = w / w.sum()
    mx, my = np.average(x, weights=w), np.average(y, weights=w)
    assert mx - x.mean() > 5.0  # the weighted mean is far from the plain one
    sx = math.sqrt(np.average((x - mx) ** 2, weights=w))
    parents = d.state.copy()
    pt.resample(d.state, d.weights, d.scratch, d.w, d.params, np.random.default_rng(12))
    tol = 4 * sx / math.sqrt(pt.ess(w))
    assert abs(d.state[:, tgt.X].mean() - mx) < tol
    assert abs(d.state[:, tgt.Y].mean() - my) < tol
    np.testing.assert_array_equal(d.weights, np.full(20_000, 1 / 20_000))
    # every copy lies within the jitter of a parent, with a parent's heading
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(parents[:, :2]).query(d.state[:, :2], p=np.inf)
    assert dist.max() <= 0.3
    assert np.isin(d.state[:, tgt.THETA], parents[:, tgt.THETA]).all()


def test_reseed_when_a_look_leaves_almost_no_weight():
    h = three_roads(56, 4)
    d = start(h, particles=2000, sigma0=0.3, speed=(0.1, 0.1))
    rng = np.random.default_rng(13)
    d.step(rng, 50)
    rows, cols = cells_of(d)
    occupied = np.unique(np.stack([rows, cols], axis=1), axis=0).astype(np.int64)
    assert d.look(occupied, 1.0, rng) == pt.RESEEDED  # every particle seen: no weight left
    assert d.reseeds == 1 and d.steps == 50
    assert on_h(d, h)
    assert d.weights.sum() == pytest.approx(1.0, abs=1e-12)
    # a fresh cloud is the motion model's prior at step 50: 5 cells out from the junction
    # (the look above then took its weight off the cells looked at, as any look does)
    pt.reseed(d.state, d.weights, d.counters, d.cdf, d.w, d.dirs, d.params, rng)
    assert d.reseeds == 2
    r = np.hypot(d.state[:, tgt.X] - h.roads.junction[0], d.state[:, tgt.Y] - h.roads.junction[1])
    assert 4.5 < np.median(r) < 5.5
    # the threshold: a look that leaves 40 % of the weight re-seeds below 0.5, not below 0.3
    for below, expect in ((0.5, pt.RESEEDED), (0.3, pt.KEPT)):
        d = start(h, particles=2000, sigma0=0.3, reseed_below=below)
        rows, cols = cells_of(d)
        occupied = np.unique(np.stack([rows, cols], axis=1), axis=0).astype(np.int64)
        assert d.look(occupied, 0.6, rng) == expect
        assert d.reseeds == (expect == pt.RESEEDED)


# ---------------------------------------------------------------------------- binning, prediction
def test_binned_density_sums_to_one_and_is_the_weighted_histogram():
    h = three_roads(56, 1)
    d = start(h, particles=3000, motion="mixed", turn_prob=0.02)
    rng = np.random.default_rng(14)
    for k in range(100):
        d.step(rng)
        if k % 10 == 0:
            d.look(np.array([[28, 28 + k // 10]]), 0.8, rng)
    d.weights[:] *= 3.7  # binning normalises whatever the total
    p = d.density()
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    assert (p >= 0).all() and p[h.values == 0].sum() == 0.0
    hist, _, _ = np.histogram2d(d.state[:, tgt.Y], d.state[:, tgt.X], bins=[56, 56],
                                range=[[0, 56], [0, 56]], weights=d.weights)
    np.testing.assert_allclose(p, hist / d.weights.sum(), atol=1e-15)


def test_predict_advances_a_copy_and_bins_every_step():
    h = three_roads(56, 4)
    d = start(h, particles=2000, motion="mixed", turn_prob=0.05)
    d.step(np.random.default_rng(15), 30)
    before = d.state.copy()
    out = d.predict(5, np.random.default_rng(16))
    np.testing.assert_array_equal(d.state, before)  # the cloud itself did not move
    assert out.shape == (5, 56, 56)
    np.testing.assert_allclose(out.sum(axis=(1, 2)), 1.0, atol=1e-12)
    rng = np.random.default_rng(16)
    copy = d.state.copy()
    for j in range(5):
        pt.move_particles(copy, d.w, d.dirs, d.params, rng)
        expect = np.empty((56, 56))
        pt.bin_density(copy, d.weights, expect)
        np.testing.assert_array_equal(out[j], expect)
    assert not np.array_equal(out[0], out[4])


def run_pipeline(seed):
    h = three_roads(56, 4)
    d = start(h, particles=1500, motion="mixed", turn_prob=0.02, seed=seed)
    rng = np.random.default_rng(seed + 100)
    preds = []
    for k in range(60):
        d.look(np.array([[28, 20 + k % 15], [29, 20 + k % 15]]), 0.9, rng)
        preds.append(d.predict(3, rng))
        d.step(rng)
    return d, np.array(preds)


def test_same_seed_same_result():
    a, pa = run_pipeline(1)
    b, pb = run_pipeline(1)
    c, _ = run_pipeline(2)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.counters, b.counters)
    np.testing.assert_array_equal(pa, pb)
    assert not np.array_equal(a.state, c.state)


# ---------------------------------------------------------------------------- settings
@pytest.mark.parametrize(("kw", "match"), [
    ({"motion": "drive"}, r"density.motion must be one of road, random-heading, mixed; "
                          r"got 'drive'"),
    ({"speed": (0.3, 0.1)}, r"density.speed must be \[lo, hi\] with lo <= hi, got \[0.3, 0.1\]"),
    ({"speed": (0.1, 2.0)}, r"density.speed\[1\] must be <= 1, got 2.0"),
    ({"particles": 0}, r"density.particles must be >= 1, got 0"),
    ({"ess": 1.5}, r"density.ess must be <= 1, got 1.5"),
    ({"turn_prob": -0.1}, r"density.turn_prob must be >= 0, got -0.1"),
])
def test_bad_settings_are_named(kw, match):
    with pytest.raises(HmapsearchError, match=match):
        ParticleModel(**kw)


def test_params_vector():
    m = ParticleModel(motion="mixed", speed=(0.1, 0.2), road_share=0.25, turn_prob=0.01)
    p = m.params(junction=(3.0, 4.0), jrad=2.5, roads=True)
    assert p.shape == (pt.N_PARAMS,)
    assert (p[pt.P_JX], p[pt.P_JY], p[pt.P_JRAD], p[pt.P_ROADS]) == (3.0, 4.0, 2.5, 1.0)
    assert (p[pt.P_LO], p[pt.P_HI], p[pt.P_TURN], p[pt.P_ROAD_SHARE]) == (0.1, 0.2, 0.01, 0.25)
    assert ParticleModel(motion="road").params()[pt.P_ROAD_SHARE] == 1.0
    assert ParticleModel(motion="random-heading").params()[pt.P_ROAD_SHARE] == 0.0


def test_a_look_off_the_map_is_named():
    d = start(cross(30, 1), particles=10)
    with pytest.raises(HmapsearchError, match=r"sensed cell \(row, col\) = \(3, 30\) lies off "
                                              r"the 30 x 30 map"):
        d.look(np.array([[1, 1], [3, 30]]), 1.0, np.random.default_rng(0))


# ---------------------------------------------------------------------------- honest posterior
def stationary_cloud(regulariser, n=20_000, seed=20):
    """A stationary target on an open 6 x 6 map (speed prior [0, 0]), p0 a Gaussian."""
    h = HospitabilityMap(values=np.ones((6, 6)))
    p0 = gaussian_initial(h.grid, (3.0, 3.0), 2.0, h)
    model = ParticleModel(particles=n, motion="random-heading", speed=(0.0, 0.0),
                          regulariser=regulariser, jitter=0.2, speed_jitter=0.0, ess=0.9)
    return ParticleDensity.start(model, h, p0, np.random.default_rng(seed)), p0 / p0.sum()


@pytest.mark.parametrize("pd", [0.7, 1.0])
def test_a_stationary_targets_posterior_is_exact_bayes_on_the_grid(pd):
    """40 steps of two looks each on the left four columns: exact Bayes is ``p0 · (1 - Pd)^n``
    (n the looks at the cell). With the in-cell regulariser the cloud's error is Monte Carlo
    error: the mean of 8 independent clouds is about 1 / sqrt(8) as far from exact Bayes as one
    cloud. Today's jitter is a bias: the mean stays as far (and at Pd = 1 weight sits on cells
    the looks have cleared)."""
    g = np.random.default_rng(21)
    looks = [np.stack([g.integers(0, 6, 2), g.integers(0, 4, 2)], axis=1) for _ in range(40)]
    count = np.zeros((6, 6))
    for cells in looks:
        for r, c in {tuple(x) for x in cells.tolist()}:
            count[r, c] += 1
    one, mean = {}, {}
    for reg in ("cell", "jitter"):
        ps = []
        for seed in range(8):
            d, p0 = stationary_cloud(reg, seed=30 + seed)
            rng = np.random.default_rng(40 + seed)
            for cells in looks:
                d.look(cells, pd, rng)
                d.step(rng)
            assert d.resamples > 3 and d.reseeds == 0
            ps.append(d.density())
            if reg == "cell" and pd == 1.0:  # no weight on a cell a look has cleared
                assert ps[-1][count > 0].sum() == 0.0
        exact = p0 * (1.0 - pd) ** count
        exact /= exact.sum()
        ps = np.array(ps)
        one[reg] = 0.5 * np.abs(ps - exact).sum(axis=(1, 2)).mean()
        mean[reg] = 0.5 * np.abs(ps.mean(axis=0) - exact).sum()
    assert one["cell"] < 0.04  # measured 0.02 (20 000 particles)
    assert mean["cell"] < 0.5 * one["cell"]  # measured 0.35 x: no bias left to see
    assert mean["jitter"] > 0.05 and mean["jitter"] > 0.8 * one["jitter"]  # measured 0.075 /
    # 0.10 at Pd 0.7 / 1: the bias the averaging does not remove


def line_cloud(reseed_from, n=20_000):
    """Stationary particles on a line of 4 cells (row 0 of a 2 x 4 map whose row 1 has
    H = 0), p0 uniform."""
    h = HospitabilityMap(values=np.array([[1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0]]))
    model = ParticleModel(particles=n, motion="random-heading", speed=(0.0, 0.0),
                          regulariser="cell", speed_jitter=0.0, reseed_from=reseed_from)
    return ParticleDensity.start(model, h, np.ones((2, 4)), np.random.default_rng(24))


@pytest.mark.parametrize(("pd", "expect"), [(0.9, np.array([0.1, 0.1, 1, 1]) / 2.2),
                                            (1.0, np.array([0, 0, 0.5, 0.5]))])
def test_a_reseed_on_the_looks_replays_the_logged_looks(pd, expect):
    """Cells 0 and 1 looked at on steps 0 and 1: a fresh cloud conditioned on those looks is
    exact Bayes on them; from the prior alone it is uniform."""
    for reseed_from in ("looks", "prior"):
        d = line_cloud(reseed_from)
        rng = np.random.default_rng(25)
        for cell in ([0, 0], [0, 1]):
            pt.log_looks(d.counters, np.array([cell]), 1)
            d.step(rng)
        assert d.counters[pt.C_NLOG] == 2
        if reseed_from == "looks":
            pt.reseed_on_looks(d.state, d.weights, d.counters, pd, d.mark, d.scratch, d.cdf,
                               d.w, d.dirs, d.params, rng)
        else:
            pt.reseed(d.state, d.weights, d.counters, d.cdf, d.w, d.dirs, d.params, rng)
        assert d.reseeds == 1 and d.steps == 2 and not d.mark.any()
        p = d.density()[0]
        np.testing.assert_allclose(p, expect if reseed_from == "looks" else 0.25, atol=0.015)
        if reseed_from == "looks" and pd == 1.0:
            assert p[:2].sum() == 0.0


def test_update_reseeds_on_the_looks_it_logged():
    """Every particle moved into cell 3 and that cell looked at with Pd = 1: the re-seed
    conditioned on the earlier looks (cells 0 and 1) leaves only cell 2; from the prior, cells
    0, 1 and 2."""
    for reseed_from, expect in (("looks", [0, 0, 1, 0]), ("prior", [1 / 3, 1 / 3, 1 / 3, 0])):
        d = line_cloud(reseed_from)
        rng = np.random.default_rng(26)
        for cell in ([0, 0], [0, 1]):
            assert d.look(np.array([cell]), 1.0, rng) in (pt.KEPT, pt.RESAMPLED)
            d.step(rng)
        d.state[:, tgt.X] = 3.5
        assert d.look(np.array([[0, 3]]), 1.0, rng) == pt.RESEEDED
        assert d.counters[pt.C_NLOG] == 3
        np.testing.assert_allclose(d.density()[0], expect, atol=0.015)


def test_the_log_keeps_the_last_cells_as_a_ring():
    counters = np.zeros(pt.N_COUNTERS, dtype=np.int64)
    cells = np.array([[1, 2], [3, 4]])
    for k in range(pt.LOG_CAP // 2 + 1):
        counters[pt.C_STEPS] = k
        pt.log_looks(counters, cells, 2)
    assert counters[pt.C_NLOG] == pt.LOG_CAP + 2
    log = counters[pt.LOG0:].reshape(-1, 3)
    np.testing.assert_array_equal(log[0], [pt.LOG_CAP // 2, 1, 2])  # the oldest overwritten
    np.testing.assert_array_equal(log[1], [pt.LOG_CAP // 2, 3, 4])
    np.testing.assert_array_equal(log[2], [1, 1, 2])


def test_predict_from_a_summary_of_the_cloud():
    from hmapsearch.density import pfilter as pf

    h = three_roads(56, 4)
    d = start(h, particles=4000, motion="mixed", predict_particles=500)
    d.step(np.random.default_rng(27), 30)
    d.weights[:] = np.random.default_rng(28).random(4000)
    out = d.predict(3, np.random.default_rng(29))
    rng = np.random.default_rng(29)
    idx = np.empty(500, dtype=np.int64)
    pf.systematic(d.weights, rng.random(), idx)  # 500 parents, equal weights
    copy = d.state[idx].copy()
    for j in range(3):
        pt.move_particles(copy, d.w, d.dirs, d.params, rng)
        expect = np.empty((56, 56))
        pt.bin_density(copy, np.full(500, 1 / 500), expect)
        np.testing.assert_array_equal(out[j], expect)
    np.testing.assert_allclose(out * 500, np.round(out * 500), atol=1e-9)


@pytest.mark.parametrize(("kw", "match"), [
    ({"reseed_from": "map"}, r"density.reseed_from must be one of prior, looks; got 'map'"),
    ({"predict_particles": -1}, r"density.predict_particles must be >= 0, got -1"),
])
def test_bad_filter_settings_are_named(kw, match):
    with pytest.raises(HmapsearchError, match=match):
        ParticleModel(**kw)


def zero_mass_share(n, trials=10, steps=150, **kw):
    """A walker on an open 24 x 24 map, tracked by a cloud of its own motion model; each step
    one look (Pd 0.7) at the cloud's densest cell, the trial ending at a detection. Returns
    the share of the steps still running at which the true cell had no mass."""
    h = open_map(24)
    zero = running = 0
    for t in range(trials):
        kw2 = {"motion": "random-heading", "speed": (0.1, 0.3), **kw}
        truth = start(h, seed=100 + t, particles=1, **kw2)  # the target: one draw of the model
        d = start(h, seed=200 + t, particles=n, **kw2)
        rng = np.random.default_rng(300 + t)
        for _ in range(steps):
            p = d.density()
            r, c = int(truth.state[0, tgt.Y]), int(truth.state[0, tgt.X])
            running += 1
            zero += p[r, c] == 0.0
            i, j = np.unravel_index(np.argmax(p), p.shape)
            if (r, c) == (i, j) and rng.random() < 0.7:
                break  # found
            d.look(np.array([[i, j]]), 0.7, rng)
            d.step(rng)
            truth.step(rng)
    return zero / running


def test_a_cloud_of_the_right_motion_keeps_the_true_cell_covered():
    """The mechanism of the zero-mass measurement (benchmarks/bench_posterior.py): with the
    target's own motion model, a cloud of 20 000 particles with the in-cell regulariser and
    re-seeds on the looks leaves the true cell without mass in at most 1 % of the steps
    (measured 0 of 925); 1000 particles starve (measured 12 %)."""
    assert zero_mass_share(20_000, regulariser="cell", reseed_from="looks") <= 0.01
    assert zero_mass_share(1000) > 0.05
