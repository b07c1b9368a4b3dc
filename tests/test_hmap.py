import numpy as np
import pytest

from hmapsearch import HmapsearchError, cross, three_roads, time_varying


@pytest.mark.parametrize("width", [1, 2, 4])
def test_cross_roads_are_width_cells_wide(width):
    h = cross(40, width, c=2.0)
    v = h.values
    assert set(np.unique(v)) == {0.0, 2.0}
    # away from the junction each column crosses the horizontal road in `width` cells
    assert (v[:, 3] > 0).sum() == width
    assert (v[3, :] > 0).sum() == width
    np.testing.assert_array_equal(v, v.T)
    assert h.roads.angles == (0.0, 90.0, 180.0, 270.0)
    assert h.c == 2.0


@pytest.mark.parametrize("width", [1, 4])
def test_three_roads_are_4_connected(width):
    from scipy.ndimage import label

    h = three_roads(57, width)
    _, count = label(h.values > 0)  # default structure: 4-connectivity
    assert count == 1
    assert len(h.roads.angles) == 6
    assert (h.values[:, 2] > 0).sum() == width


def test_time_varying_map_eq13():
    h = cross(9, 1)
    sensed = np.zeros((9, 9), bool)
    sensed[4, 4] = True  # on road
    sensed[0, 0] = True  # off road stays 0
    mv = time_varying(h, sensed)
    assert mv[4, 4] == pytest.approx(1e-3)
    assert mv[0, 0] == 0.0
    mask = ~sensed
    np.testing.assert_array_equal(mv[mask], h.values[mask])
    assert time_varying(h, sensed, eps=0.5)[4, 4] == 0.5
    with pytest.raises(HmapsearchError, match="eps"):
        time_varying(h, sensed, eps=0.0)
    with pytest.raises(HmapsearchError, match="sensed mask has shape"):
        time_varying(h, sensed[:3])


@pytest.mark.parametrize(("n", "width", "match"), [(2, 1, "n must be"), (10, 0, "width must be"),
                                                   (10, 11, "width must be")])
def test_builder_bad_arguments(n, width, match):
    with pytest.raises(HmapsearchError, match=match):
        cross(n, width)


@pytest.mark.parametrize("build", [cross, three_roads])
def test_roads_too_narrow_to_cover_a_cell_name_map_width(build):
    with pytest.raises(HmapsearchError, match=r"^map\.width = 1e-09 is too narrow: the roads "
                                              r"cover no cell of the map"):
        build(20, 1e-9)
    assert (build(20, 1.0).values > 0).any()  # a road 1 cell wide covers cells


@pytest.mark.parametrize("c", [1e308, 1e101, float("inf"), float("nan"), 0.0, True])
def test_a_hospitability_that_would_overflow_names_map_c(c):
    with pytest.raises(HmapsearchError, match=r"^map\.c must be a number in \(0, 1e\+100\], "):
        cross(20, 1, c=c)
    assert cross(20, 1, c=1e100).c == 1e100


def test_an_array_map_above_the_largest_hospitability_is_refused():
    from hmapsearch.hmap import HospitabilityMap, validate_hmap_array

    values = np.zeros((5, 5))
    values[1, 2], values[3, 3] = 1e308, 1e101
    with pytest.raises(HmapsearchError, match=r"^map\.file 'x\.npy' must be <= 1e\+100: 2 "
                                              r"cell\(s\) are larger, first at \(row 1, col 2\)"):
        validate_hmap_array(values, name="map.file 'x.npy'")
    values[values > 1] = 1e100
    assert HospitabilityMap(values=values).c == 1e100


@pytest.mark.parametrize("width", [1, 4])
def test_a_road_network_of_56_cells_is_fig_1b(width):
    from hmapsearch.hmap import road_network

    for n in (20, 56, 57):
        np.testing.assert_array_equal(road_network(n, width).values, three_roads(n, width).values)


def test_a_road_network_repeats_its_roads_every_56_cells():
    from scipy.ndimage import label

    from hmapsearch.hmap import road_network

    # centre row 56 (n = 112): the road covers rows 55, 56; its copies 56 rows away the
    # rows whose centre lies within one cell of rows -1 and 112: rows 0 and 111
    h = road_network(112, 2, angles=(0.0,)).values
    assert list(np.flatnonzero(h.any(axis=1))) == [0, 55, 56, 111]
    assert h.all(axis=1).sum() == 4
    np.testing.assert_array_equal(road_network(112, 2, angles=(90.0,)).values, h.T)
    big = road_network(256, 4)
    _, count = label(big.values > 0)
    assert count == 1  # one network, 4-connected
    assert 0.2 < (big.values > 0).mean() < 0.3  # the road share stays Fig. 1b's (0.28)


def test_the_road_network_map_kind_builds_it_from_the_scenario():
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.scenario import scenario_from_dict
    from hmapsearch.hmap import road_network

    setup = build_setup(scenario_from_dict({"map": {"kind": "road_network", "n": 128,
                                                    "width": 4}}))
    np.testing.assert_array_equal(setup.hmap, road_network(128, 4).values)
    with pytest.raises(HmapsearchError, match=r"map\.angles must hold at least one angle"):
        scenario_from_dict({"map": {"kind": "road_network", "angles": []}})


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "60", None, True])
def test_road_maps_refuse_an_angle_that_is_not_a_finite_number(bad):
    from hmapsearch.hmap import road_network

    with pytest.raises(HmapsearchError, match=r"angles\[0\] must be a finite number"):
        three_roads(20, width=1, angles=(bad, 0.0, 60.0))
    with pytest.raises(HmapsearchError, match=r"angles\[0\] must be a finite number"):
        road_network(20, width=1, angles=(bad, 0.0))
