"""Scoring densities against true cells: coverage by a randomised PIT, the log score, the
share of zero mass on the true cell, the area of the 90 % region, the uniform reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.forecast import RELIABILITY, score, uniform
from hmapsearch.forecast.scoring import terms


def _draw_cells(p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One cell ``(row, col)`` drawn from each density ``p[i]``."""
    n, ny, nx = p.shape
    flat = p.reshape(n, -1)
    k = np.array([rng.choice(ny * nx, p=row / row.sum()) for row in flat])
    return np.stack([k // nx, k % nx], axis=1)


def _within_sampling_error(s, n: int) -> None:
    q = np.asarray(RELIABILITY)
    err = np.abs(s.reliability() - q)
    assert (err <= 4 * np.sqrt(q * (1 - q) / n)).all(), dict(zip(q, s.reliability(), strict=True))


def test_a_forecast_that_is_the_targets_distribution_covers_q_with_ties(rng):
    # a binned-cloud-like density: many cells hold the same mass (multiples of 1/40)
    h = np.ones((6, 6))
    h[0, :3] = 0.0
    counts = np.zeros((6, 6))
    counts[h > 0] = rng.integers(0, 4, size=int((h > 0).sum()))
    p = counts / counts.sum()
    n = 4000
    dens = np.broadcast_to(p, (n, 6, 6))
    s = score(dens, _draw_cells(np.array(dens[:n]), rng), h, ties=rng)
    _within_sampling_error(s, n)
    assert s.zero_share == 0.0
    # without the random share of the tied mass (ties all counted inside) it is far off
    biased = score(dens, _draw_cells(np.array(dens[:n]), rng), h, ties=np.full(n, 0.999))
    assert (biased.reliability() <= np.asarray(RELIABILITY)).all()
    assert np.abs(biased.reliability() - np.asarray(RELIABILITY)).max() > 0.1


def test_a_different_calibrated_forecast_in_each_trial_covers_q(rng):
    n = 3000
    h = np.ones((4, 5))
    p = rng.dirichlet(np.full(20, 0.3), size=n).reshape(n, 4, 5)
    s = score(p, _draw_cells(p, rng), h, ties=rng)
    _within_sampling_error(s, n)
    # and a forecast that is too sharp (the square of the truth) is not
    sharp = p ** 2 / (p ** 2).sum(axis=(1, 2), keepdims=True)
    over = score(sharp, _draw_cells(p, rng), h, ties=rng)
    assert over.coverage[0.9] < 0.9 - 0.05


def test_a_point_mass_on_a_wrong_cell_counts_zero_mass():
    h = np.ones((3, 3))
    p = np.zeros((2, 3, 3))
    p[:, 0, 0] = 1.0
    s = score(p, [(1, 1), (2, 0)], h, ties=np.array([0.0, 0.5]))
    assert s.zero_share == 1.0
    assert s.coverage == {0.5: 0.0, 0.9: 0.0}
    assert s.log_score == pytest.approx(math.log(0.01 / 9))
    assert s.area == pytest.approx(0.9)  # 0.9 of the one cell with mass
    # on the right cell: covered at 0.9 for U <= 0.9, p_t = 1
    right = score(p, [(0, 0), (0, 0)], h, ties=np.array([0.0, 0.95]))
    assert right.zero_share == 0.0 and right.coverage == {0.5: 0.5, 0.9: 0.5}
    assert right.log_score == pytest.approx(math.log(0.99 + 0.01 / 9))


def test_the_uniform_reference_is_exact_on_a_tiny_grid():
    h = np.array([[1.0, 0.0, 0.5], [1.0, 1.0, 0.0]])  # n_H = 4
    ref = uniform(h)
    np.testing.assert_array_equal(ref, [[0.25, 0, 0.25], [0.25, 0.25, 0]])
    cells = [(0, 0), (0, 2), (1, 0), (1, 1)]
    u = np.array([0.1, 0.6, 0.3, 0.95])
    s = score(np.broadcast_to(ref, (4, 2, 3)), cells, h, ties=u)
    np.testing.assert_allclose(s.pit, u)  # every cell tied: u = U
    assert s.coverage == {0.5: 0.5, 0.9: 0.75}
    assert s.log_score == pytest.approx(math.log(0.25))  # (1 - λ) / 4 + λ / 4
    assert s.log_score_se == pytest.approx(0.0, abs=1e-12)
    assert s.zero_share == 0.0
    assert s.area == pytest.approx(3.6)  # 0.9 of 4 cells


def test_the_pit_shares_the_tied_mass_by_u():
    # four cells 0.4, 0.2, 0.2, 0.2 (one of the 0.2 a hair off: still tied)
    rows = np.array([[0.4, 0.2, 0.2 + 1e-12, 0.2 - 1e-12]] * 3)
    t = terms(rows, np.array([1, 0, 3]), np.array([0.25, 0.5, 1.0 - 1e-9]))
    np.testing.assert_allclose(t.u, [0.4 + 0.25 * 0.6, 0.5 * 0.4, 1.0], atol=1e-9)
    np.testing.assert_allclose(t.p_true, [0.2, 0.4, 0.2 - 1e-12])
    np.testing.assert_allclose(t.area, 1 + (0.9 - 0.4) / 0.2)  # 3.5 cells
    # densities are normalised first
    t2 = terms(rows * 5, np.array([1, 0, 3]), np.array([0.25, 0.5, 1.0 - 1e-9]))
    np.testing.assert_allclose(t2.u, t.u)


def test_a_fixed_forecast_gives_the_terms_of_the_density_repeated(rng):
    from hmapsearch.forecast.scoring import FixedForecast

    p = rng.integers(0, 4, size=30).astype(float)  # ties, and zeros
    p[3] = p[7] * (1 + 1e-12)  # a near tie
    idx = rng.integers(0, 30, size=200)
    u = rng.random(200)
    a = FixedForecast(p * 3).terms(idx, u)
    b = terms(np.broadcast_to(p, (200, 30)), idx, u)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.p_true, b.p_true, rtol=1e-14)
    np.testing.assert_array_equal(a.p_true == 0, b.p_true == 0)
    np.testing.assert_allclose(a.area, b.area)


def test_empty_scores_are_nan():
    from hmapsearch.forecast import Terms, summarise

    s = summarise(Terms.concat([]), 10)
    assert s.n == 0 and math.isnan(s.log_score) and math.isnan(s.coverage[0.9])
    assert s.as_dict()["log_score"] is None and np.isnan(s.reliability()).all()


@pytest.mark.parametrize("dens, cells, ties, what", [
    (np.ones((2, 3, 3)), [(0, 0)], np.zeros(2), "do not match"),
    (np.ones((1, 3, 3)), [(3, 0)], np.zeros(1), "off the"),
    (np.zeros((1, 3, 3)), [(0, 0)], np.zeros(1), "no mass"),
    (-np.ones((1, 3, 3)), [(0, 0)], np.zeros(1), "negative"),
    (np.ones((1, 3, 3)), [(0, 0)], np.ones(1), "ties"),
])
def test_bad_input_is_refused_in_one_line(dens, cells, ties, what):
    with pytest.raises(HmapsearchError, match=what):
        score(dens, cells, np.ones((3, 3)), ties=ties)
    with pytest.raises(HmapsearchError, match="no cell with H > 0"):
        uniform(np.zeros((2, 2)))
