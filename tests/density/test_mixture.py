"""The mixture density: its weight update worked out by hand, a mixture that is one of its
components runs that component's trial, and it runs in mc (1 and 2 workers), both engines and
the environment; its keys are checked one line each."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmapsearch.assemble import build_setup
from hmapsearch.density.cloud import ParticleModel
from hmapsearch.density.diffusion import BarrierDiffusion
from hmapsearch.density.mixture import Mixture
from hmapsearch.density.particle_model import ParticleCloud
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiment import run_experiment
from hmapsearch.scenario import Scenario
from hmapsearch.sim import Trial, run_trial, trial_seed

H = np.array([[1.0, 1.0], [1.0, 0.0]])
EPS = 1e-3


def _cloud(n: int = 50) -> ParticleCloud:
    return ParticleCloud(ParticleModel(particles=n, motion="random-heading", speed=(0.0, 0.0),
                                       regulariser="cell"),
                         dirs=np.zeros((0, 3)), junction=(0.5, 0.5), jrad=0.5, roads=False)


def _mix(pd: float):
    """Particles (all in cell (0, 0), standing still) and a barrier walk that does not move
    (``cx = cy = 0``) from a point mass on (0, 0), half and half; one look at (0, 0)."""
    m = Mixture([_cloud(), BarrierDiffusion()], [1.0, 1.0])
    dp = m.bundle(H, cx=0.0, cy=0.0, nsub=1, absorbing=False, eps=EPS, c=1.0, pd=pd,
                  p0=np.array([[1.0, 0.0], [0.0, 0.0]]))
    ds = m.start(dp, np.array([[1.0, 0.0], [0.0, 0.0]]), np.random.default_rng(1))
    msm = np.zeros((2, 2))
    ok = m.stepper().advance(dp, ds, np.array([[0, 0]]), 1, msm, np.random.default_rng(2))
    return m, ds, ok


def test_the_weights_by_hand():
    # the cloud's look removes Pd of its mass: q = 1 - 0.5; the walk's keeps eps / H: q = eps
    m, ds, ok = _mix(0.5)
    assert ok
    w = 0.5 * 0.5 / (0.5 * 0.5 + 0.5 * EPS)
    np.testing.assert_allclose(m.component_weights(ds), [w, 1 - w], rtol=1e-12)
    # at Pd = 1 the cloud gave "not found" probability 0: its weight goes to 0
    m, ds, ok = _mix(1.0)
    np.testing.assert_array_equal(m.component_weights(ds), [0.0, 1.0])
    np.testing.assert_array_equal(ds.buf[ds.cur[0]], ds.b.buf[ds.b.cur[0]])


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
    # weight 0 for the diffusion: the blend, the search map and the predictions are the cloud's
    zero = dataclasses.replace(alone, model=Mixture([alone.model, BarrierDiffusion()], [1, 0]))
    for i in range(6):
        want = run_trial(alone, trial_seed(5, i), record=True)
        for setup in (one, zero):
            got = run_trial(setup, trial_seed(5, i), record=True)
            assert got.record() == want.record()
            np.testing.assert_array_equal(got.paths, want.paths)


def test_the_mixture_runs_in_mc_on_one_and_two_workers_and_both_engines(engines_agree):
    sc = _scenario()
    one = run_experiment(sc, trials=6, workers=1, progress=False)
    two = run_experiment(sc, trials=6, workers=2, progress=False, chunk=4)
    assert _rows(one) == _rows(two) and len(_rows(one)) == 6
    setup = build_setup(sc)
    assert isinstance(setup.model, Mixture) and len(setup.model.components) == 3
    engines_agree(setup, 3, target_path=True)
    t = Trial(setup, trial_seed(1, 0), engine="python")
    t.run()
    w = t.weights
    assert w.shape == (3,) and abs(w.sum() - 1) < 1e-12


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
])
def test_a_bad_component_key_is_one_line(table, message):
    with pytest.raises(HmapsearchError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _scenario(**{"density.components": [{"model": "diffusion"}, table]})
