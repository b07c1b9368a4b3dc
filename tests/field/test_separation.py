"""Separation and shared launch points: pads, take-offs and landings in turn, end to end."""

import json

import numpy as np
from field_helpers import ROAD_LAT, ROAD_W, road_mission

from hmapsearch.field.separation import landing_holds, pads, takeoff_delays


def test_launch_points_within_the_separation_share_a_pad():
    launch = np.array([[0.0, 0.0], [5.0, 0.0], [50.0, 0.0], [0.0, 0.0]])
    assert pads(launch, 10.0) == (0, 0, 2, 0)
    assert pads(launch, 0.0) == (0, 1, 2, 0)  # 1 m at least
    assert takeoff_delays((0, 0, 2, 0), 30.0) == (0.0, 30.0, 0.0, 60.0)
    # touch-downs at 100, 110 and 200 s on one pad, 30 s apart: holds 0, 20, 0
    assert landing_holds([100.0, 110.0, 200.0], (0, 0, 0), 30.0) == [0.0, 20.0, 0.0]
    # on two pads: no wait between them
    assert landing_holds([100.0, 110.0], (0, 1), 30.0) == [0.0, 0.0]


def test_three_multirotors_from_one_launch_point_plan_separated_and_in_turn(tmp_path):
    from hmapsearch.export.plancheck import check_file
    from hmapsearch.field.mission import load_mission
    from hmapsearch.field.outputs import write_outputs
    from hmapsearch.field.plan import plan_mission
    from hmapsearch.field.separation import least_separation

    here = f"[{ROAD_W - 0.001}, {ROAD_LAT}]"
    path = road_mission(tmp_path, uavs=f"launch = [{here}, {here}, {here}]",
                        extra='finish = "land"')
    plan = plan_mission(load_mission(path))
    s = plan.sorties
    assert [x.takeoff_at_s for x in s] == [0.0, 30.0, 60.0]
    assert sorted(x.layer for x in s) == [0, 1, 2]
    assert least_separation(list(s)) >= 10.0 - 1e-9
    # they touch down on the pad at least 30 s apart, each within its endurance
    downs = sorted(float(x.track[-1, 0]) for x in s)
    assert min(np.diff(downs)) >= 30.0 - 1e-6
    for x in s:
        assert x.total_s <= x.endurance_s + 1e-6
        assert x.track[0, 0] == x.takeoff_at_s  # in the air from its own take-off
    out = tmp_path / "out"
    write_outputs(plan, out)
    for v, x in enumerate(s):
        assert check_file(out / f"uav{v + 1}.plan")[0] == []
        items = json.loads((out / f"uav{v + 1}.plan").read_text())["mission"]["items"]
        loiter = [i for i in items if i["command"] == 19]  # NAV_LOITER_TIME before the finish
        assert len(loiter) == (x.land_hold_s > 0)
        if loiter:
            assert items[-2] is loiter[0] and loiter[0]["params"][0] == round(x.land_hold_s, 1)
    budget = json.loads((out / "plan.json").read_text())["budget"]
    assert [b["takeoff_at_s"] for b in budget] == [0.0, 30.0, 60.0]
