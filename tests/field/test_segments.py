"""segments.csv: POA, POD and POS per segment; a file of polygons, the automatic splits."""

import csv
import json

import numpy as np
import pytest
from field_helpers import SYNTH, road_mission

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.mission import load_mission
from hmapsearch.field.outputs import write_outputs
from hmapsearch.field.plan import plan_mission
from hmapsearch.field.segments import (
    OUTSIDE,
    REST,
    TOTAL,
    grid_split,
    segments_of,
    split_success,
)

# two polygons on the synthetic map (its SW corner 25.64 E, 60.976 N; 5.6 km a side): the
# sighting's quarter and a strip to the east; the rest of the map is outside the segments
POLYS = {"type": "FeatureCollection", "features": [
    {"type": "Feature", "properties": {"name": "junction"},
     "geometry": {"type": "Polygon", "coordinates": [[[25.675, 60.99], [25.705, 60.99],
                                                      [25.705, 61.012], [25.675, 61.012],
                                                      [25.675, 60.99]]]}},
    {"type": "Feature", "properties": {"name": "east"},
     "geometry": {"type": "Polygon", "coordinates": [[[25.705, 60.98], [25.74, 60.98],
                                                      [25.74, 61.02], [25.705, 61.02],
                                                      [25.705, 60.98]]]}},
]}


def _mission(tmp_path, extra: str = "", segments: str = 'file = "segs.geojson"'):
    (tmp_path / "segs.geojson").write_text(json.dumps(POLYS), encoding="utf-8")
    text = SYNTH.replace('motion = "road"', f'motion = "road"\n{extra}')
    path = tmp_path / "m.toml"
    path.write_text(text + f"\n[segments]\n{segments}\n", encoding="utf-8")
    return path


def _rows(path):
    with path.open(encoding="utf-8", newline="") as fh:
        return {r["segment"]: r for r in csv.DictReader(fh)}


def test_rings_and_a_segments_file_give_poa_to_one_minus_rest_and_pos_to_the_success(tmp_path):
    # the must-show: distance rings (their last band reaches past the map's edge)
    # and a file of segments
    m = load_mission(_mission(tmp_path, "distance_rings_km = [0.4, 0.9, 1.8, 3.2]"))
    plan = plan_mission(m)
    out = tmp_path / "out"
    write_outputs(plan, out)
    rows = _rows(out / "segments.csv")
    assert list(rows) == ["junction", "east", OUTSIDE, REST, TOTAL]
    rest = float(rows[REST]["poa"])  # the forecast's walkers off the map at launch
    assert 0.005 < rest < 0.2 and rest == pytest.approx(plan.rest_launch, abs=0.01)
    on_map = [rows[k] for k in ("junction", "east", OUTSIDE)]
    assert sum(float(r["poa"]) for r in on_map) == pytest.approx(1.0 - rest, abs=3e-6)
    with (out / "success.csv").open(encoding="utf-8") as fh:
        end = float(list(csv.DictReader(fh))[-1]["success"])
    assert float(rows[TOTAL]["cumulative_pos"]) == pytest.approx(end, abs=1e-6)
    assert sum(float(r["pos"]) for r in on_map) == pytest.approx(end, abs=3e-6)
    for r in on_map:
        assert 0.0 <= float(r["pod"]) <= 1.0
        assert float(r["pos"]) == pytest.approx(float(r["poa"]) * float(r["pod"]), abs=2e-6)
    # without the walkers the diffusion's parts, replayed one by one, add up to its own
    # success on the map, exactly
    seg = segments_of(plan.mission, plan.fmap)
    n = len(seg.names)
    poa, pos = split_success(plan, np.where(seg.labels >= 0, seg.labels, n), n + 1)
    assert pos.sum() == pytest.approx(1.0 - np.prod(1.0 - plan.q_map), rel=1e-9)
    assert poa.sum() == pytest.approx(1.0)


def test_the_walkers_numbers_by_hand():
    """Four walkers on a 1 x 3 map, segment 0 the first two cells, the third outside: walker
    0 in cell 0 found with 1/2 (weight 1 -> 0.5), walker 1 in cell 1 never looked at, walker
    2 in cell 2 with weight 0.5 from the looks before the sortie, walker 3 off the map."""
    from hmapsearch.field.reach import LaunchWalkers
    from hmapsearch.field.segments import walker_split

    lw = LaunchWalkers(cell=np.array([0, 1, 2, -1]), before=np.array([1.0, 1.0, 0.5, 1.0]),
                       after=np.array([0.5, 1.0, 0.5, 1.0]))
    poa, pos, rest = walker_split(lw, np.array([[0, 0, 1]]), 2)
    np.testing.assert_allclose(poa, [2 / 3.5, 0.5 / 3.5])
    np.testing.assert_allclose(pos, [0.5 / 3.5, 0.0])
    assert rest == pytest.approx(1 / 3.5)


def test_pod_stays_at_most_one_and_poa_follows_the_walkers(tmp_path):
    """The segments count the forecast's own walkers: each segment's POA is the share of them
    in it at launch (it was the diffusion's share, up to 16 points off), so POD = POS / POA
    stays at most 1 (it reached 1.06 on the shipped example)."""
    m = load_mission(_mission(tmp_path, segments="size_m = 1400"))
    plan = plan_mission(m)
    out = tmp_path / "out"
    write_outputs(plan, out)
    rows = _rows(out / "segments.csv")
    lw = plan.launch_walkers
    seg = segments_of(plan.mission, plan.fmap)
    flat = seg.labels.ravel()
    for s, name in enumerate(seg.names):
        inside = (lw.cell >= 0) & (flat[np.maximum(lw.cell, 0)] == s)
        assert float(rows[name]["poa"]) == pytest.approx(inside.mean(), abs=1e-6)
        assert 0.0 <= float(rows[name]["pod"]) <= 1.0
    assert float(rows[TOTAL]["pos"]) == pytest.approx(plan.success[-1], abs=1e-6)


def test_a_static_target_segment_pos_is_the_prior_mass_looked_at(tmp_path):
    # by hand: a static target and a perfect sensor; a segment's POS is the launch density's
    # mass in the cells of that segment the sortie looks at (eq. 13's eps keeps 1e-3 of a
    # looked-at cell, so a second look at it finds that share again: tolerance 1e-3)
    m = load_mission(road_mission(tmp_path, target="speed_kmh = 0", sighting="minutes_ago = 0",
                                  extra="[segments]\nsize_m = 200"))
    plan = plan_mission(m)
    seg = segments_of(plan.mission, plan.fmap)
    assert len(seg.names) > 2
    n = len(seg.names)
    _, pos = split_success(plan, seg.labels, n)
    looked = np.zeros(plan.p_launch.shape, dtype=bool)
    looked[plan.paths[:, :, 0].ravel(), plan.paths[:, :, 1].ravel()] = True
    p0 = plan.p_launch / plan.p_launch.sum()
    for s in range(n):
        assert pos[s] == pytest.approx(p0[(seg.labels == s) & looked].sum(), abs=1e-3)


def test_grid_split_names_and_covers_the_map():
    seg = grid_split((10, 7), 50.0, 200.0)  # 4 cells a side: 3 rows of 2 columns
    assert seg.names == ["A1", "A2", "B1", "B2", "C1", "C2"]
    assert seg.labels.min() == 0 and seg.labels[0, 0] == 0 and seg.labels[9, 6] == 5
    assert np.bincount(seg.labels.ravel()).tolist() == [16, 12, 16, 12, 8, 6]


def test_a_grid_square_larger_than_the_map_is_the_whole_map():
    seg = grid_split((10, 7), 50.0, 1e6)
    assert seg.names == ["A1"] and (seg.labels == 0).all()
    assert seg.source == "a grid of 500 m squares"  # the map's longer side, not 1000 km
    assert grid_split((10, 7), 1e-303, 1e6).names == ["A1"]  # 1e309 cells: past a float


def test_a_replan_adds_to_the_cumulative_pos(tmp_path):
    from hmapsearch.field.example import cut_tracks
    from hmapsearch.field.replan import replan

    m = load_mission(_mission(tmp_path, segments="size_m = 2800"))
    first = plan_mission(m)
    write_outputs(first, tmp_path / "p1")
    flown = cut_tracks(tmp_path / "p1" / "tracks.geojson", tmp_path / "flown.geojson",
                       "2024-06-01T10:04:00Z")
    again = replan(tmp_path / "p1", flown, "2024-06-01T10:06:00Z")
    write_outputs(again, tmp_path / "p2", replanned_from=str(tmp_path / "p1"))
    a, b = _rows(tmp_path / "p1" / "segments.csv"), _rows(tmp_path / "p2" / "segments.csv")
    assert {r["sortie"] for r in b.values()} == {"2"}
    c1 = float(a[TOTAL]["cumulative_pos"])
    s2 = float(b[TOTAL]["pos"])
    assert float(b[TOTAL]["cumulative_pos"]) == pytest.approx(c1 + (1 - c1) * s2, abs=2e-6)
    for name in ("A1", "A2", "B1", "B2"):
        assert float(b[name]["cumulative_pos"]) == pytest.approx(
            float(a[name]["cumulative_pos"]) + (1 - c1) * float(b[name]["pos"]), abs=2e-6)


@pytest.mark.parametrize(("segments", "message"), [
    ('file = "segs.geojson"\nname_field = "label"',
     "segments.name_field 'label' is not a field of segs.geojson"),
    ('split = "hexagons"', "segments.split"),
    ('split = "roads"\nsize_m = 100', "segments.size_m applies to split = 'grid'"),
    ("size_m = -1", "segments.size_m"),
    ('file = "missing.geojson"', "missing.geojson"),
])
def test_bad_segments_are_one_line(tmp_path, segments, message):
    with pytest.raises(HmapsearchError, match=message.replace("(", r"\(")):
        plan = plan_mission(load_mission(_mission(tmp_path, segments=segments)))
        segments_of(plan.mission, plan.fmap)


def _segments_naming_polygon_2(tmp_path, name):
    """The test mission's segments with polygon 2 named ``name`` (put back after)."""
    from hmapsearch.field.geomap import field_map

    POLYS["features"][1]["properties"]["name"] = name
    try:
        m = load_mission(_mission(tmp_path))
        return segments_of(m, field_map(m))
    finally:
        POLYS["features"][1]["properties"]["name"] = "east"


def test_a_name_given_twice_is_refused(tmp_path):
    with pytest.raises(HmapsearchError, match=r"'junction' .* is given to two polygons"):
        _segments_naming_polygon_2(tmp_path, "junction")


@pytest.mark.parametrize("name", [None, "", "  "])
def test_a_polygon_without_a_name_is_refused(tmp_path, name):
    """A missing name is not written as "nan" or an empty segment in segments.csv."""
    with pytest.raises(HmapsearchError, match=r"polygon 2 has no name in its field 'name'"):
        _segments_naming_polygon_2(tmp_path, name)


def test_roads_split_the_map_into_the_areas_they_bound():
    from hmapsearch.field.segments import road_split

    roads = np.zeros((20, 20), dtype=bool)
    roads[9, :] = roads[:, 12] = True  # a cross: areas of 9 x 12, 9 x 7, 10 x 12, 10 x 7
    seg = road_split(roads, np.ones((20, 20)), 50.0)
    assert seg.names == ["R1", "R2", "R3", "R4"]
    assert (seg.labels >= 0).all()  # road cells joined to an area beside them
    off = ~roads
    sizes = sorted(np.bincount(seg.labels[off]).tolist())
    assert sizes == [63, 70, 108, 120]
    for s in range(4):  # each area is one side of both roads
        rr, cc = np.nonzero((seg.labels == s) & off)
        assert len(set(rr < 9)) == 1 and len(set(cc < 12)) == 1
