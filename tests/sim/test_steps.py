"""Every loop of the compiled trial advances on any accepted value, or ends the trial with a
recorded status: a target that cannot move (speed 0, boxed in), a cloud whose every particle a
look removes, planners with nothing to look for or nothing but markers in their goal lists, on
maps a few cells wide."""

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import scenario_from_dict
from hmapsearch.planners.registry import BUILTIN
from hmapsearch.sim import Trial, run_trial, run_trials, trial_seed

HORIZON = 12


def _setup(tmp_path, values=None, **sections):
    data = {"run": {"max_steps": HORIZON, "clock": "launch"}}
    if values is not None:
        np.save(tmp_path / "h.npy", np.asarray(values, dtype=np.float64))
        data["map"] = {"kind": "array", "file": "h.npy"}
    for sec, keys in sections.items():
        data.setdefault(sec, {}).update(keys)
    return build_setup(scenario_from_dict(data, base_dir=str(tmp_path)))


def _runs_to_the_horizon(setup, seeds=3):
    """The whole-trial loop, the batch and the step-by-step loop all reach the horizon."""
    for i in range(seeds):
        r = run_trial(setup, trial_seed(1, i))
        assert r.steps == HORIZON and not r.stopped
        t = Trial(setup, trial_seed(1, i))
        for k in range(HORIZON):
            assert t.k == k and not t.done
            t.run_until(k + 1)
        assert t.done and t.result().record() == r.record()
    rows = run_trials(setup, [trial_seed(1, i) for i in range(seeds)])
    assert [r.steps for r in rows] == [HORIZON] * seeds


@pytest.mark.parametrize("kind", ["cross", "three_roads"])
@pytest.mark.parametrize("motion", ["road", "random-heading"])
@pytest.mark.parametrize("speed", [0, 0.0])
def test_a_target_at_speed_zero_stays_and_the_trial_runs_to_its_horizon(tmp_path, kind, motion,
                                                                        speed):
    # no vehicle converges, so none detects the target: the trial must end at the horizon
    setup = _setup(tmp_path, map={"kind": kind, "n": 12},
                   target={"speed": speed, "motion": motion}, vehicles={"converging": 0})
    _runs_to_the_horizon(setup)
    t = Trial(setup, trial_seed(1, 0))
    start = t.target.copy()
    t.run_until(HORIZON)
    np.testing.assert_array_equal(t.target, start)


@pytest.mark.parametrize("motion", ["road", "random-heading"])
def test_a_boxed_in_target_waits_and_the_trial_runs_on(tmp_path, motion):
    # the target starts on a cell whose neighbours all have H = 0: no direction is open
    h = np.zeros((7, 7))
    h[3, 3] = 1.0
    h[0, :] = 1.0  # elsewhere some ground, so the map is not one cell
    setup = _setup(tmp_path, h, density={"last_known": [3.5, 3.5]},
                   target={"motion": motion, "speed": 0.5, "start_radius": 0.4},
                   vehicles={"converging": 0})
    _runs_to_the_horizon(setup)
    t = Trial(setup, trial_seed(1, 0))
    t.run_until(HORIZON)
    np.testing.assert_array_equal(np.floor(t.target), [3, 3])


def test_a_cloud_that_every_look_empties_is_reseeded_each_step(tmp_path):
    # one hospitable cell, looked at every step with pd = 1: each look removes every
    # particle's weight; the cloud is re-seeded (and its weights made uniform) and goes on
    h = np.zeros((3, 3))
    h[1, 1] = 1.0
    setup = _setup(tmp_path, h, density={"model": "particles", "particles": 50,
                                         "speed": [0.0, 0.0]},
                   vehicles={"count": 1, "converging": 1, "footprint": 3, "pd": 1.0},
                   run={"stop_on_detection": False}, target={"start_radius": 0.4})
    _runs_to_the_horizon(setup)
    r = run_trial(setup, trial_seed(1, 0))
    assert r.found and r.reseeds == HORIZON


@pytest.mark.parametrize("planner", sorted(cls.name for cls in BUILTIN))
def test_every_planner_reaches_the_horizon_on_a_map_it_has_seen_whole(tmp_path, planner):
    # a 3 x 3 map under a 3 x 3 footprint: after the first look there is nothing left to look
    # for (an all-zero search map; a goal list done at once, started again each step)
    setup = _setup(tmp_path, np.ones((3, 3)), planner={"name": planner},
                   vehicles={"count": 2, "converging": 1, "footprint": 3, "pd": 1e-9},
                   target={"start_radius": 2.0})
    _runs_to_the_horizon(setup)
