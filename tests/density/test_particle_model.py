"""The particle density as a trial's density model (``density.model = "particles"``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import load_scenario, scenario_from_dict
from hmapsearch.density import particles as pt
from hmapsearch.density.model import advance, predict, start_density
from hmapsearch.density.particle_model import ParticleParams
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import run_experiment
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.sim import run_trial, run_trials, trial_seed
from hmapsearch.sim.engine import Trial


def _particles(sc, **density):
    return dataclasses.replace(sc, density=dataclasses.replace(
        sc.density, model="particles", **{"particles": 400, **density}))


@pytest.fixture(scope="module")
def table2():
    return load_scenario(paper_scenario("table2"))


@pytest.fixture(scope="module")
def setup(table2):
    return build_setup(_particles(table2.resolve("ppp/1")))


def _fresh(setup, seed=1):
    dp = setup.density_params()
    return dp, start_density(dp, setup.p0, np.random.default_rng(seed))


def _binned(ds, shape):
    out = np.zeros(shape)
    np.add.at(out, (ds.extra[:, pt.tgt.Y].astype(int), ds.extra[:, pt.tgt.X].astype(int)),
              ds.weights)
    return out / ds.weights.sum()


def test_scenario_keys_digest_and_errors(table2):
    sc = table2.resolve("ppp/1")
    assert "model" not in sc.to_dict()["density"]  # digests of existing scenarios stay
    assert "particles" not in sc.to_dict()["density"]
    d = _particles(sc).to_dict()["density"]
    assert d["model"] == "particles" and d["particles"] == 400
    assert _particles(sc).digest() != sc.digest()
    assert isinstance(build_setup(_particles(sc)).density_params(), ParticleParams)
    for key, value, needle in [("model", "kalman", "density.model"),
                               ("speed", [0.2, 0.1], "density.speed"),
                               ("particles", 0, "density.particles"),
                               ("motion", "fly", "density.motion"),
                               ("ess", 2.0, "density.ess")]:
        with pytest.raises(HmapsearchError, match=needle) as exc:
            scenario_from_dict({"density": {"model": "particles", key: value}})
        assert "\n" not in str(exc.value)


def test_a_look_removes_pd_times_the_weight_in_the_footprint_exactly(setup):
    dp, ds = _fresh(setup)
    dp = dp._replace(pd=0.4)
    w0 = ds.weights.copy()
    cells = np.unique(ds.extra[:40, [pt.tgt.Y, pt.tgt.X]].astype(np.int64), axis=0)
    inside = np.zeros(len(w0), bool)
    for r, c in cells:
        inside |= ((ds.extra[:, pt.tgt.Y].astype(int) == r)
                   & (ds.extra[:, pt.tgt.X].astype(int) == c))
    msm = np.zeros_like(setup.hmap)
    assert advance(dp, ds, np.ascontiguousarray(cells), len(cells), msm, np.random.default_rng(2))
    assert ds.stats[pt.C_RESAMPLES] == 0 and ds.stats[pt.C_RESEEDS] == 0  # no resampling
    removed = 0.4 * w0[inside].sum()
    assert 0.0 < removed < 1.0
    expect = np.where(inside, w0 * 0.6, w0) / (1.0 - removed)
    np.testing.assert_allclose(ds.weights, expect, rtol=1e-12, atol=0)
    assert ds.weights.sum() == pytest.approx(1.0, abs=1e-12)


def test_binned_density_sums_to_1_and_the_search_map_is_eq_12_without_eps(setup):
    dp, ds = _fresh(setup)
    before = np.full_like(setup.hmap, 0.5)
    msm = before.copy()
    cells = np.array([[28, 28], [28, 29], [27, 28]], np.int64)
    assert advance(dp, ds, cells, len(cells), msm, np.random.default_rng(3))
    p = ds.buf[ds.cur[0]]
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(p, _binned(ds, p.shape), atol=1e-15)
    expect = before + p * setup.hmap * dp.cinv
    expect[cells[:, 0], cells[:, 1]] = (p * setup.hmap * dp.cinv)[cells[:, 0], cells[:, 1]]
    np.testing.assert_allclose(msm, expect, rtol=1e-12, atol=1e-300)


def test_predict_leaves_the_cloud_and_bins_each_step(setup):
    dp, ds = _fresh(setup)
    state, w = ds.extra.copy(), ds.weights.copy()
    out = np.zeros((3, *setup.hmap.shape))
    predict(dp, ds, 3, out, np.random.default_rng(4))
    np.testing.assert_array_equal(ds.extra, state)
    np.testing.assert_array_equal(ds.weights, w)
    np.testing.assert_allclose(out.sum(axis=(1, 2)), 1.0, atol=1e-12)
    assert not np.array_equal(out[0], out[2])  # the cloud moves on


@pytest.mark.parametrize("motion", ["road", "random-heading"])
def test_no_particle_ever_on_h_0_during_a_trial(table2, motion):
    sc = _particles(dataclasses.replace(table2.resolve("ppp/2"), target=dataclasses.replace(
        table2.target, motion=motion)), motion=motion)
    s = build_setup(sc)
    tr = Trial(s, trial_seed(7, 0), engine="compiled")
    ds = tr.compiled_parts[1].ds
    h = s.hmap
    while not tr.done:
        assert (h[ds.extra[:, 1].astype(int), ds.extra[:, 0].astype(int)] > 0).all(), tr.k
        np.testing.assert_allclose(tr.density.sum(), 1.0, atol=1e-9)
        tr.run_until(tr.k + 1)
    assert tr.result().steps > 30


@pytest.mark.parametrize("variant, extra", [("ppp/1", {}), ("ppp/2", {"time_indexed": True}),
                                            ("ppp/3", {"name": "beam", "lookahead": 4})])
def test_compiled_and_python_loops_agree(table2, variant, extra):
    sc = _particles(table2.resolve(variant))
    sc = dataclasses.replace(sc, planner=dataclasses.replace(sc.planner, **extra))
    s = build_setup(sc)
    for i in range(3):
        a = run_trial(s, trial_seed(5, i), engine="compiled", record=True)
        b = run_trial(s, trial_seed(5, i), engine="python", record=True)
        assert a.record() == b.record() and a.reseeds == b.reseeds is not None
        np.testing.assert_array_equal(a.paths, b.paths)
        for k in a.snapshots:
            np.testing.assert_array_equal(a.snapshots[k], b.snapshots[k])


def test_batched_trials_equal_single_trials_and_reseeds_are_counted(table2):
    # a sure-sighted sensor and a cloud that lives on one road: looks empty whole patches
    sc = _particles(table2.resolve("ppp/3"), reseed_below=0.9)
    s = build_setup(sc)
    seeds = [trial_seed(11, i) for i in range(6)]
    single = [run_trial(s, x) for x in seeds]
    batch = run_trials(s, seeds)
    assert [(r.record(), r.resamples, r.reseeds) for r in batch] == \
        [(r.record(), r.resamples, r.reseeds) for r in single]
    assert sum(r.reseeds for r in single) > 0
    assert run_trial(build_setup(table2.resolve("ppp/3")), seeds[0]).reseeds is None


def test_one_and_two_workers_give_the_same_records(tmp_path):
    sc = load_scenario(paper_scenario("table2"))
    sc = dataclasses.replace(sc, density=dataclasses.replace(sc.density, model="particles",
                                                             particles=300))
    variants = ["ppp/1", "ppp/2"]  # one compiled loop (a goal follower's would be another)
    r1 = run_experiment(sc, trials=12, variants=variants, workers=1, progress=False,
                        store=str(tmp_path / "a.sqlite"))
    r2 = run_experiment(sc, trials=12, variants=variants, workers=2, progress=False,
                        store=str(tmp_path / "b.sqlite"), chunk=3)

    def strip(r):
        return [{k: v for k, v in d.as_dict().items() if k != "wall_s"} for d in r.variants]

    assert strip(r1) == strip(r2)
    s = build_setup(sc.resolve("ppp/1"))
    assert [run_trial(s, trial_seed(sc.run.seed, i)).found for i in range(12)].count(True) \
        == strip(r1)[0]["found"]
