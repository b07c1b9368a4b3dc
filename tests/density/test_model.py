"""The density-model seam: the fused step a trial runs equals the paper's equations written
out (eqs. 6-7, 12, 13), and both diffusion models pass the shipped check."""

from __future__ import annotations

import numpy as np
import pytest

from hmapsearch.density import plan_step, propagate
from hmapsearch.density.diffusion import BarrierDiffusion, MultiplyDiffusion, density_model
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.checks import CheckError, check_propagator
from hmapsearch.hmap import three_roads, time_varying
from hmapsearch.searchmap import sensor_matrix, update_search_map

DT, SIGMA, EPS, C = 1.0, 1.0, 2e-3, 2.0


def _random_state(rng, road: bool):
    h = three_roads(30, 3, c=C).values if road else rng.uniform(0.0, C, (30, 30))
    p = rng.random(h.shape) * (h > 0)
    p /= p.sum()
    msm = rng.random(h.shape) * 0.01
    cells = np.argwhere(h > 0)
    sensed = cells[rng.choice(len(cells), size=9, replace=False)]
    mask = np.zeros(h.shape, dtype=bool)
    mask[tuple(sensed.T)] = True
    return h, p, msm, sensed.astype(np.int64), mask


def _reference(mode: str, h, p, msm, mask):
    """The equations as written: FTCS (eq. 6), the map (eq. 7 / the barrier walk), the looks
    of eq. 13 (``Mv``), normalising, and eq. 12 with ``Ms = 0`` on the looked-at cells."""
    mv = time_varying(h, mask, EPS)
    if mode == "multiply":
        q = propagate(p, steps=1, dt=DT, sigma=SIGMA) * mv  # FP(p) ⊙ Mv
    else:
        q = propagate(p, steps=1, dt=DT, sigma=SIGMA, hmap=h, hmap_mode="barrier")
        q = q * np.where(mask & (h > 0), mv / np.where(h > 0, h, 1.0), 1.0)
    q /= q.sum()
    ms = sensor_matrix(np.zeros_like(h), mask)
    return q, update_search_map(msm, ms, q, mv, C)


@pytest.mark.filterwarnings("ignore::hmapsearch.density.SubstepWarning")
@pytest.mark.parametrize("road", [True, False])
@pytest.mark.parametrize("model", [MultiplyDiffusion(), BarrierDiffusion()])
def test_fused_step_equals_the_equations(model, road):
    rng = np.random.default_rng(11)
    step = plan_step(DT, SIGMA, (1.0, 1.0), warn=False)
    for _ in range(5):
        h, p, msm, sensed, mask = _random_state(rng, road)
        dp = model.params(h, cx=step.cx, cy=step.cy, nsub=step.nsub, absorbing=False, eps=EPS,
                          c=C)
        got_p, got_m = model.step(dp, p, sensed, search_map=msm)
        want_p, want_m = _reference(model.name, h, p, msm, mask)
        np.testing.assert_allclose(got_p, want_p, rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(got_m, want_m, rtol=1e-10, atol=1e-15)


@pytest.mark.parametrize("model", [MultiplyDiffusion(), BarrierDiffusion()])
def test_both_diffusions_pass_check_propagator(model):
    check_propagator(model, steps=30)


def test_check_propagator_refuses_a_model_that_ignores_looks():
    class Blind(BarrierDiffusion):
        def step(self, dp, p, sensed=None, search_map=None, rng=None):
            return super().step(dp, p, None, search_map, rng)

    with pytest.raises(CheckError, match="did not lower"):
        check_propagator(Blind(), steps=3)


def test_models_by_name():
    assert isinstance(density_model("barrier"), BarrierDiffusion)
    with pytest.raises(HmapsearchError, match="one of multiply, barrier; got 'fokker'"):
        density_model("fokker")


@pytest.mark.filterwarnings("ignore::hmapsearch.density.SubstepWarning")
@pytest.mark.parametrize("dt", [0.4, 1.0, 1.3])  # 1, 2 and 3 FTCS sub-steps a step
@pytest.mark.parametrize("model", [MultiplyDiffusion(), BarrierDiffusion()])
def test_predict_equals_propagate_repeated(model, dt):
    """``predict`` is the model's own step without looks, normalised: ``propagate`` with the
    same map and mode, 1..h steps."""
    rng = np.random.default_rng(5)
    h = three_roads(30, 3, c=C).values
    p = rng.random(h.shape) * (h > 0)
    p /= p.sum()
    step = plan_step(dt, SIGMA, (1.0, 1.0), warn=False)
    dp = model.params(h, cx=step.cx, cy=step.cy, nsub=step.nsub, absorbing=False, eps=EPS, c=C)
    got = model.predict(dp, p, 4)
    for j in range(1, 5):
        want = propagate(p, steps=j, dt=dt, sigma=SIGMA, hmap=h, hmap_mode=model.name)
        np.testing.assert_allclose(got[j - 1], want / want.sum(), rtol=1e-11, atol=1e-16)
    # one step ahead is the trial's own step with no looks, to the bit
    np.testing.assert_array_equal(got[0], model.step(dp, p)[0])


def test_predict_leaves_the_density_state_alone():
    from hmapsearch.density.model import grid_state, predict

    h = three_roads(20, 1, c=C).values
    p = (h > 0) / (h > 0).sum()
    model = MultiplyDiffusion()
    step = plan_step(1.0, SIGMA, (1.0, 1.0), warn=False)
    dp = model.bundle(h, cx=step.cx, cy=step.cy, nsub=step.nsub, absorbing=False, eps=EPS, c=C)
    ds = grid_state(p)
    before = ds.buf[ds.cur[0]].copy()
    out = np.full((3, *h.shape), np.nan)
    predict(dp, ds, 3, out, np.random.default_rng(0))
    np.testing.assert_array_equal(ds.buf[ds.cur[0]], before)
    assert ds.cur[0] == 0 and np.isfinite(out).all()
    np.testing.assert_allclose(out.sum(axis=(1, 2)), 1.0, rtol=1e-12)
