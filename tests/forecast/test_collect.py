"""The densities a scenario's trials carry, scored against the targets ``mc`` meets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.catalog import resolve
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.forecast import forecast, target_cells
from hmapsearch.forecast.collect import check_steps, trial_densities
from hmapsearch.sim import run_trial, run_trials, trial_seed

STEPS = (3, 30, 60)


@pytest.fixture(scope="module")
def table2():
    return load_scenario(resolve("particles/table2"))


@pytest.fixture(scope="module")
def particles(table2):
    return build_setup(table2.resolve("road/ppp-ti-particles/1"))


@pytest.fixture(scope="module")
def diffusion(table2):
    return build_setup(table2.resolve("heading/ppp-diffusion/1"))


@pytest.mark.parametrize("which", ["particles", "diffusion"])
def test_trial_i_meets_the_target_of_run_trial_and_mc(which, request):
    setup = request.getfixturevalue(which)
    g = setup.grid
    for i in range(4):
        seed = trial_seed(11, i)
        rec = run_trial(setup, seed, record=True)
        steps = range(0, len(rec.target_path))
        cells = target_cells(setup, seed, steps)
        xy = rec.target_path / [g.dx, g.dy]
        np.testing.assert_array_equal(cells, np.floor(xy[:, ::-1]).astype(int))
        assert rec.record() == run_trials(setup, [seed])[0].record()  # mc's engine


def test_the_densities_with_looks_are_the_trials_own(particles):
    setup = dataclasses.replace(particles, snapshots=STEPS)
    for i in range(3):
        rec = run_trial(setup, trial_seed(11, i), record=True)
        _, _, looks = trial_densities(particles, trial_seed(11, i), STEPS)
        running = [k for k in STEPS if not (rec.found and rec.k_detect < k)]
        assert len(looks) == len(running)
        for k, d in zip(running, looks, strict=False):
            np.testing.assert_array_equal(d, rec.snapshots[k])


def test_the_model_alone_is_advanced_without_looks(diffusion):
    setup = diffusion
    alone, _, _ = trial_densities(setup, trial_seed(11, 0), STEPS)
    again, _, _ = trial_densities(setup, trial_seed(11, 5), STEPS)
    np.testing.assert_array_equal(alone, again)  # a diffusion draws nothing
    dp = setup.density_params()
    p = setup.p0
    for k in range(1, STEPS[-1] + 1):
        p, _ = setup.model.step(dp, p)
        if k in STEPS:
            np.testing.assert_allclose(alone[STEPS.index(k)], p, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("stop", [True, False])
def test_the_trials_with_looks_are_those_still_running(particles, stop):
    setup = particles.replace(stop_on_detection=stop)
    n = 12
    fc = forecast(setup, seed=11, trials=n, steps=STEPS)
    res = run_trials(setup, [trial_seed(11, i) for i in range(n)])
    assert 0 < sum(r.found and r.k_detect < STEPS[-1] for r in res) < n
    for row in fc.rows:
        running = sum(not (r.found and r.k_detect < row.step) for r in res)
        assert row.looks.n == row.looks_uniform.n == running
        assert row.alone.n == row.alone_uniform.n == n
    assert fc.rows[0].alone_uniform.log_score == pytest.approx(-np.log(fc.n_hospitable))


def test_a_trials_scores_do_not_depend_on_the_others(particles):
    few = forecast(particles, seed=11, trials=3, steps=STEPS[1:])
    more = forecast(particles, seed=11, trials=6, steps=STEPS)
    for a, b in zip(few.rows, more.rows[1:], strict=True):
        np.testing.assert_array_equal(a.alone.pit, b.alone.pit[:3])
        np.testing.assert_array_equal(a.alone_uniform.pit, b.alone_uniform.pit[:3])
    again = forecast(particles, seed=11, trials=3, steps=STEPS[1:])
    assert [r.looks.as_dict() for r in again.rows] == [r.looks.as_dict() for r in few.rows]
    alone = forecast(particles, seed=11, trials=3, steps=STEPS[1:], looks=False)
    for a, b in zip(alone.rows, few.rows, strict=True):
        assert a.looks.n == a.looks_uniform.n == 0
        assert a.alone.as_dict() == b.alone.as_dict()


def test_bad_steps_and_trials_are_refused(particles):
    last = particles.cap - 1
    assert check_steps(particles, [last, 5, 5]) == (5, last)
    for bad in ([0], [last + 1], []):
        with pytest.raises(HmapsearchError, match="--steps"):
            check_steps(particles, bad)
    with pytest.raises(HmapsearchError, match="--trials"):
        forecast(particles, seed=1, trials=0, steps=[5])


def test_a_mixtures_weights_are_the_running_trials_mean_and_other_models_have_none(particles):
    from hmapsearch.forecast.report import as_dict, format_table
    from hmapsearch.sim import Trial

    sc = load_scenario(resolve("particles/mixture")).resolve("road/ppp-ti-mixture/1")
    setup = build_setup(sc)
    n, steps = 4, (3, 60)
    fc = forecast(setup, seed=11, trials=n, steps=steps)
    assert fc.components == setup.model.labels() and len(fc.components) == 3
    for k, got in zip(steps, fc.weights, strict=True):
        want = []
        for i in range(n):  # each trial on its own, to step k, if it still runs there
            t = Trial(setup, trial_seed(11, i))
            if not (t.run_until(k) or t.result().found):
                want.append(t.weights)
        assert len(want) == fc.rows[steps.index(k)].looks.n
        np.testing.assert_allclose(got, np.mean(want, axis=0), rtol=1e-12)
        assert sum(got) == pytest.approx(1.0)
    assert fc.weights[0] != fc.weights[1]  # the looks moved them
    d = as_dict(sc, fc)
    assert d["components"] == list(fc.components) and d["weights"][1] == list(fc.weights[1])
    assert "road particles " in format_table(sc, fc).splitlines()[-2]
    other = forecast(particles, seed=11, trials=2, steps=steps)
    assert other.components == () and other.weights == ()
    assert "weights" not in as_dict(sc, other)


def test_the_scores_are_the_same_on_two_worker_processes():
    """Trials spread over two processes (five chunks of one trial, finishing in any order):
    each trial's PIT, p_true and area land at its own index, and a mixture's weights are
    summed in trial order, so every score is the one process's to the last bit."""
    sc = load_scenario(resolve("particles/mixture")).resolve("heading/ppp-ti-mixture/1")
    setup = build_setup(sc)
    steps = (3, 40)
    one = forecast(setup, seed=5, trials=5, steps=steps)
    two = forecast(setup, seed=5, trials=5, steps=steps, workers=2)
    for a, b in zip(one.rows, two.rows, strict=True):
        for part in ("alone", "alone_uniform", "looks", "looks_uniform"):
            x, y = getattr(a, part), getattr(b, part)
            np.testing.assert_array_equal(x.pit, y.pit)
            assert x.as_dict() == y.as_dict()
    assert one.weights == two.weights and one.components == two.components
    with pytest.raises(HmapsearchError, match="--workers: expected an integer >= 1, got 0"):
        forecast(setup, seed=5, trials=2, steps=steps, workers=0)
