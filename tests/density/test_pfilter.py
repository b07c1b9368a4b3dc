"""The particle filter's parts, each on a cloud small enough to work out by hand."""

import numpy as np
import pytest

from hmapsearch import HospitabilityMap
from hmapsearch import target as tgt
from hmapsearch.density import ParticleDensity, ParticleModel, gaussian_initial
from hmapsearch.density import particles as pt
from hmapsearch.density import pfilter as pf
from hmapsearch.errors import HmapsearchError

W4 = np.array([0.1, 0.2, 0.3, 0.4])


def indices(fn, weights, m, *args):
    idx = np.full(m, -1, dtype=np.int64)
    fn(weights, *args, idx)
    return idx.tolist()


# ---------------------------------------------------------------------------- ESS test
def test_ess_of_four_weights():
    # (Σw)² / Σw² = 1 / (0.01 + 0.04 + 0.09 + 0.16) = 1 / 0.3
    assert pf.ess(W4) == pytest.approx(10 / 3, rel=1e-14)
    assert pf.ess(3.0 * W4) == pytest.approx(10 / 3, rel=1e-14)  # scale-free
    assert pf.ess(np.zeros(4)) == 0.0
    assert pf.below_ess(W4, 0.85)  # 3.33 < 3.4
    assert not pf.below_ess(W4, 0.8)  # 3.33 >= 3.2
    assert pf.below_ess(np.zeros(4), 0.01)  # no weight left: resample


# ---------------------------------------------------------------------------- resamplers
def test_systematic_indices_by_hand():
    # cumulative weight 0.1, 0.3, 0.6, 1.0; with u = 0.5 the copies sit at 0.125, 0.375,
    # 0.625, 0.875 -> particles 1, 2, 3, 3
    assert indices(pf.systematic, W4, 4, 0.5) == [1, 2, 3, 3]
    # u = 0: at 0, 0.25, 0.5, 0.75 -> 0, 1, 2, 3
    assert indices(pf.systematic, W4, 4, 0.0) == [0, 1, 2, 3]
    # unnormalised weights give the same copies
    assert indices(pf.systematic, 10.0 * W4, 4, 0.5) == [1, 2, 3, 3]
    # ten copies at 0.05, 0.15, ..., 0.95: exactly 10 w_i copies of particle i
    assert indices(pf.systematic, W4, 10, 0.5) == [0, 1, 1, 2, 2, 2, 3, 3, 3, 3]
    # particles of weight 0 are never copied: at 0.2498, 0.4998, 0.7498, 0.9998 of 0, .5, .5, 1
    assert indices(pf.systematic, np.array([0.0, 0.5, 0.0, 0.5]), 4, 0.999) == [1, 1, 3, 3]


def test_stratified_indices_by_hand():
    u = np.random.default_rng(3).random(4)  # the draws the resampler makes, in order
    t = (np.arange(4) + u) / 4  # one copy in each quarter of the cumulative weight
    expect = np.searchsorted(np.cumsum(W4), t).tolist()
    assert indices(pf.stratified, W4, 4, np.random.default_rng(3)) == expect
    # each copy lies in its own quarter: particle 3 (0.6 .. 1) gets the last one, particle 0
    # (0 .. 0.1) at most the first
    got = indices(pf.stratified, W4, 4, np.random.default_rng(3))
    assert got[3] == 3 and got == sorted(got)


def test_multinomial_indices_by_hand_and_on_average():
    u = np.sort(np.random.default_rng(4).random(4))
    expect = np.searchsorted(np.cumsum(W4), u).tolist()
    assert indices(pf.multinomial, W4, 4, np.random.default_rng(4)) == expect
    counts = np.bincount(indices(pf.multinomial, W4, 100_000, np.random.default_rng(5)),
                         minlength=4)
    np.testing.assert_allclose(counts / 100_000, W4, atol=0.005)  # binomial sd <= 0.0016


@pytest.mark.parametrize("kind", [pf.SYSTEMATIC, pf.STRATIFIED, pf.MULTINOMIAL])
def test_every_resampler_copies_in_proportion_to_the_weights(kind):
    g = np.random.default_rng(6)
    w = g.random(50) ** 3
    w[::7] = 0.0
    counts = np.zeros(50)
    for _ in range(400):
        idx = np.empty(50, dtype=np.int64)
        pf.draw_indices(kind, w, g, idx)
        counts += np.bincount(idx, minlength=50)
    assert counts[w == 0].sum() == 0
    np.testing.assert_allclose(counts / counts.sum(), w / w.sum(), atol=0.004)


# ---------------------------------------------------------------------------- regularisers
def row_at(x, y, speed=0.1):
    row = np.zeros(pt.N_PSTATE)
    row[tgt.X], row[tgt.Y], row[pt.SPEED] = x, y, speed
    return row


def test_jitter_moves_by_the_drawn_offsets_onto_any_hospitable_cell():
    w = np.ones((6, 6))
    row = row_at(2.9, 3.05)
    u = np.random.default_rng(7).random(2)
    pf.jitter(row, w, 0.4, 0.0, 0.05, 0.15, np.random.default_rng(7))
    np.testing.assert_allclose(row[:2], [2.9 + 0.4 * (2 * u[0] - 1), 3.05 + 0.4 * (2 * u[1] - 1)])
    # from near a corner, many draws leave the cell (onto cells a look may have cleared)
    g = np.random.default_rng(8)
    cells = set()
    for _ in range(200):
        r = row_at(2.9, 3.05)
        pf.jitter(r, w, 0.4, 0.0, 0.05, 0.15, g)
        cells.add((int(r[tgt.Y]), int(r[tgt.X])))
    assert len(cells) == 4
    # never onto H = 0
    w0 = w.copy()
    w0[:, 3] = 0.0
    for _ in range(200):
        r = row_at(2.9, 3.05)
        pf.jitter(r, w0, 0.4, 0.0, 0.05, 0.15, g)
        assert int(r[tgt.X]) != 3


def test_cell_jitter_never_leaves_the_copys_cell():
    g = np.random.default_rng(9)
    moved = 0
    for _ in range(500):
        r = row_at(2.9, 3.05)
        pf.jitter_in_cell(r, 0.4, 0.0, 0.05, 0.15, g)
        assert (int(r[tgt.X]), int(r[tgt.Y])) == (2, 3)
        moved += r[tgt.X] != 2.9
    assert 100 < moved < 500  # a move inside the cell is taken, one out of it is not
    # the drawn offsets, taken when they stay inside
    u = np.random.default_rng(10).random(2)
    r = row_at(2.5, 3.5)
    pf.jitter_in_cell(r, 0.4, 0.0, 0.05, 0.15, np.random.default_rng(10))
    np.testing.assert_allclose(r[:2], [2.5 + 0.4 * (2 * u[0] - 1), 3.5 + 0.4 * (2 * u[1] - 1)])


def test_speed_jitter_stays_in_the_prior():
    g = np.random.default_rng(11)
    for _ in range(200):
        r = row_at(1.5, 1.5, speed=0.149)
        pf.jitter_speed(r, 0.01, 0.05, 0.15, g)
        assert 0.139 <= r[pt.SPEED] <= 0.15
    r = row_at(1.5, 1.5, speed=0.1)
    pf.jitter_speed(r, 0.0, 0.05, 0.15, g)
    assert r[pt.SPEED] == 0.1


# ---------------------------------------------------------------------------- composed
def four_particles(**kw):
    """Four particles at the centres of four cells of an open 4 x 4 map, weights as given."""
    h = HospitabilityMap(values=np.ones((4, 4)))
    model = ParticleModel(particles=4, speed=(0.1, 0.1), jitter=0.0, speed_jitter=0.0, **kw)
    d = ParticleDensity.start(model, h, gaussian_initial(h.grid, (2.0, 2.0), 1.0, h),
                              np.random.default_rng(0))
    for i in range(4):
        d.state[i, tgt.X], d.state[i, tgt.Y] = i + 0.5, 0.5  # cell (0, i)
        d.state[i, pt.SPEED] = 0.1 + i  # a label
    return d


def test_resample_copies_the_systematic_parents():
    d = four_particles()
    d.weights[:] = W4
    u = np.random.default_rng(16).random()  # the resampler's one draw
    assert 0.4 < u < 0.6  # so the copies sit at (u + i) / 4: particles 1, 2, 3, 3 as above
    pt.resample(d.state, d.weights, d.scratch, d.w, d.params, np.random.default_rng(16))
    np.testing.assert_array_equal(d.state[:, pt.SPEED], [1.1, 2.1, 3.1, 3.1])
    np.testing.assert_array_equal(d.weights, np.full(4, 0.25))


def test_update_looks_normalises_tests_ess_and_resamples():
    d = four_particles(ess=0.8)
    # a look at particle 0's cell with Pd = 1: weights 0, 1/3, 1/3, 1/3; ESS = 3 < 0.8 * 4
    u = np.random.default_rng(18).random()
    assert 0.25 < u < 0.5  # copies at (u + i) / 4 of 0, 1/3, 2/3, 1: particles 1, 2, 2, 3
    out = pt.update(d.state, d.weights, d.counters, np.array([[0, 0]]), 1, 1.0, d.mark,
                    d.scratch, d.cdf, d.w, d.dirs, d.params, np.random.default_rng(18))
    assert out == pt.RESAMPLED and d.resamples == 1 and d.reseeds == 0
    np.testing.assert_array_equal(d.state[:, pt.SPEED], [1.1, 2.1, 2.1, 3.1])
    # ESS 3 >= 0.7 * 4: normalised only
    d = four_particles(ess=0.7)
    out = d.look(np.array([[0, 0]]), 1.0, np.random.default_rng(13))
    assert out == pt.KEPT and d.resamples == 0
    np.testing.assert_allclose(d.weights, [0, 1 / 3, 1 / 3, 1 / 3])


def test_the_reseed_policy():
    assert pt.reseed_due(0.001, 1.0, 1e-3)  # at most the share: re-seed
    assert not pt.reseed_due(0.0011, 1.0, 1e-3)
    assert pt.reseed_due(0.0, 0.0, 0.0)  # nothing left at all
    assert pt.reseed_due(0.2, 0.5, 0.5)  # the share of the weight before the look
    assert not pt.reseed_due(0.3, 0.5, 0.5)


def test_the_resampler_and_regulariser_keys():
    p = ParticleModel(resampler="multinomial", regulariser="cell").params()
    assert (p[pt.P_RESAMPLER], p[pt.P_REGULARISER]) == (pf.MULTINOMIAL, pf.CELL)
    p = ParticleModel().params()
    assert (p[pt.P_RESAMPLER], p[pt.P_REGULARISER]) == (pf.SYSTEMATIC, pf.JITTER)
    with pytest.raises(HmapsearchError, match=r"density.resampler must be one of systematic, "
                                               r"stratified, multinomial; got 'residual'"):
        ParticleModel(resampler="residual")
    with pytest.raises(HmapsearchError, match=r"density.regulariser must be one of jitter, "
                                               r"cell; got 'none'"):
        ParticleModel(regulariser="none")
