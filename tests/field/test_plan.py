import dataclasses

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
    plan = plan_mission(load_mission(road_mission(tmp_path)))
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
    assert t.steps == 96  # 4 min / 2.5 s
    assert t.elapsed_steps == pytest.approx(120.0)  # 5 min before launch
    assert t.v_cells[1] == pytest.approx(3 / 3.6 * 2.5 / 25)
    # the sortie's sigma gives the straight-line variance at its end: kappa v^2 t^2 / 2 growth
    v2 = (m.target.rms_ms * 2.5 / 25) ** 2
    assert t.sigma**2 * t.steps == pytest.approx(2.0 * v2 * ((120 + 96) ** 2 - 120**2) / 2)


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
        tol = 2e-3 if pd == 1.0 else 1e-9
        np.testing.assert_allclose(plan.success, expected, atol=tol)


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
    with_target = dataclasses.replace(setup, target_present=True)
    r = run_trial(with_target, 0, record=True)
    assert r.found and np.all(r.target_path >= 0)


# ---------------------------------------------------------------------------- long spreads
def test_an_old_sighting_is_refused_before_the_spread_naming_the_time_it_covers(tmp_path):
    from hmapsearch.errors import HmapsearchError

    # 10 000 min at 25 m cells and 2.5 s steps: 240 000 steps, ~2e10 sub-step cell updates
    m = load_mission(road_mission(tmp_path, sighting="minutes_ago = 10000"))
    with pytest.raises(HmapsearchError, match=r"6\.94 days before the launch at "
                       r"2024-06-01T10:00:00Z: spreading the density over that time: 240000 "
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
