"""The sortie from take-off to landing: legs, budget, 3-D separation (worked by hand)."""

import dataclasses
import math

import numpy as np
import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.budget import (
    GLIDE,
    Flown,
    Geometry,
    search_start,
    separated_sorties,
    sortie,
    to_point,
)
from hmapsearch.field.separation import (
    closest,
    conflicts,
    least_separation,
)


def _geometry(vehicle="multirotor", finish="rtl", launch=((0.0, 0.0),), alts=(50.0,),
              first=None, heading=((0.0, 1.0),), **pads):
    launch = np.array(launch, dtype=float)
    return Geometry(launch=launch, first=launch if first is None else np.array(first, float),
                    heading=np.array(heading, float), speeds=(10.0,) * len(launch),
                    vehicles=(vehicle,) * len(launch), finish=finish, altitudes=tuple(alts),
                    reserves=(120.0,) * len(launch), endurances=(600.0,) * len(launch),
                    **pads)


def test_a_multirotor_sortie_by_hand():
    # launch at (0, 0), first cell 30 m east, then 400 m east, 300 m north: home is 500 m away
    g = _geometry(first=((30.0, 0.0),))
    xy = np.array([[30.0, 0.0], [430.0, 0.0], [430.0, 300.0]])
    secs = np.array([0.0, 40.0, 70.0])  # 400 m and 300 m at 10 m/s
    t0 = search_start(g)
    assert t0 == 23.0  # climb 50 m at 2.5 m/s: 20 s, 30 m at 10 m/s: 3 s
    s = sortie(g, 0, 0, xy, secs, t0)
    assert s.takeoff_s == 23.0 and s.takeoff_m == pytest.approx(math.hypot(0, 50) + 30)
    assert s.search_s == 70.0 and s.search_m == pytest.approx(700.0)
    # the way home: 430 m x 300 m straight (52.4 s), then 50 m down at 1 m/s
    home = math.hypot(430.0, 300.0)
    assert s.return_s == pytest.approx(home / 10.0 + 50.0)
    assert s.return_m == pytest.approx(home + 50.0)
    assert s.total_s == pytest.approx(23.0 + 70.0 + home / 10.0 + 50.0 + 120.0)
    assert s.as_dict()["fits"] and s.hold_s == 0.0
    # the 3-D track: up, across, the search, home, down
    assert s.track[0].tolist() == [0.0, 0.0, 0.0, 0.0]
    assert s.track[1].tolist() == [20.0, 0.0, 0.0, 50.0]
    assert s.track[-1].tolist() == pytest.approx([s.total_s - 120.0, 0.0, 0.0, 0.0])


def test_a_lower_multirotor_holds_until_the_search_starts():
    g = _geometry(alts=(50.0, 60.0), launch=((0.0, 0.0), (1000.0, 0.0)),
                  heading=((0.0, 1.0), (0.0, 1.0)))
    t0 = search_start(g)
    assert t0 == 24.0  # the top layer: 60 m at 2.5 m/s
    s = sortie(g, 0, 0, g.first[:1], np.array([0.0]), t0)
    assert s.hold_s == pytest.approx(4.0)  # 50 m takes 20 s: it waits 4 s at its first cell


def test_a_fixed_wing_climbs_out_towards_the_sighting_and_lands_from_the_search_side():
    g = _geometry(vehicle="fixedwing", finish="land", alts=(60.0,))
    # climb 60 m at 3 m/s: 20 s at 10 m/s, 200 m north; then back to the first cell
    t0 = search_start(g)
    assert t0 == 40.0
    xy = np.array([[0.0, 0.0], [0.0, -500.0]])  # the search ends 500 m south of home
    s = sortie(g, 0, 0, xy, np.array([0.0, 50.0]), t0)
    assert s.takeoff_xy == pytest.approx((0.0, 200.0))
    # the approach: 30 m above home, 300 m out on the search's side (south)
    assert s.approach_xy == pytest.approx((0.0, -30.0 * GLIDE))
    # 200 m to the approach, a loiter from 60 m to 30 m at 2 m/s (15 s, 150 m flown), the
    # glide: 300 m out and 30 m down
    assert s.return_s == pytest.approx(20.0 + 15.0 + 30.0)
    assert s.return_m == pytest.approx(200.0 + 150.0 + math.hypot(300.0, 30.0))


def test_closest_approach_of_two_crossing_tracks():
    # a flies east along y = 0 at 10 m/s, b north along x = 50 at 10 m/s, 10 m higher:
    # both reach (50, 0) at t = 5 s, 10 m apart
    a = np.array([[0.0, 0.0, 0.0, 40.0], [10.0, 100.0, 0.0, 40.0]])
    b = np.array([[0.0, 50.0, -50.0, 50.0], [10.0, 50.0, 50.0, 50.0]])
    d, t = closest(a, b)
    assert d == pytest.approx(10.0) and t == pytest.approx(5.0)
    # b one second later: (10t - 50, 60 - 10t, -10) is least at t = 5.5: sqrt(25 + 25 + 100)
    b2 = b.copy()
    b2[:, 0] += 1.0
    d2, t2 = closest(a, b2)
    assert d2 == pytest.approx(math.sqrt(100.0 + 50.0)) and t2 == pytest.approx(5.5)


def _crossing_team():
    # two UAVs cross the same point at the same time: in layers 50 and 55 m, 5 m apart
    g = _geometry(alts=(50.0, 55.0), launch=((-500.0, 0.0), (0.0, -500.0)),
                  heading=((1.0, 0.0), (0.0, 1.0)))
    xys = [np.array([[-500.0, 0.0], [500.0, 0.0]]), np.array([[0.0, -500.0], [0.0, 500.0]])]
    secs = list(np.array([[0.0, 0.0], [100.0, 100.0]]).T)  # each UAV's flown times
    return g, xys, secs, search_start(g)


def test_a_conflict_no_layer_order_resolves_is_refused_in_one_line():
    g, xys, secs, t0 = _crossing_team()
    with pytest.raises(HmapsearchError) as err:
        separated_sorties(g, xys, secs, t0, 10.0, lambda x, y: f"({x:.0f}, {y:.0f})")
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("uavs.min_separation_m = 10: UAV 1 and UAV 2 come within 5.0 m")
    assert "near (0, 0)" in msg and "uavs.altitude_step_m" in msg
    # a 5 m separation holds
    team = separated_sorties(g, xys, secs, t0, 5.0, str)
    assert [s.layer for s in team] == [0, 1]


def test_a_conflict_is_resolved_by_another_layer_order():
    # UAV 2 lands at its home (0, 0) while UAV 1 passes over it. In layers 50 m / 60 m (the
    # first order) UAV 2 comes down from 60 m through UAV 1's 50 m just as UAV 1 passes
    # (t = 36 s: UAV 2's search ends at 25 s, home at 26 s, 10 m down at 1 m/s; UAV 1 holds
    # until the search starts at 24 s, then flies 120 m east at 10 m/s). Swapped, UAV 2
    # descends from 50 m and is at 40 m when UAV 1 passes at 60 m: 20 m apart.
    g = _geometry(alts=(50.0, 60.0), launch=((-120.0, 0.0), (0.0, 0.0)),
                  heading=((1.0, 0.0), (1.0, 0.0)))
    t0 = search_start(g)
    assert t0 == 24.0
    xys = [np.array([[-120.0, 0.0], [2000.0, 0.0]]), np.array([[0.0, 0.0], [10.0, 0.0]])]
    secs = list(np.array([[0.0, 0.0], [212.0, 1.0]]).T)
    first = [sortie(g, 0, 0, xys[0], secs[0], t0), sortie(g, 1, 1, xys[1], secs[1], t0)]
    c = conflicts(first, 10.0)
    assert len(c) == 1 and c[0].distance == pytest.approx(0.0, abs=1e-6)
    assert c[0].t == pytest.approx(36.0)
    team = separated_sorties(g, xys, secs, t0, 10.0, str)
    assert [s.layer for s in team] == [1, 0]
    assert not conflicts(team, 10.0)
    # 20 m apart at t = 36 s, a little less just before (UAV 1 at 10 m/s across, UAV 2 at
    # 1 m/s down): the distance of a line from a point, 20 * 10 / sqrt(101)
    assert closest(team[0].track, team[1].track)[0] == pytest.approx(200.0 / math.sqrt(101.0))


def test_uavs_from_one_launch_point_take_off_and_land_in_turn():
    # two multirotors from (0, 0), 30 s apart; layers 50 and 60 m; first cell over the pad
    g = _geometry(alts=(50.0, 60.0), launch=((0.0, 0.0), (0.0, 0.0)),
                  heading=((0.0, 1.0), (0.0, 1.0)), pad=(0, 0), delays=(0.0, 30.0),
                  interval=30.0)
    t0 = search_start(g)
    assert t0 == 54.0  # UAV 2 off at 30 s, 60 m up at 2.5 m/s: 24 s
    xys = [np.array([[0.0, 0.0], [400.0, 0.0]])] * 2
    secs = [np.array([0.0, 40.0])] * 2
    team = separated_sorties(g, xys, secs, t0, 10.0, str)
    # UAV 1 in the lower layer would hover over the pad at 50 m while UAV 2 climbs through
    # it: the first to take off flies the upper layer
    assert [s.layer for s in team] == [1, 0]
    a, b = team
    assert b.takeoff_at_s == 30.0 and b.track[0].tolist() == [30.0, 0.0, 0.0, 0.0]
    assert b.takeoff_s == 24.0 and b.hold_s == pytest.approx(4.0)  # 50 m in 20 s, then waits
    assert a.takeoff_s == 54.0 and a.hold_s == pytest.approx(30.0)
    # both home at 54 + 40 + 40 = 134 s; UAV 2 down from 50 m at 184 s; UAV 1 would be down
    # from 60 m at 194 s, less than 30 s later: it holds 20 s over the pad, down at 214 s
    assert b.land_hold_s == 0.0 and b.track[-1, 0] == pytest.approx(184.0)
    assert a.land_hold_s == pytest.approx(20.0) and a.track[-1, 0] == pytest.approx(214.0)
    assert a.return_s == pytest.approx(40.0 + 20.0 + 60.0)
    assert a.total_s == pytest.approx(54.0 + 40.0 + 120.0 + 120.0)
    assert a.as_dict()["land_hold_s"] == 20.0 and b.as_dict()["takeoff_at_s"] == 30.0
    # in the air they keep 10 m: UAV 2 climbs to 50 m under UAV 1 hovering at 60 m
    assert least_separation(team) == pytest.approx(10.0)
    assert "off at +30 s from a shared launch point" in b.line()
    # taking off together from the one point: refused in one line
    g0 = _geometry(alts=(50.0, 60.0), launch=((0.0, 0.0), (0.0, 0.0)),
                   heading=((0.0, 1.0), (0.0, 1.0)), pad=(0, 0), delays=(0.0, 0.0),
                   interval=0.0)
    with pytest.raises(HmapsearchError, match=r"come within 0.0 m .* 0.0 min after"):
        separated_sorties(g0, xys, secs, search_start(g0), 10.0, lambda x, y: "here")



def test_a_fixed_wing_budget_flies_its_curves_worked_by_hand():
    # 20 m cells, turn radius 20 m, 10 m/s; launch at the first cell's centre (10, 10), the
    # sighting east: the climb-out (60 m at 3 m/s: 20 s) ends 200 m east, at (210, 10)
    g = Geometry(launch=np.array([[10.0, 10.0]]), first=np.array([[10.0, 10.0]]),
                 heading=np.array([[1.0, 0.0]]), speeds=(10.0,), vehicles=("fixedwing",),
                 finish="rtl", altitudes=(60.0,), reserves=(120.0,), endurances=(600.0,),
                 radii=(20.0,))
    straight_g = dataclasses.replace(g, radii=())
    # the search leg: one move from cell (0, 0) flying east to cell (1, 1) flying north, a
    # quarter circle of radius 20 m about (10, 30): 10 pi m (the straight line: 20 sqrt 2)
    xy = np.array([[10.0, 10.0], [30.0, 30.0]])
    secs = np.array([0.0, math.pi])
    leg = Flown(psi0=0.0, psi_end=math.pi / 2, metres=10 * math.pi)
    curved = sortie(g, 0, 0, xy, secs, 60.0, flown=leg)
    straight = sortie(straight_g, 0, 0, xy, secs, 60.0)
    # take-off: back from (210, 10) to (10, 10), flying east again: a half turn (20 pi), 200 m
    # west, a half turn: 200 + 40 pi m instead of 200 m
    assert curved.takeoff_m == pytest.approx(math.hypot(200, 60) + 200 + 40 * math.pi)
    assert straight.takeoff_m == pytest.approx(math.hypot(200, 60) + 200)
    assert search_start(straight_g) == 40.0  # 20 s up, 200 m at 10 m/s
    assert search_start(g) >= math.ceil(20 + (200 + 40 * math.pi) / 10)  # 53 s at least
    assert curved.search_m == pytest.approx(10 * math.pi)
    assert straight.search_m == pytest.approx(20 * math.sqrt(2))
    # home: from (30, 30) flying north, (10, 10) lies on the left turn's circle about (10, 30):
    # three quarters of it, 30 pi m; then the loiter down from 60 m at 2 m/s (30 s, 300 m)
    assert curved.return_m == pytest.approx(30 * math.pi + 300.0)
    assert curved.return_s == pytest.approx(3 * math.pi + 30.0)
    assert straight.return_s == pytest.approx(2 * math.sqrt(2) + 30.0)
    # the sharp turns make the budget longer than the straight lines'
    assert curved.total_s - straight.total_s == pytest.approx(3 * math.pi - 2 * math.sqrt(2))
    km = lambda s: s.takeoff_m + s.search_m + s.return_m  # noqa: E731
    assert km(curved) - km(straight) == pytest.approx(
        40 * math.pi + 10 * math.pi - 20 * math.sqrt(2) + 30 * math.pi - 20 * math.sqrt(2))


def test_the_way_home_to_a_point_on_any_heading():
    # straight ahead: the distance; behind, on the left circle: three quarters of it
    assert to_point((0.0, 0.0, 0.0), np.array([100.0, 0.0]), 20.0) == pytest.approx(100.0)
    assert to_point((30.0, 30.0, math.pi / 2), np.array([10.0, 10.0]), 20.0) == pytest.approx(
        30 * math.pi)
