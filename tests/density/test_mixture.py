"""The mixture density: its weight update worked out by hand, a mixture that is one of its
components runs that component's trial, and it runs in mc (1 and 2 workers), both engines and
the environment; its keys are checked one line each."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.density.cloud import ParticleModel
from hmapsearch.density.diffusion import BarrierDiffusion
from hmapsearch.density.kde import blur, kde_variance
from hmapsearch.density.mixture import Mixture
from hmapsearch.density.particle_model import ParticleCloud
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import run_experiment
from hmapsearch.sim import Trial, run_trial, trial_seed

H = np.array([[1.0, 1.0], [1.0, 0.0]])
EPS = 1e-3


def _cloud(n: int = 50) -> ParticleCloud:
    return ParticleCloud(ParticleModel(particles=n, motion="random-heading", speed=(0.0, 0.0),
                                       regulariser="cell"),
                         dirs=np.zeros((0, 3)), junction=(0.5, 0.5), jrad=0.5, roads=False)


def _mix(pd: float, smooth: int = 0):
    """Particles (all in cell (0, 0), standing still) and a barrier walk that does not move
    (``cx = cy = 0``) from a point mass on (0, 0), half and half; one look at (0, 0)."""
    m = Mixture([_cloud(), BarrierDiffusion()], [1.0, 1.0], smooth=smooth)
    dp = m.bundle(H, cx=0.0, cy=0.0, nsub=1, absorbing=False, eps=EPS, c=1.0, pd=pd,
                  p0=np.array([[1.0, 0.0], [0.0, 0.0]]))
    ds = m.start(dp, np.array([[1.0, 0.0], [0.0, 0.0]]), np.random.default_rng(1))
    msm = np.zeros((2, 2))
    ok = m.stepper().advance(dp, ds, np.array([[0, 0]]), 1, msm, np.random.default_rng(2))
    return m, ds, ok


@pytest.mark.parametrize("smooth", [0, 1])
def test_the_weights_by_hand(smooth):
    # the cloud's look removes Pd of its mass: q = 1 - 0.5; the walk's keeps eps / H: q = eps
    # (the smoothing of the mixture's density does not enter the weights)
    m, ds, ok = _mix(0.5, smooth)
    assert ok
    w = 0.5 * 0.5 / (0.5 * 0.5 + 0.5 * EPS)
    np.testing.assert_allclose(m.component_weights(ds), [w, 1 - w], rtol=1e-12)
    # at Pd = 1 the cloud gave "not found" probability 0: its weight goes to 0
    m, ds, ok = _mix(1.0)
    np.testing.assert_array_equal(m.component_weights(ds), [0.0, 1.0])
    np.testing.assert_array_equal(ds.buf[ds.cur[0]], ds.b.buf[ds.b.cur[0]])


def test_the_mixture_density_is_its_blend_smoothed():
    # both components start on (0, 0): the blend is that point mass, smoothed as by hand above
    m = Mixture([_cloud(), BarrierDiffusion()], [1.0, 1.0], smooth=1)
    p0 = np.array([[1.0, 0.0], [0.0, 0.0]])
    dp = m.bundle(H, cx=0.0, cy=0.0, nsub=1, absorbing=False, eps=EPS, c=1.0, pd=1.0, p0=p0)
    ds = m.start(dp, p0, np.random.default_rng(1))
    np.testing.assert_allclose(ds.buf[0], [[0.5, 0.25], [0.25, 0.0]], rtol=1e-12)
    np.testing.assert_allclose(ds.a.buf[ds.a.cur[0]], p0, rtol=1e-12)  # the component: not
    out = np.zeros((2, 2, 2))
    m.stepper().predict(dp, ds, 2, out, np.random.default_rng(3))
    np.testing.assert_allclose(out.sum(axis=(1, 2)), 1.0)
    assert np.all(out[:, 1, 1] == 0.0) and np.all(out[:, 0, 1] > 0.0)  # smoothed, on H > 0
    with pytest.raises(HmapsearchError, match="smooth"):
        Mixture([_cloud()], [1.0], smooth=-1)


def test_the_mixture_reads_its_clouds_through_the_kernel():
    # in the mixture: the cloud's histogram through that kernel, blended with the walk's
    n, ny = 40, 9
    h = np.ones((ny, ny))
    p0 = np.zeros((ny, ny))
    p0[3:6, 3:6] = 1.0 / 9
    cloud = ParticleCloud(ParticleModel(particles=n, motion="random-heading", speed=(0.0, 0.0),
                                        regulariser="cell"),
                          dirs=np.zeros((0, 3)), junction=(4.5, 4.5), jrad=0.5, roads=False)
    for bw in (0.0, 12.0):
        m = Mixture([cloud, BarrierDiffusion()], [1.0, 1.0], bandwidth=bw)
        dp = m.bundle(h, cx=0.0, cy=0.0, nsub=1, absorbing=False, eps=EPS, c=1.0, pd=1.0, p0=p0)
        ds = m.start(dp, p0, np.random.default_rng(1))
        hist = ds.a.buf[ds.a.cur[0]].copy()
        var = kde_variance(hist, float(n), bw)  # equal weights: N effective particles
        assert (var > 1.5) == (bw > 0)  # 9 cells x 12 / 40 = 2.7 cells²
        if bw > 0:
            blur(hist, h, var)
        np.testing.assert_allclose(ds.buf[0], 0.5 * hist + 0.5 * p0, rtol=1e-12, atol=1e-15)
    with pytest.raises(HmapsearchError, match="bandwidth"):
        Mixture([cloud], [1.0], bandwidth=-1.0)


def _scenario(**sets) -> Scenario:
    return Scenario(name="mix").override({
        "map.n": 17, "map.width": 1, "vehicles.converging": 2, "run.max_steps": 30,
        "density.particles": 300, "planner.time_indexed": True, "planner.map": "density",
        "density.model": "mixture", **sets})


def _rows(r):
    return [{k: v for k, v in d.items() if k != "seconds"} for d in r.records["default"]]


def test_a_mixture_of_one_component_runs_its_trial():
    sc = _scenario(**{"density.model": "particles"})
    alone = build_setup(sc)
    one = dataclasses.replace(alone, model=Mixture([alone.model], [1.0]))
    for i in range(6):
        want = run_trial(alone, trial_seed(5, i), record=True)
        got = run_trial(one, trial_seed(5, i), record=True)
        assert got.record() == want.record()
        np.testing.assert_array_equal(got.paths, want.paths)


def test_a_component_of_weight_0_leaves_the_cloud_as_it_is():
    # weight 0 for the diffusion: step by step, with the same looks and the same draws, the
    # blend, the search map and the predictions are the cloud's (a trial's steps, planned on
    # them, are the cloud's; the two-component loop is the one the hand-worked tests compile)
    setup = build_setup(_scenario(**{"density.model": "particles"}))
    cloud = setup.model
    zero = Mixture([cloud, BarrierDiffusion()], [1, 0])
    ctx = {"cx": setup.cx, "cy": setup.cy, "nsub": setup.nsub, "absorbing": setup.absorbing,
           "eps": setup.eps, "c": setup.hmap_obj.c, "pd": 0.7}
    h, p0 = setup.hmap.copy(), setup.p0.copy()  # writable, as in the hand-worked tests: their
    # compiled types
    runs = []
    for m in (cloud, zero):
        dp = m.bundle(h, p0=p0, **ctx)
        rng = np.random.default_rng(4)
        ds = m.start(dp, p0, rng)
        msm = np.zeros_like(p0)
        rows = []
        for k in range(8):
            looks = np.array([[8, 3 + k], [8, 4 + k], [7, 3 + k]], dtype=np.int64)
            assert m.stepper().advance(dp, ds, looks, len(looks), msm, rng)
            ahead = np.empty((3, *msm.shape))
            m.stepper().predict(dp, ds, 3, ahead, rng)
            rows.append((ds.buf[ds.cur[0]].copy(), msm.copy(), ahead))
        runs.append(rows)
    for (p, sm, ahead), (zp, zsm, zahead) in zip(*runs, strict=True):
        np.testing.assert_array_equal(zp, p)
        np.testing.assert_array_equal(zsm, sm)
        np.testing.assert_array_equal(zahead, ahead)
    assert not np.array_equal(runs[0][0][0], runs[0][-1][0])  # the cloud moved


def test_the_mixture_runs_in_mc_on_one_and_two_workers_and_both_engines(engines_agree):
    sc = _scenario()
    one = run_experiment(sc, trials=6, workers=1, progress=False)
    two = run_experiment(sc, trials=6, workers=2, progress=False, chunk=4)
    assert _rows(one) == _rows(two) and len(_rows(one)) == 6
    setup = build_setup(sc)
    assert isinstance(setup.model, Mixture) and len(setup.model.components) == 3
    t = Trial(setup, trial_seed(1, 0), engine="compiled")
    t.run()
    w = t.weights
    assert w.shape == (3,) and abs(w.sum() - 1) < 1e-12
    # both engines on the two-diffusion mixture, whose loops the tests below compile (a
    # mixture's Python-engine halves are one mechanism whatever its components)
    engines_agree(build_setup(_two_diffusions()), 3, target_path=True)


def test_the_environment_steps_the_mixture():
    pytest.importorskip("pettingzoo")
    from hmapsearch.env import search_v0

    env = search_v0.parallel_env(build_setup(_scenario()))
    env.reset(seed=3)
    while env.agents:
        env.step(dict.fromkeys(env.agents, 3))
    assert env.result().steps > 1


@pytest.mark.parametrize(("table", "message"), [
    ({"model": "particles", "particles": 0}, "density.components[1].particles"),
    ({"model": "particles", "colour": 1}, "density.components[1]: unknown key 'colour'"),
    ({"model": "mixture"}, "density.components[1].model"),
    ({"model": "diffusion", "weight": -1}, "density.components[1].weight"),
    ({"model": "particles", "speed": [float("nan"), 0.1]}, "density.components[1].speed[0]"),
    ({"model": "particles", "speed": "fast"}, "density.components[1].speed must be a pair"),
])
def test_a_bad_component_key_is_one_line(table, message):
    with pytest.raises(HmapsearchError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _scenario(**{"density.components": [{"model": "diffusion"}, table]})


def _leaves(dp, ds):
    """The components' (parameters, state) pairs of a mixture's chain of nodes."""
    if hasattr(dp, "wa"):
        return [*_leaves(dp.a, ds.a), *_leaves(dp.b, ds.b)]
    return [(dp, ds)]


def _two_diffusions() -> Scenario:
    """A mixture of two deterministic components (the barrier walk and the paper's multiply
    diffusion), so that their predictions can be recomputed."""
    return _scenario(**{"density.components": [
        {"model": "diffusion", "hmap_mode": "barrier", "weight": 0.3},
        {"model": "diffusion", "hmap_mode": "multiply", "weight": 0.7}]})


def test_planners_and_trackers_see_the_binned_mixture_and_its_prediction():
    from hmapsearch.sim import DensityTracker

    setup = build_setup(_two_diffusions())
    snaps = DensityTracker([6])
    t = Trial(setup, trial_seed(2, 0), engine="python", trackers=(snaps,))
    t.run_until(6)
    w = t.weights
    P, S, _, _ = t.compiled_parts
    (da, sa), (db, sb) = _leaves(P.density, S.ds)
    pa, pb = sa.buf[sa.cur[0]], sb.buf[sb.cur[0]]
    state = t.sim_state()  # what a Python planner is given (views: copied before stepping)
    dens, ahead = state.density.copy(), state.predicted.copy()
    np.testing.assert_allclose(dens, w[0] * pa + w[1] * pb, rtol=1e-12, atol=1e-300)
    # the planner's prediction ahead (made from p(6), after the looks of step 5) is the blend
    # of the components' own predictions, each from its density then, with the weights then
    ma, mb = setup.model.components
    n = P.planner.npred
    assert n >= 1
    want = w[0] * ma.predict(da, pa, n) + w[1] * mb.predict(db, pb, n)
    np.testing.assert_allclose(ahead, want, rtol=1e-9, atol=1e-300)
    # the tracker saw p(6) at the start of step 6: the same blend
    t.run_until(7)
    np.testing.assert_array_equal(snaps.snapshots[6], dens)


def test_the_record_holds_the_weights_at_every_step_on_both_engines():
    setup = build_setup(_two_diffusions())
    got = {e: run_trial(setup, trial_seed(3, 1), record=True, engine=e)
           for e in ("compiled", "python")}
    w = got["compiled"].weights
    np.testing.assert_array_equal(w, got["python"].weights)
    assert w.shape == (got["compiled"].steps, 2)
    np.testing.assert_allclose(w[0], [0.3, 0.7])  # the priors before any look
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=1e-12)
    # row k is the weights at the start of step k, as the trial stepped by hand shows them
    t = Trial(setup, trial_seed(3, 1), engine="python")
    assert w.shape[0] >= 3 and not np.allclose(w[-1], w[0])  # the looks moved them
    for k in (0, w.shape[0] // 2, w.shape[0] - 1):
        t.run_until(k)
        np.testing.assert_array_equal(w[k], t.weights)
    assert setup.model.labels() == ("barrier", "multiply")
    # another model records no weights
    plain = build_setup(_scenario(**{"density.model": "diffusion"}))
    assert run_trial(plain, trial_seed(3, 1), record=True).weights is None


def test_the_trial_record_file_lists_the_weights(tmp_path):
    import json

    from hmapsearch.runs.runner import write_record

    sc = _two_diffusions()
    setup = build_setup(sc)
    result = run_trial(setup, trial_seed(sc.run.seed, 0), record=True)
    data = json.loads(write_record(sc, setup, result, tmp_path / "r.json").read_text())
    cw = data["component_weights"]
    assert cw["components"] == ["barrier", "multiply"]
    np.testing.assert_allclose(cw["weights"], result.weights, rtol=1e-8)
    plain = _scenario(**{"density.model": "diffusion"})
    ps = build_setup(plain)
    data = json.loads(write_record(plain, ps, run_trial(ps, trial_seed(1, 0), record=True),
                                   tmp_path / "p.json").read_text())
    assert "component_weights" not in data


def test_the_default_mixture_plans_on_summaries_of_4000_particle_clouds():
    """With no ``[[density.components]]``: road and random-heading clouds of 4000 particles
    whose predicted densities (what the time-indexed planners read) come from a 1000-particle
    summary of each (the P candidates of ``mixture/tuning``), and the diffusion."""
    from hmapsearch.config.sections import DensityConfig

    parts = DensityConfig(model="mixture").component_configs()
    assert [(w, c.model) for w, c in parts] == [(0.45, "particles"), (0.45, "particles"),
                                                (0.1, "diffusion")]
    clouds = [c.particle_model() for _, c in parts[:2]]
    assert [m.motion for m in clouds] == ["road", "random-heading"]
    assert [(m.particles, m.predict_particles) for m in clouds] == [(4000, 1000)] * 2


def test_weights_near_the_largest_float_are_normalised_not_overflowed():
    # 1e308 + 1e308 overflows to inf: the weights were then 0, 0 (the first got all of it)
    mix = Mixture([BarrierDiffusion(), BarrierDiffusion()], [1e308, 1e308])
    np.testing.assert_array_equal(mix.weights, [0.5, 0.5])
    assert Mixture([BarrierDiffusion(), BarrierDiffusion()], [1e308, 3e307]).weights[1] == \
        pytest.approx(3 / 13)
    np.testing.assert_array_equal(Mixture([BarrierDiffusion()] * 3, [0.45, 0.45, 0.1]).weights,
                                  np.array([0.45, 0.45, 0.1]) / (0.45 + 0.45 + 0.1))
