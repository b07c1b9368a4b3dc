"""Class 7, planners of one's own: whatever ``plan`` raises or returns, the user gets one line
naming the planner, the vehicle (or the vehicles, at a step) and the value."""

from __future__ import annotations

import pytest
from faultkit import assert_one_line, cli, write_planner

from hmapsearch.errors import HmapsearchError
from hmapsearch.scenario import load_scenario
from hmapsearch.sim import build_setup, run_trial

CASES = [
    ("raise ZeroDivisionError('boom')",
     r"planner 'mine' at step 0 \(vehicles \[2\]\) raised ZeroDivisionError: boom "
     r"\(at mine.py:5\)"),
    ("return {v: float('nan')}", r"planner 'mine' returned turn nan for vehicle 2"),
    ("return {v: 'left'}", r"planner 'mine' returned turn 'left' for vehicle 2"),
    ("return {v: None}", r"planner 'mine' returned turn None for vehicle 2"),
    ("return {v: True}", r"planner 'mine' returned turn True for vehicle 2"),
    ("return None", r"planner 'mine' returned None from plan\(\): it must return a dict"),
    ("return [0]", r"planner 'mine' returned \[0\] from plan\(\)"),
    ("return {v: 0, 7: 0}", r"must return a turn for vehicles \[2\], got one for \[2, 7\]"),
    ("return {v: 5}", r"planner 'mine' returned turn 5 for vehicle 2 at \(row 55, col 55, "
                      r"heading 5\): not admissible"),
    ("state.density[0, 0] = 1.0", r"planner 'mine' at step 0 \(vehicles \[2\]\) wrote to the "
                                  r"state, which is read-only"),
    ("state.positions[v] = 0", r"wrote to the state, which is read-only"),
    ("raise SystemExit(0)", r"planner 'mine' at step 0 \(vehicles \[2\]\) called sys.exit\(0\)"),
]


@pytest.fixture(autouse=True)
def _consent(monkeypatch):
    from hmapsearch.planners import base

    monkeypatch.setenv("HMAPSEARCH_ALLOW_CODE", "1")
    yield
    base._REGISTRY.pop("mine", None)  # each case registers its own planner "mine"
    base._IMPORTED.clear()


@pytest.mark.parametrize(("body", "match"), CASES, ids=[c[0][:20] for c in CASES])
def test_a_bad_plan_is_one_error_naming_planner_vehicle_and_value(tmp_path, body, match):
    setup = build_setup(load_scenario(write_planner(tmp_path, body)))
    with pytest.raises(HmapsearchError, match=match):
        run_trial(setup, 0)


def test_a_bad_plan_in_a_pool_worker_is_one_line_and_mc_exits_2(tmp_path):
    sc = write_planner(tmp_path, "if state.k == 3:\n    return {v: 1.7}\nreturn {v: 0}")
    assert_one_line(cli("mc", sc, "--trials", "16", "--workers", "2", "--no-progress",
                        "--store", tmp_path / "s.sqlite"),
                    "planner 'mine' returned turn 1.7 for vehicle 2")
