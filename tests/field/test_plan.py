from pathlib import Path

import numpy as np
import pytest
from field_helpers import road_mission

from hmapsearch.field.geomap import field_map
from hmapsearch.field.mission import load_mission
from hmapsearch.field.plan import (
    plan_mission,
    plan_setup,
    sighting_density,
    spread,
    success_curve,
    timing,
)
from hmapsearch.sim import run_trial


def test_straight_road_is_covered_and_success_reaches_one(tmp_path):
    # no reserve: 6 min for the take-off, the search of the 650 m road and the way home
    path = road_mission(tmp_path, extra="reserve_min = 0")
    path.write_text(path.read_text().replace("endurance_min = 4", "endurance_min = 6"))
    plan = plan_mission(load_mission(path))
    h = plan.fmap.tm.hmap.values
    road = np.argwhere(h > 0)
    assert 20 <= len(road) <= 60  # the 650 m road at 25 m cells, a cell or two wide
    seen = {tuple(c) for c in plan.paths.reshape(-1, 2)}
    assert all(tuple(c) in seen for c in road)  # the plan covers the whole segment
    assert plan.success[-1] > 0.97  # the target cannot have left it
    assert np.all(np.diff(plan.success) >= -1e-12) and plan.success[0] >= 0
    assert plan.time_to(0.9) is not None
    # the density never left the road, before or after launch
    assert plan.p_launch[h == 0].sum() == 0.0
    for d in plan.densities.values():
        assert d[h == 0].sum() == 0.0 and d.sum() == pytest.approx(1.0)


def test_derived_scales(tmp_path):
    m = load_mission(road_mission(tmp_path))
    fm = field_map(m)
    t = timing(m, fm)
    assert fm.cell == 25.0 and t.step_s == pytest.approx(2.5)  # 25 m at 10 m/s
    # the take-off: 30 m at 2.5 m/s = 12 s, then 12.3 m to the launch cell's centre at 10 m/s
    # (the launch point 55 m west of the road's end): 13.2 s, in whole seconds 14 s
    assert t.takeoff_s == 14.0
    assert t.steps == 71  # (4 min - the 20 % reserve, 48 s - 14 s) / 2.5 s = 71.2
    assert t.elapsed_steps == pytest.approx(120.0 + 14 / 2.5)  # 5 min before the search
    assert t.v_cells[1] == pytest.approx(3 / 3.6 * 2.5 / 25)
    # the sortie's sigma gives the straight-line variance at its end: kappa v^2 t^2 / 2 growth
    v2 = (m.target.rms_ms * 2.5 / 25) ** 2
    k0 = t.elapsed_steps
    assert t.sigma**2 * t.steps == pytest.approx(2.0 * v2 * ((k0 + 71) ** 2 - k0**2) / 2)


def test_density_before_launch_spreads_as_a_straight_driving_target(tmp_path):
    # on a road of 650 m the variance along it after t grows as v^2 t^2 (1-D, kappa = 2)
    m = load_mission(road_mission(tmp_path, target="speed_kmh = 1.5"))
    fm = field_map(m)
    t = timing(m, fm)
    p0 = sighting_density(m, fm)
    p = spread(p0, fm, m, t.tau(0.0, t.elapsed_steps), t.elapsed_steps)
    cols = np.arange(p.shape[1]) + 0.5

    def var(q):
        w = q.sum(axis=0)
        mu = (w * cols).sum()
        return (w * (cols - mu) ** 2).sum()

    v = 1.5 / 3.6 * t.step_s / t.cell_m
    expected = var(p0) + (v * t.elapsed_steps) ** 2
    assert var(p) == pytest.approx(expected, rel=0.05)


def test_success_is_the_bayes_probability_for_a_static_target(tmp_path):
    # a static target (speed 0) and a perfect sensor: P(found by K) = prior mass of the distinct
    # cells looked at by K; with pd = 0.5 (eps = 1 - pd on a road of one class, i.e. the
    # Bayes update) it is the sum of p0 (1 - 0.5^looks)
    for pd in (1.0, 0.5):
        m = load_mission(road_mission(tmp_path, target="speed_kmh = 0",
                                      sighting="minutes_ago = 0", extra=f"pd = {pd}"))
        plan = plan_mission(m)
        p0 = plan.p_launch
        looks = np.zeros(p0.shape)
        expected = []
        for k in range(plan.paths.shape[0]):
            for f in plan.flights:  # a UAV looks when it reaches a cell, on the flown clock
                for r, c in f.cells[f.steps == k]:
                    looks[r, c] += 1
            expected.append((p0 * (1.0 - (1.0 - pd) ** looks)).sum())
        # the success is the whole target's forecast from 20 000 walkers drawn from the
        # sighting's Gaussian (standard error at most 0.0035), the prior here that Gaussian
        # taken at the cells' centres
        np.testing.assert_allclose(plan.success, expected, atol=0.015)


def test_success_curve_formula():
    q = np.array([0.5, 0.5, 0.0, 1.0])
    np.testing.assert_allclose(success_curve(q), [0.5, 0.75, 0.75, 1.0])


def test_a_plan_has_no_simulated_target(tmp_path):
    m = load_mission(road_mission(tmp_path))
    fm = field_map(m)
    t = timing(m, fm)
    setup = plan_setup(m, fm, t, sighting_density(m, fm))
    assert setup.target_present is False
    for engine in ("compiled", "python"):
        r = run_trial(setup, 0, record=True, engine=engine)
        assert not r.found and r.k_detect is None
        assert np.all(r.target_path == -1.0)  # off the map: no look can cover it
    # the same trial with a target present does find it on this short road
    with_target = setup.replace(target_present=True)
    r = run_trial(with_target, 0, record=True)
    assert r.found and np.all(r.target_path >= 0)


# ---------------------------------------------------------------------------- long spreads
def test_an_old_sighting_is_refused_before_the_spread_naming_the_time_it_covers(tmp_path):
    from hmapsearch.errors import HmapsearchError

    # 10 000 min at 25 m cells and 2.5 s steps: 240 000 steps, ~2e10 sub-step cell updates
    m = load_mission(road_mission(tmp_path, sighting="minutes_ago = 10000"))
    with pytest.raises(HmapsearchError, match=r"6\.94 days before the search starts at "
                       r"2024-06-01T10:00:14Z: spreading the density over that time: 240006 "
                       r"steps .* more than the limit of 1e\+09.*HMAPSEARCH_MAX_CELL_UPDATES"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("HMAPSEARCH_MAX_CELL_UPDATES", "1e9")
            plan_mission(m)


def test_a_sighting_before_the_year_one_is_one_line(tmp_path):
    from hmapsearch.errors import HmapsearchError

    with pytest.raises(HmapsearchError, match=r"sighting.minutes_ago = 1e\+300 puts the "
                       "sighting before the year 1"):
        load_mission(road_mission(tmp_path, sighting="minutes_ago = 1e300"))


def test_the_sortie_runs_past_the_per_step_sub_step_limit_within_the_work_limit(tmp_path):
    # a target at the speed maximum of 400 km/h: the sortie needs more FTCS sub-steps a step
    # than a Monte Carlo trial may have (HMAPSEARCH_MAX_SUBSTEPS), but little work in all
    m = load_mission(road_mission(tmp_path, target="speed_kmh = 400",
                                  sighting="minutes_ago = 0.5"))
    fm = field_map(m)
    t = timing(m, fm)
    assert 2 * t.sigma**2 > 10_000
    plan = plan_mission(m, fmap=fm)
    assert plan.success[-1] > 0.0


# ---------------------------------------------------------------------------- whole sorties
def _shipped_fixed_wing(tmp_path, **uavs):
    from hmapsearch.config.catalog import resolve

    text = Path(resolve("examples/field-mission", what="mission")).read_text()
    for key, value in uavs.items():
        text = text.replace('vehicle = "fixedwing"', f'vehicle = "fixedwing"\n{key} = {value}')
    path = tmp_path / "fw.toml"
    path.write_text(text)
    return load_mission(path)


@pytest.mark.parametrize("finish", ['"rtl"', '"land"'])
def test_the_shipped_fixed_wing_example_fits_its_endurance_and_passes_the_plan_check(
        tmp_path, finish):
    import json

    from hmapsearch.export.plancheck import check_document
    from hmapsearch.field.outputs import write_outputs

    m = _shipped_fixed_wing(tmp_path, finish=finish)
    plan = plan_mission(m)
    assert m.uavs.vehicle == "fixedwing" and len(plan.sorties) == 2
    for s in plan.sorties:
        # take-off + search + return + the 20 % reserve within the 20 min
        assert s.reserve_s == pytest.approx(0.2 * 20 * 60)
        assert s.total_s <= 20 * 60 and s.search_s > 0 and s.return_s > 0
    assert sorted(s.altitude for s in plan.sorties) == [120.0, 130.0]  # a layer each
    write_outputs(plan, tmp_path / "out")
    for v in (1, 2):
        doc = json.loads((tmp_path / "out" / f"uav{v}.plan").read_text())
        assert check_document(doc) == []
        items = doc["mission"]["items"]
        assert items[0]["command"] == 22 and items[0]["params"][0] == 15.0  # minimum pitch
        want = [20] if finish == '"rtl"' else [189, 31, 21]
        assert [it["command"] for it in items[-len(want):]] == want
    meta = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert [b["fits"] for b in meta["budget"]] == [True, True]
    assert meta["altitude"]["reference"] == "launch point"  # the scenario map has no DEM


def test_the_success_curve_is_that_of_the_search_leg_flown(tmp_path):
    """The planned routes are the routes flown (cut to fit) and the curve is theirs: one
    value per step of the leg; the leg's budget fits the endurance with the way home."""
    from hmapsearch.field.budget import cell_xy, geometry, overshoots

    m = load_mission(road_mission(tmp_path))
    plan = plan_mission(m)
    t = plan.timing
    assert plan.paths.shape[0] == t.steps == len(plan.success) == len(plan.q)
    # each UAV's flown times (at its speed, a diagonal 1.41 cells) fit with the way home
    xys = [cell_xy(f.cells, plan.fmap.cell) for f in plan.flights]
    secs = [f.seconds for f in plan.flights]
    assert (overshoots(geometry(m, plan.fmap), xys, secs, t.takeoff_s) <= 1e-6).all()
    # the reserve (48 s) and the take-off are not searched: fewer steps than 4 min of them
    assert t.steps * t.step_s <= 4 * 60 - 48 - t.takeoff_s
    s = plan.sorties[0]
    assert s.search_s == pytest.approx(secs[0][-1]) and s.total_s <= 4 * 60


def test_plan_takes_allow_code_for_a_planner_module(tmp_path, monkeypatch):
    """A mission's ``planner.module`` runs with ``plan --allow-code`` (the refusal told the
    user to pass it, and ``plan`` refused the option)."""
    import json
    import uuid

    from hmapsearch.cli.main import main

    monkeypatch.delenv("HMAPSEARCH_ALLOW_CODE", raising=False)
    # the example planner under a name of this test's own (a name registers once a process)
    name = f"climber-{uuid.uuid4().hex[:8]}"
    text = (Path(__file__).parents[2] / "scenarios" / "examples" / "my_planner.py").read_text()
    assert '"density-climber"' in text
    (tmp_path / "my_planner.py").write_text(text.replace('"density-climber"', f'"{name}"'))
    mission = road_mission(tmp_path, extra=f'[planner]\nname = "{name}"\n'
                                            'module = "my_planner.py"')
    out = tmp_path / "out"
    assert main(["plan", str(mission), "--out", str(out), "--allow-code"]) == 0
    assert json.loads((out / "plan.json").read_text())["mission"]["planner"]["name"] == name
