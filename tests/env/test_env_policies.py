"""Baselines as policies in the environment reproduce run_trial; the example prints mc's
summary; the rl extra stays optional."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pettingzoo")  # the rl extra is part of the dev install; skip without it

from hmapsearch.config.assemble import build_setup
from hmapsearch.env import BASELINES, PlannerPolicy, baseline, evaluate
from hmapsearch.env.search_v0 import parallel_env
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.runs.runner import prepare
from hmapsearch.sim import Trial, run_trial, trial_seed

ROOT = Path(__file__).resolve().parents[2]
TABLE1 = paper_scenario("table1")


def _play(env, policy, seed):
    """One episode: the record, the vehicles' cells and the target at every step."""
    obs, _ = env.reset(seed=seed)
    paths, target = [env.trial.positions.copy()], [env.trial.target]
    while env.agents:
        obs, *_ = env.step(policy.act(env, obs))
        paths.append(env.trial.positions.copy())
        target.append(env.trial.target)
    return env.result(), np.array(paths), np.array(target)


@pytest.mark.parametrize("variant", ["ppp/1", "ppp/3"])
def test_a_ppp_policy_in_the_env_reproduces_run_trial(variant):
    setup = build_setup(prepare(TABLE1, variant=variant))
    env = parallel_env(setup)
    policy = baseline("ppp", lookahead=3, map="search")
    found = 0
    for seed in range(6):
        ref = run_trial(setup, trial_seed(seed, 0), record=True, engine="python")
        res, paths, target = _play(env, policy, seed)
        assert res.record() == ref.record()
        np.testing.assert_array_equal(paths, ref.paths)
        np.testing.assert_array_equal(target, ref.target_path)
        found += res.found
    assert 0 < found


@pytest.mark.parametrize("name", [b for b in BASELINES if b != "ppp"])
def test_every_baseline_policy_reproduces_its_planner(name):
    sc = prepare(TABLE1, variant="ppp/2", planner=name)
    setup = build_setup(sc)
    env = parallel_env(setup)
    policy = PlannerPolicy(sc.planner.make(sc.base_dir))
    for seed in (1, 2):
        ref = run_trial(setup, trial_seed(seed, 0), record=True, engine="python")
        res, paths, _ = _play(env, policy, seed)
        assert res.record() == ref.record()
        np.testing.assert_array_equal(paths, ref.paths)


def test_evaluate_runs_the_trials_mc_runs():
    setup = build_setup(prepare(TABLE1, variant="exhaustive-road/1"))
    env = parallel_env(setup)
    got = evaluate(env, baseline("exhaustive-road"), 5)
    root = setup.scenario.run.seed
    assert [r.record() for r in got] == [run_trial(setup, trial_seed(root, i)).record()
                                         for i in range(5)]
    with pytest.raises(HmapsearchError, match="episodes must be >= 1"):
        evaluate(env, baseline("random"), 0)


def _example():
    spec = importlib.util.spec_from_file_location(
        "rl_evaluate", ROOT / "scenarios" / "examples" / "rl_evaluate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_example_prints_mcs_summary(capsys):
    from hmapsearch.config.scenario import load_scenario
    from hmapsearch.experiments.experiment import format_table, run_experiment

    assert _example().main([str(TABLE1), "--variant", "ppp/1", "--policy", "ppp",
                            "--episodes", "12"]) == 0
    out = capsys.readouterr().out.splitlines()
    mc = format_table(run_experiment(load_scenario(TABLE1), trials=12, variants=["ppp/1"],
                                     workers=1, progress=False)).splitlines()
    assert out[:3] == mc[:3]  # title, header, rule
    assert out[3].split()[:-1] == mc[3].split()[:-1]  # every figure but the wall time
    assert _example().main([str(TABLE1), "--policy", "masked-random", "--episodes", "3"]) == 0
    assert "masked-random" in capsys.readouterr().out
    assert _example().main([str(TABLE1), "--policy", "nope", "--episodes", "3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmapsearch: error: planner.name: unknown planner 'nope'")
    assert len(err.strip().splitlines()) == 1


def test_a_manual_trial_is_driven_not_run():
    setup = build_setup(prepare(TABLE1, variant="ppp/1"))
    t = Trial(setup, trial_seed(0, 0), engine="manual")
    with pytest.raises(HmapsearchError, match="engine 'manual' is stepped by its driver"):
        t.run()


def _python(code: str) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=300)


def test_the_core_never_imports_pettingzoo_or_gymnasium():
    r = _python("import sys, hmapsearch, hmapsearch.cli, hmapsearch.experiments.experiment, "
                "hmapsearch.runs.runner, hmapsearch.sim, hmapsearch.planners, "
                "hmapsearch.experiments.reproduce\n"
                "print(sorted(m for m in ('pettingzoo', 'gymnasium') if m in sys.modules))")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_without_the_extra_the_error_names_it():
    r = _python("import sys\nsys.modules['pettingzoo'] = None\n"
                "from hmapsearch.errors import HmapsearchError\n"
                "try:\n    import hmapsearch.env\n"
                "except HmapsearchError as e:\n    print(e)\n")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ("hmapsearch.env needs the rl extra (pettingzoo missing): "
                                "pip install 'hmapsearch[rl]'")
