"""Class 7, planners of one's own: whatever ``plan`` raises or returns, the user gets one line
naming the planner, the vehicle (or the vehicles, at a step) and the value."""

from __future__ import annotations

import pytest
from faultkit import assert_one_line, cli, write_planner

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.sim import run_trial

MINE = r"planner 'mine' \(Mine\.plan\)"  # the registered name, the class and method
CASES = [
    ("raise ZeroDivisionError('boom')",
     r"planner 'mine' \(Mine.plan\) at step 0 \(vehicles \[2\]\) raised ZeroDivisionError: boom "
     r"\(at mine.py:5\)"),
    ("return {v: float('nan')}", rf"{MINE} returned turn nan for vehicle 2"),
    ("return {v: 'left'}", rf"{MINE} returned turn 'left' for vehicle 2"),
    ("return {v: None}", rf"{MINE} returned turn None for vehicle 2"),
    ("return {v: True}", rf"{MINE} returned turn True for vehicle 2"),
    ("return None", rf"{MINE} returned None: it must return a dict"),
    ("return [0]", rf"{MINE} returned \[0\]: it must return a dict"),
    ("return {v: 0, 7: 0}", rf"{MINE} must return a turn for vehicles \[2\], got one for "
                            r"\[2, 7\]"),
    ("return {v: 5}", rf"{MINE} returned turn 5 for vehicle 2 at \(row 55, col 55, "
                      r"heading 5\): not admissible"),
    ("state.density[0, 0] = 1.0", r"planner 'mine' \(Mine.plan\) at step 0 \(vehicles \[2\]\) "
                                  r"wrote to the "
                                  r"state, which is read-only"),
    ("state.positions[v] = 0", r"wrote to the state, which is read-only"),
    ("raise SystemExit(0)", r"planner 'mine' \(Mine.plan\) at step 0 \(vehicles \[2\]\) called "
                            r"sys.exit\(0\)"),
]


@pytest.fixture(autouse=True)
def _consent(monkeypatch):
    from hmapsearch.planners import base, registry

    monkeypatch.setenv("HMAPSEARCH_ALLOW_CODE", "1")
    yield
    base._REGISTRY.pop("mine", None)  # each case registers its own planner "mine"
    registry._IMPORTED.clear()


@pytest.mark.parametrize(("body", "match"), CASES, ids=[c[0][:20] for c in CASES])
def test_a_bad_plan_is_one_error_naming_planner_vehicle_and_value(tmp_path, body, match):
    setup = build_setup(load_scenario(write_planner(tmp_path, body)))
    with pytest.raises(HmapsearchError, match=match):
        run_trial(setup, 0)


def test_a_bad_plan_in_a_pool_worker_is_one_line_and_mc_exits_2(tmp_path):
    sc = write_planner(tmp_path, "if state.k == 3:\n    return {v: 1.7}\nreturn {v: 0}")
    assert_one_line(cli("mc", sc, "--trials", "16", "--workers", "2", "--no-progress",
                        "--store", tmp_path / "s.sqlite"),
                    "planner 'mine' (Mine.plan) returned turn 1.7 for vehicle 2")


def _planner_class(folder, methods: str, params: str = ""):
    """A module ``mine.py`` whose class ``Mine`` (planner ``mine``) has ``methods`` (class body
    code) besides a plan that goes straight on, and a scenario using it with ``params``."""
    (folder / "mine.py").write_text(
        "from hmapsearch.planners import Planner\n"
        "class Mine(Planner, name='mine'):\n"
        "    def plan(self, state):\n"
        "        return {v: 0 for v in state.controlled}\n"
        + "".join(f"    {line}\n" for line in methods.splitlines()))
    sc = folder / "mine.toml"
    sc.write_text('name = "mine"\n[planner]\nname = "mine"\nmodule = "mine.py"\n'
                  f'[planner.params]\n{params}\n[run]\nmax_steps = 20\n')
    return sc


METHODS = [
    ("def __init__(self, k=0):\n    raise ValueError(f'k must be >= 0, got {k}')", "k = -1",
     r"planner 'mine' \(Mine.__init__\) raised ValueError: k must be >= 0, got -1 "
     r"\(at mine.py:\d+\) \(planner.params \{'k': -1\}\)"),
    ("def __init__(self):\n    raise KeyError('x')", "",
     r"planner 'mine' \(Mine.__init__\) raised KeyError: 'x' \(at mine.py:\d+\) "
     r"\(planner.params \{\}\)"),
    ("def __init__(self):\n    raise SystemExit(3)", "",
     r"planner 'mine' \(Mine.__init__\) called sys.exit\(3\)"),
    ("", "speed = 7", r"planner 'mine' \(Mine.__init__\) raised TypeError: Mine\(\) takes no "
                      r"arguments \(planner.params \{'speed': 7\}\)$"),
    ("def reset(self, setup, rng):\n    raise RuntimeError('no reset today')", "",
     r"planner 'mine' \(Mine.reset\) raised RuntimeError: no reset today \(at mine.py:\d+\)"),
    ("@property\ndef prediction_steps(self):\n    return 1 // 0", "",
     r"planner 'mine' \(Mine.prediction_steps\) raised ZeroDivisionError"),
    ("from hmapsearch.planners.simple import RandomPlanner\ncompiled = RandomPlanner.compiled\n"
     "def kernel_params(self, setup):\n    raise OSError('no args')", "",
     r"planner 'mine' \(Mine.kernel_params\) raised OSError: no args"),
]


@pytest.mark.parametrize(("methods", "params", "match"), METHODS,
                         ids=["init-ValueError", "init-KeyError", "init-exit", "init-TypeError",
                              "reset", "prediction_steps", "kernel_params"])
def test_whatever_a_planner_method_raises_is_one_error_naming_class_and_method(
        tmp_path, methods, params, match):
    with pytest.raises(HmapsearchError, match=match):
        run_trial(build_setup(load_scenario(_planner_class(tmp_path, methods, params))), 0)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_raising_reset_or_constructor_is_one_line_and_exit_2_in_workers_too(tmp_path,
                                                                             workers):
    sc = _planner_class(tmp_path, "def reset(self, setup, rng):\n    raise RuntimeError('no')")
    assert_one_line(cli("mc", sc, "--trials", "4", "--workers", workers, "--no-progress",
                        "--store", tmp_path / "s.sqlite"),
                    "planner 'mine' (Mine.reset) raised RuntimeError: no (at mine.py:")
    sc = _planner_class(tmp_path, "def __init__(self, k=0):\n    raise ValueError('bad k')",
                        "k = 1")
    assert_one_line(cli("mc", sc, "--trials", "4", "--workers", workers, "--no-progress",
                        "--store", tmp_path / "s2.sqlite"),
                    "planner 'mine' (Mine.__init__) raised ValueError: bad k (at mine.py:",
                    "(planner.params {'k': 1})")


def test_a_raising_planner_in_the_env_policy_is_one_error(tmp_path):
    from hmapsearch.env import PlannerPolicy, evaluate, search_v0

    sc = load_scenario(_planner_class(tmp_path, "def reset(self, setup, rng):\n"
                                                "    raise RuntimeError('no')"))
    env = search_v0.parallel_env(sc)
    with pytest.raises(HmapsearchError, match=r"planner 'mine' \(Mine.reset\) raised "
                                              r"RuntimeError: no"):
        evaluate(env, PlannerPolicy("mine"), 1)
