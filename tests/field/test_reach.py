import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from field_helpers import ROAD_E, ROAD_LAT, ROAD_W, road_mission

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.check import check, check_count, quarter_steps
from hmapsearch.field.mission import load_mission
from hmapsearch.field.plan import plan_mission
from hmapsearch.field.reach import Walk, forecast_of, survival, walk
from hmapsearch.target import ROAD, direction_table


def test_rest_of_world_bookkeeping_by_hand():
    # four walkers, pd = 0.5: walker 0 looked at in steps 0 and 1, walker 1 in step 1,
    # walker 2 looked at in step 0 and off the map from step 1, walker 3 off the map at launch
    seen = np.array([[True, False, True, False], [True, True, False, False]])
    fc = forecast_of(*survival(Walk(seen=seen, gone=np.array([-1, -1, 1, 0])), 0.5), 4)
    # step 0: weights 0.5 1 0.5 1 (sum 3); off the map: walker 3 (1)
    # step 1: weights 0.25 0.5 0.5 1 (sum 2.25); off the map: walkers 2 and 3 (1.5)
    np.testing.assert_allclose(fc.success, [1 - 3 / 4, 1 - 2.25 / 4])
    np.testing.assert_allclose(fc.q, [1 - 3 / 4, 1 - 2.25 / 3])
    np.testing.assert_allclose(fc.rest, [1 / 3, 1.5 / 2.25])
    # the look at step 1 lowered the on-map mass only: the rest of world kept its 1.5 and
    # its share rose when renormalised


def test_a_walker_leaves_through_the_edge_and_is_not_seen_after():
    # a 3 x 5 map, all hospitable; one walker at x = 2.5 driving east (the only direction) at
    # one cell a step: x = 2.5, 3.5, 4.5 at steps 0-2, then off the map (5.5) from step 3.
    # A UAV sits on row 1 at columns 3, 3, 4, 4, 4 (footprint one cell).
    h = np.ones((3, 5))
    paths = np.array([[[1, 3]], [[1, 3]], [[1, 4]], [[1, 4]], [[1, 4]]], dtype=np.int64)
    seen = np.zeros((5, 1), dtype=np.bool_)
    gone, cell = np.empty(1, dtype=np.int64), np.empty((3, 1), dtype=np.int64)
    walk(h, direction_table(np.array([0.0])), np.array([2.5]), np.array([1.5]),
         np.array([1.0]), 0, 0.0, paths, 1, ROAD, np.random.default_rng(0), seen, gone,
         np.array([0, 1, 4]), cell)
    assert seen[:, 0].tolist() == [False, True, True, False, False]
    assert gone.tolist() == [3]
    # at step 0 x = 2.5, at step 1 x = 3.5 (row 1); off the map from step 3
    assert cell[:, 0].tolist() == [1 * 5 + 2, 1 * 5 + 3, -1]
    fc = forecast_of(*survival(Walk(seen=seen, gone=gone), 1.0), 1)
    np.testing.assert_allclose(fc.success, [0, 1, 1, 1, 1])


def test_a_sighting_wider_than_the_map_starts_its_walkers_on_hospitable_cells():
    """H > 0 only in two corners of a 3 x 3 map, the sighting in the middle cell (H = 0) with a
    Gaussian far wider than the map (1000 km, the most allowed): the draws almost never land,
    and every walker starts in a corner, about half in each (they started on the sighting's
    cell, off the roads)."""
    from types import SimpleNamespace

    from hmapsearch.field.reach import _starts

    h = np.zeros((3, 3))
    h[0, 0] = h[2, 2] = 1.0
    tm = SimpleNamespace(hmap=SimpleNamespace(values=h), lonlat_to_cell=lambda lon, lat: (1.5, 1.5))
    fm = SimpleNamespace(tm=tm, cell=50.0)
    mission = SimpleNamespace(sighting=SimpleNamespace(lonlat=(0.0, 0.0), sigma_m=1e6))
    x, y = _starts(mission, fm, 2000, np.random.default_rng(1))
    cells = h[y.astype(int), x.astype(int)]
    assert (cells > 0).all()
    assert abs(np.mean(x < 1) - 0.5) < 0.05  # 4.5 standard errors


def test_quarters():
    assert quarter_steps(8) == [1, 3, 5, 7]
    assert quarter_steps(1) == [0]


def test_check_of_a_static_target_under_the_uav_is_one(tmp_path):
    # the target stands still at the launch point (sigma 1 m: its cell), pd = 1: found at
    # step 0 in every simulated trial, and the forecast says the same
    m = load_mission(road_mission(tmp_path, target="speed_kmh = 0", sighting="minutes_ago = 0",
                                  uavs=f"launch = [[{(ROAD_W + ROAD_E) / 2}, {ROAD_LAT}]]"))
    m = dataclasses.replace(m, sighting=dataclasses.replace(m.sighting, sigma_m=1.0))
    plan = plan_mission(m)
    c = check(plan, 200, seed=3)
    assert c.simulated == [1.0] * len(c.steps) and c.stderr == [0.0] * len(c.steps)
    assert c.predicted == [1.0] * len(c.steps)
    assert plan.rest is not None and plan.rest[0] == 0.0


def test_check_agrees_with_the_forecast_on_the_road(tmp_path):
    plan = plan_mission(load_mission(road_mission(tmp_path)))
    c = check(plan, 1000, seed=5)
    for p, s, se in zip(c.predicted, c.simulated, c.stderr, strict=True):
        assert abs(p - s) <= 4 * se + 0.01


RINGS = "speed_kmh = [1, 4]\nmotion = \"random-heading\"\ndistance_rings_km = [0.5, 1.0, 1.8, 3.5]"


def test_rings_walkers_start_at_launch_from_the_rings_density(tmp_path):
    """With distance rings the walkers start at launch from the rings' density (their rest of
    world off the map), not from the sighting's Gaussian walked over the time since: their
    cells at launch follow the density within sampling error."""
    from field_helpers import SYNTH

    from hmapsearch.field.geomap import field_map
    from hmapsearch.field.reach import walk_targets
    from hmapsearch.field.rings import ring_density
    from hmapsearch.field.timing import timing

    path = tmp_path / "m.toml"
    path.write_text(SYNTH.replace('speed_kmh = [3, 5]\nmotion = "road"', RINGS),
                    encoding="utf-8")
    m = load_mission(path)
    m = m.with_launch(m.times()[1])
    fm = field_map(m)
    t = timing(m, fm)
    p, rest = ring_density(m, fm)
    n = 20_000
    w = walk_targets(m, fm, t, np.full((3, 1, 2), -(10**6), dtype=np.int64), n,
                     np.random.default_rng(4))
    assert 0.05 < rest < 0.2
    away = w.cell[0] < 0
    assert abs(away.mean() - rest) < 4 * np.sqrt(rest * (1 - rest) / n)
    assert (w.gone[away] == 0).all() and (w.gone[~away] != 0).all()
    # the mass of the rings' inner disc (25 % of the whole target, on the map) at launch
    col, row = fm.tm.lonlat_to_cell(*m.sighting.lonlat)
    rr, cc = np.divmod(w.cell[0][~away], fm.shape[1])
    d = np.hypot(rr + 0.5 - row, cc + 0.5 - col) * fm.cell
    gy, gx = np.indices(fm.shape)
    inner = np.hypot(gy + 0.5 - row, gx + 0.5 - col) * fm.cell < 1000.0
    share = (1 - rest) * p[inner].sum()
    assert abs((d < 1000.0).sum() / n - share) < 4 * np.sqrt(share * (1 - share) / n)


def test_check_agrees_with_the_forecast_under_distance_rings(tmp_path):
    """A rings mission's check draws its targets from the rings, as its forecast does (it drew
    them from the sighting walked over the time since, 20-37 points off the forecast)."""
    from field_helpers import SYNTH

    path = tmp_path / "m.toml"
    path.write_text(SYNTH.replace('speed_kmh = [3, 5]\nmotion = "road"', RINGS),
                    encoding="utf-8")
    plan = plan_mission(load_mission(path))
    assert plan.rest is not None and plan.rest_launch > 0.05
    assert plan.rest[-1] > plan.rest[0]  # walkers leave the map over the sortie
    c = check(plan, 1000, seed=5)
    for p, s, se in zip(c.predicted, c.simulated, c.stderr, strict=True):
        assert abs(p - s) <= 4 * se + 0.01


@pytest.mark.parametrize("bad", ["0", "-3", "1.5", "x", "", "10000001", True])
def test_bad_check_counts(bad):
    with pytest.raises(HmapsearchError, match="--check must be a whole number"):
        check_count(bad)


@pytest.mark.parametrize(("argv", "expected"), [
    (["--check", "0"], "--check must be a whole number of targets from 1 to 10000000, got '0'"),
    (["--check", "many"], "--check must be a whole number"),
    (["--check", "10", "--check-seed", "-1"], "--check-seed must be a whole number >= 0"),
    (["--check", "10", "--check-seed", "1_000"], "--check-seed must be a whole number >= 0"),
    (["--check", "10", "--check-seed", "+3"], "--check-seed must be a whole number >= 0"),
])
def test_bad_check_on_the_command_line_is_one_line(tmp_path, argv, expected):
    road_mission(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "plan", "mission.toml",
                           "--out", "out", *argv], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and expected in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_plans_regions_hold_their_share_of_independent_walkers(tmp_path):
    """The 50 % and 90 % regions of the density a plan writes and draws, at launch and at the
    end of the sortie, hold about 50 % and 90 % of walkers drawn with another seed (given no
    find before that step, on the map). The planner's diffusion, wider than the target it
    describes, held 83 % in its 50 % region here."""
    from field_helpers import SYNTH

    from hmapsearch.field.reach import walk_targets

    path = tmp_path / "m.toml"
    path.write_text(SYNTH, encoding="utf-8")
    plan = plan_mission(load_mission(path))
    ks = sorted(plan.densities)
    w = walk_targets(plan.mission, plan.fmap, plan.walk_timing, plan.walk_paths, 4000,
                     np.random.default_rng(17), at=ks)
    pd = plan.mission.uavs.pd
    for j, k in enumerate((ks[0], ks[-1])):
        p = plan.densities[k].ravel()
        cell = w.cell[0 if j == 0 else -1]
        weight = (1.0 - pd) ** w.seen[:k].sum(axis=0)
        on = cell >= 0
        order = np.sort(p)[::-1]
        for level, (lo, hi) in ((0.5, (0.44, 0.56)), (0.9, (0.86, 0.94))):
            threshold = order[min(np.searchsorted(np.cumsum(order), level), order.size - 1)]
            inside = p[cell[on]] >= threshold
            held = float((weight[on] * inside).sum() / weight[on].sum())
            assert lo <= held <= hi, (k, level, held)
