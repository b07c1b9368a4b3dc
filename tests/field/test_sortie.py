"""The flown clock: each UAV reaches its cells at the step nearest its flown time; a mixed
team; the shipped fixed-wing and mixed-team examples."""

import json
import math

import numpy as np
import pytest
from field_helpers import ROAD_LAT, ROAD_W, road_mission

from hmapsearch.config.catalog import shipped
from hmapsearch.field.flight import (
    FLYABLE,
    fillet_curve,
    tightest_radius,
    turn_radius,
    waypoints_xy,
)
from hmapsearch.field.mission import load_mission
from hmapsearch.field.plan import plan_mission, summary
from hmapsearch.field.sortie import arrival_step, drift_seconds


def test_arrival_steps_round_half_up():
    assert [arrival_step(s, 5.0) for s in (0.0, 2.49, 2.5, 7.07, 12.5)] == [0, 0, 1, 1, 3]


def _team(tmp_path):
    # two multirotors on the road: 10 m/s with a 25 m footprint, 5 m/s with a 75 m one
    launch = f"[{ROAD_W - 0.001}, {ROAD_LAT}]"
    uavs = (f"[[uavs.aircraft]]\nlaunch = {launch}\n"
            f"[[uavs.aircraft]]\nlaunch = [{ROAD_W - 0.0005}, {ROAD_LAT}]\nspeed_ms = 5\n"
            "footprint_m = 75\n")  # launch points 27 m apart: the separation holds
    text = road_mission(tmp_path).read_text().replace(f"launch = [{launch}]\n", "")
    path = tmp_path / "mission.toml"
    path.write_text(text + "\n" + uavs, encoding="utf-8")
    return load_mission(path)


def test_a_slower_uav_reaches_its_cells_on_its_own_clock(tmp_path):
    plan = plan_mission(_team(tmp_path))
    t = plan.timing
    assert t.step_s == pytest.approx(2.5)  # one 25 m cell at the fastest, 10 m/s
    for f, speed in zip(plan.flights, (10.0, 5.0), strict=True):
        d = np.hypot(*np.diff(f.cells, axis=0).T)
        # the flown times: 25 m (or 35.4 m diagonally) per move at the UAV's speed
        np.testing.assert_allclose(np.diff(f.seconds), d * 25.0 / speed)
        np.testing.assert_array_equal(f.steps, np.floor(f.seconds / 2.5 + 0.5))
    slow = plan.flights[1]
    straight = np.hypot(*np.diff(slow.cells, axis=0).T) == 1.0
    assert np.all(np.diff(slow.steps)[straight] == 2)  # 5 s a cell: every second step
    assert drift_seconds(plan.flights, t.step_s) <= t.step_s / 2 + 1e-9
    # the plan's cells follow the clock: each UAV is in the cell it last reached
    for v, f in enumerate(plan.flights):
        for c, k in zip(f.cells, f.steps, strict=True):
            assert tuple(plan.paths[k, v]) == tuple(c)
    # at the launch both look (the diffusion's own q): the 75 m footprint at 3 x 3 cells of 25 m
    r, c = plan.flights[1].cells[0]
    p = plan.p_launch
    assert plan.q_map[0] == pytest.approx(min(p[r - 1:r + 2, c - 1:c + 2].sum(), 1.0), rel=1e-9)
    assert "team: UAV 1 multirotor" in summary(plan)


@pytest.fixture(scope="module")
def fixed_wing(tmp_path_factory):
    from hmapsearch.field.outputs import write_outputs

    plan = plan_mission(load_mission(shipped("examples/field-mission")))
    out = tmp_path_factory.mktemp("fw")
    write_outputs(plan, out)
    return plan, out


def _plan_xy(plan, path):
    """The waypoints of a written ``.plan`` in metres from the map's south-west corner."""
    items = json.loads(path.read_text())["mission"]["items"]
    ll = np.array([(i["params"][5], i["params"][4]) for i in items
                   if i["command"] == 16])  # NAV_WAYPOINT: params 4, 5 are lat, lon
    col, row = plan.fmap.tm.lonlat_to_cell(ll[:, 0], ll[:, 1])
    return np.c_[col, row] * plan.fmap.cell


def test_the_fixed_wing_example_is_flyable_at_its_turn_radius(fixed_wing):
    plan, out = fixed_wing
    r = turn_radius(20.0, 30.0)
    text = summary(plan)
    assert f"turn radius {r:.1f} m; minimum turn radius flown {r:.1f} m" in text
    for v, f in enumerate(plan.flights):
        assert f.radius == pytest.approx(r)
        xy = _plan_xy(plan, out / f"uav{v + 1}.plan")
        # the file's waypoints are the flight's, to the rounding of 1e-8 degrees (a few mm:
        # on the legs of a few metres about a shallow arc, 0.1 % of the radius)
        exact = waypoints_xy(f)[:, :2]
        assert np.abs(xy - exact).max() < 5e-3
        # every pair of consecutive legs: the turns at r tangent to both fit on the leg
        # between them
        assert tightest_radius(exact) >= r - 1e-6
        # flown so, the route passes through the centre of every planned cell
        curve = fillet_curve(exact, r - 1e-6, 2.0)
        centres = (f.cells[:, ::-1] + 0.5) * plan.fmap.cell
        for cx, cy in centres:
            assert np.hypot(curve[:, 0] - cx, curve[:, 1] - cy).min() < 2.0
        # the time flown to each cell is its plan step's time, to half a step and the
        # re-timing through the bisector (at most a quarter of a diagonal): within one step
        bound = 2.5 + (FLYABLE - 1.0) * math.sqrt(2) * 5.0
        assert np.abs(f.steps * plan.timing.step_s - f.seconds).max() <= bound + 1e-9
        assert f.seconds[-1] <= 20 * 60  # within the endurance


def test_the_mixed_team_example_plans_and_replans(tmp_path):
    from hmapsearch.field.example import cut_tracks
    from hmapsearch.field.outputs import write_outputs
    from hmapsearch.field.replan import replan

    m = load_mission(shipped("examples/mixed-team"))
    fleet = m.uavs.fleet()
    assert len(fleet) == 3
    assert {a.speed_ms for a in fleet} == {12.0, 20.0}
    assert sorted({round(a.footprint_m) for a in fleet}) == [50, 150]
    plan = plan_mission(m)
    assert plan.fmap.cell == 50.0 and plan.timing.step_s == pytest.approx(2.5)
    assert [a.cells(50.0) for a in fleet] == [1, 1, 3]
    assert plan.flights[2].radius == pytest.approx(turn_radius(20.0, 35.0))
    for a, f in zip(fleet, plan.flights, strict=True):
        assert f.seconds[-1] <= a.endurance_min * 60 + 1e-9
    # each aircraft's own reserve (20 % of its own endurance) and its own cut of the leg:
    # take-off + search + return + reserve within its own endurance
    assert [s.reserve_s for s in plan.sorties] == pytest.approx([144.0, 144.0, 240.0])
    assert [s.endurance_s for s in plan.sorties] == [720.0, 720.0, 1200.0]
    for s in plan.sorties:
        assert s.total_s <= s.endurance_s + 1e-6
    # the fixed-wing searches on past the multirotors' cut (its endurance is 8 min longer)
    assert plan.sorties[2].search_s > max(s.search_s for s in plan.sorties[:2]) + 240
    # the multirotors reach a cell every 50 / 12 s (or 1.41 times that), 1.67 steps or more
    assert np.diff(plan.flights[0].steps).min() >= 1
    assert np.mean(np.diff(plan.flights[0].steps)) >= 50 / 12 / 2.5 - 0.1
    out = tmp_path / "plan"
    write_outputs(plan, out)
    docs = [json.loads((out / f"uav{v + 1}.plan").read_text())["mission"] for v in range(3)]
    assert [d["vehicleType"] for d in docs] == [2, 2, 1]
    assert [d["firmwareType"] for d in docs] == [12, 3, 12]
    assert [d["cruiseSpeed"] for d in docs] == [12.0, 12.0, 20.0]
    flown = cut_tracks(out / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:05:00Z")
    again = replan(out, flown, "2024-06-01T10:08:00Z")
    assert len(again.flights) == 3 and again.timing.step_s == pytest.approx(2.5)
    assert again.success[-1] > 0 and "re-plan: 3 flown track(s)" in again.notes[0]
    assert math.isfinite(drift_seconds(again.flights, 2.5))


@pytest.mark.parametrize(("line", "message"), [
    ("bank_deg = 0", "uavs.bank_deg must be > 0, got 0"),
    ("bank_deg = 90", "uavs.bank_deg must be < 90"),
])
def test_a_bad_bank_angle_is_one_line_and_exit_2(tmp_path, capsys, line, message):
    from hmapsearch.cli.main import main

    path = road_mission(tmp_path, extra=line)
    out = tmp_path / "out"
    assert main(["plan", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()
