"""The fixed example database: every case the fuzz suite (or the hardening report it keeps
fixed) found failing, kept as an explicit example and run on every ``make test``.

Each example names what it found. Those marked *issue 17 item N* are repros of that issue's
items; the rest were found by this suite. The generating tests (the other files) run their own
strategies; these run only the examples.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import Phase, example, given, settings
from hypothesis import strategies as st
from layersgen import ROAD_LAT, ROAD_LONLAT, ROAD_W
from missiongen import INSIDE, ORIGIN, SMALL_MAP, check_mission, mission
from scenariogen import scenario
from test_fuzz_env import calls, run_sequence
from test_fuzz_scenario import check_scenario

EXPLICIT = settings(phases=[Phase.explicit])


def _mission(name="fz", sighting=None, uavs=None, **tables):
    data = {"name": name,
            "sighting": {"lonlat": list(INSIDE), "minutes_ago": 2.0, **(sighting or {})},
            "map": {"scenario": "small.toml", "origin_lonlat": list(ORIGIN)},
            "uavs": {"launch": [list(ORIGIN)], "speed_ms": 10.0, "altitude_m": 30.0,
                     "footprint_m": 50.0, "endurance_min": 1.0,
                     "launch_time": "2024-06-01T10:00:00Z", **(uavs or {})}, **tables}
    return data, {"small.toml": SMALL_MAP}


def _road_mission(name="fz", uavs=None):
    from layersgen import road_geojson

    files = {"road.geojson": road_geojson(),
             "layers.toml": '"grid" = { "cell" = 10.0, "margin" = 100.0 }\n'
                            '[roads]\nfile = "road.geojson"\n[combine]\noffroad = false\n'}
    data = {"name": name, "sighting": {"lonlat": list(ROAD_LONLAT), "minutes_ago": 5.5},
            "map": {"layers": "layers.toml"},
            "uavs": {"launch": [[ROAD_W - 0.001, ROAD_LAT]], "speed_ms": 10.0,
                     "altitude_m": 30.0, "footprint_m": 50.0, "endurance_min": 0.8,
                     "launch_time": "2024-06-01T10:00:00Z", **(uavs or {})}}
    return data, files


def _scenario(kind="cross", name="fz", **tables):
    data = {"name": name, "map": {"kind": kind, "n": 20}, "run": {"max_steps": 30},
            **tables}
    return data, {}


# ---------------------------------------------------------------------------- scenarios
@EXPLICIT
# issue 17 item 1: an accepted target.speed = 0 hung the compiled loop (cross map)
@example(case=_scenario("cross", target={"speed": 0.0}), command="mc", trials=1)
@example(case=_scenario("three_roads", target={"speed": 0, "motion": "random-heading"}),
         command="mc", trials=1)
# issue 17 item 2: run wrote out/<name> with the name unsanitised, outside out/
@example(case=_scenario(name="/../../@ROOT@/x"), command="run-default-out", trials=1)
@example(case=_scenario(name="../../../escaped"), command="run-default-out", trials=1)
# found here: an integer where a float is read (pd = 1, pfa = 0, speed = 1) compiled the trial
# loop again, minutes per process before the first trial
@example(case=_scenario("cross", vehicles={"pd": 1, "pfa": 0}, target={"speed": 1}),
         command="mc", trials=1)
@given(case=scenario(), command=st.just("mc"), trials=st.just(1))
def test_scenario_cases_found_so_far(warm, case, command, trials):
    check_scenario(case[0], case[1], command, trials)


# ---------------------------------------------------------------------------- missions
@EXPLICIT
# issue 17 item 4: a name with a control character broke the KML writer
@example(case=_mission(name="a\x00b"), default_out=False)
@example(case=_mission(name="a\x01b"), default_out=False)
# issue 17 item 2: plan wrote out/plan-<name> with the name unsanitised
@example(case=_mission(name="/../../@ROOT@/x"), default_out=True)
# issue 17 item 3: an old sighting ran unbounded (1e300: an OverflowError)
@example(case=_mission(sighting={"minutes_ago": 1e300}), default_out=False)
# found here: a one-step sortie (footprint wider than the flight) warned of singular x
# limits in the success figure, and a name with glyphs the font lacks warned per glyph
@example(case=_road_mission(name=":ë\U00056dd83f\x91\x9eÎ",
                            uavs={"altitude_m": 5e-324, "footprint_m": 447}),
         default_out=False)
# found here: uavs.pd = 1 (an integer) compiled the plan's kernels again
@example(case=_mission(uavs={"pd": 1}), default_out=False)
@given(case=mission(), default_out=st.just(False))
def test_mission_cases_found_so_far(warm, case, default_out):
    pytest.importorskip("rasterio")
    check_mission(case[0], case[1], default_out)


# ---------------------------------------------------------------------------- env
@EXPLICIT
# issue 17 item 9: step(None) was a TypeError; reset(seed=True) was accepted
@example(seq=[("reset", None, None), ("step", None)])
@example(seq=[("reset", True, None)])
@example(seq=[("reset", 0, None), ("step", {"uav_0": 3, "uav_1": 3, "uav_9": 3})])
# found here: agent_of(object) was a TypeError, and so was reset(options=nan)
@example(seq=[("reset", 3, math.nan)])
@example(seq=[("agent_of", object), ("agent_of", "0"), ("agent_of", 1.5)])
@given(seq=calls())
def test_env_cases_found_so_far(seq):
    pytest.importorskip("pettingzoo")
    out = run_sequence(seq)
    assert not out.timed_out and out.code == 0, f"{seq}\n{out.stderr[-2000:]}"
