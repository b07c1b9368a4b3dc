import math

import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.mission import mission_from_dict
from hmapsearch.field.team import Aircraft


def _aircraft(footprint):
    return Aircraft(index=0, launch=(25.0, 61.0), speed_ms=10.0, altitude_m=50.0,
                    footprint_m=footprint, endurance_min=10.0, firmware="px4",
                    vehicle="multirotor", bank_deg=30.0)


@pytest.mark.parametrize(("footprint", "cells"), [
    (50.0, 1), (99.0, 1), (100.0, 1), (149.97, 3), (150.0, 3), (240.0, 3), (250.0, 5),
    (30.0, 1),
])
def test_a_footprint_counts_the_largest_odd_square_of_cells_it_holds(footprint, cells):
    assert _aircraft(footprint).cells(50.0) == cells


def test_entries_take_the_teams_values_where_they_give_none():
    m = mission_from_dict({
        "sighting": {"lonlat": [25.0, 61.0], "minutes_ago": 10},
        "map": {"scenario": "paper/table1", "origin_lonlat": [24.9, 60.9]},
        "uavs": {"speed_ms": 12, "altitude_m": 40, "fov_deg": 64, "endurance_min": 15,
                 "launch_time": "2024-06-01T10:00:00Z",
                 "aircraft": [{"launch": [25.0, 61.0]},
                              {"launch": [25.1, 61.0], "altitude_m": 120,
                               "vehicle": "fixedwing", "speed_ms": 20, "bank_deg": 35}]}})
    a, b = m.uavs.fleet()
    fp = 2 * 40 * math.tan(math.radians(32))
    assert a.footprint_m == pytest.approx(fp) and a.speed_ms == 12 and a.turn_radius == 0
    # the team's field of view at the entry's own altitude: 3 times as wide
    assert b.footprint_m == pytest.approx(3 * fp) and b.altitude_m == 120
    assert b.turn_radius == pytest.approx(400 / (9.80665 * math.tan(math.radians(35))))
    assert m.uavs.footprint == pytest.approx(fp)  # the map's cell: the smallest
    assert m.uavs.launches == ((25.0, 61.0), (25.1, 61.0))
    assert len(m.with_launch(m.times()[1], count=1).uavs.fleet()) == 1
    # written to plan.json and read back, the team is the same
    again = mission_from_dict(m.to_dict())
    assert again.uavs.fleet() == m.uavs.fleet()


def test_each_aircraft_keeps_its_own_reserve():
    m = mission_from_dict({
        "sighting": {"lonlat": [25.0, 61.0], "minutes_ago": 10},
        "map": {"scenario": "paper/table1", "origin_lonlat": [24.9, 60.9]},
        "uavs": {"speed_ms": 12, "altitude_m": 40, "footprint_m": 50, "endurance_min": 10,
                 "launch_time": "2024-06-01T10:00:00Z",
                 "aircraft": [{"launch": [25.0, 61.0]},
                              {"launch": [25.1, 61.0], "endurance_min": 30},
                              {"launch": [25.1, 61.0], "endurance_min": 30,
                               "reserve_min": 3}]}})
    # 20 % of each one's own endurance (2 and 6 min), or the entry's own 3 min
    assert [a.reserve_s for a in m.uavs.fleet()] == [120.0, 360.0, 180.0]
    with pytest.raises(HmapsearchError, match=r"uavs.aircraft\[0\].reserve_min must be < "
                                              r"uavs.aircraft\[0\].endurance_min \(10\)"):
        mission_from_dict({**m.to_dict(), "uavs": {**m.to_dict()["uavs"], "aircraft": [
            {"launch": [25.0, 61.0], "reserve_min": 12}]}})
