"""The density at launch from distance rings: worked out by hand on uniform maps."""

from types import SimpleNamespace

import numpy as np
import pytest

from hmapsearch.errors import HmapsearchError
from hmapsearch.field.rings import band_edges, check_rings, ring_density


def _fake(h, centre, rings, cell=10.0):
    """A mission and map with what ring_density reads: the sighting at ``centre`` (cells)."""
    tm = SimpleNamespace(hmap=SimpleNamespace(values=np.asarray(h, dtype=float)),
                         lonlat_to_cell=lambda lon, lat: centre)
    fm = SimpleNamespace(tm=tm, cell=cell)
    mission = SimpleNamespace(target=SimpleNamespace(distance_rings_km=rings),
                              sighting=SimpleNamespace(lonlat=(0.0, 0.0)))
    return mission, fm


def _within(p, centre, r_m, cell=10.0):
    ny, nx = p.shape
    yy, xx = np.mgrid[0:ny, 0:nx]
    d = np.hypot(xx + 0.5 - centre[0], yy + 0.5 - centre[1]) * cell
    return p[d < r_m].sum()


def test_the_rings_hold_their_shares_on_a_uniform_map():
    # 2 x 2 km of equal cells, rings well inside: 25 / 50 / 75 / 95 % within them, no rest
    c = (100.0, 100.0)
    p, rest = ring_density(*_fake(np.ones((200, 200)), c, (0.1, 0.2, 0.4, 0.6)))
    assert rest == pytest.approx(0.0, abs=1e-12) and p.sum() == pytest.approx(1.0)
    for r, share in ((100, 0.25), (200, 0.5), (400, 0.75), (600, 0.95)):
        assert _within(p, c, r) == pytest.approx(share, abs=0.01)
    # the last band ends at 2 d95 - d75 = 800 m (a cell centre within half a diagonal of it)
    assert _within(p, c, 800 + 7.1) == pytest.approx(1.0) and _within(p, c, 792.9) < 1


def test_half_of_every_band_beyond_the_west_edge_is_rest_of_world():
    # the sighting on the west edge: half of each band lies off the map
    p, rest = ring_density(*_fake(np.ones((200, 100)), (0.0, 100.0), (0.1, 0.2, 0.4, 0.6)))
    assert rest == pytest.approx(0.5, abs=0.005)
    assert p.sum() == pytest.approx(1.0)  # the map's density is conditional on the map


def test_within_a_band_the_map_decides_where():
    # right half three times as hospitable: it holds 3/4 of each band's mass
    h = np.ones((200, 200))
    h[:, 100:] = 3.0
    p, _ = ring_density(*_fake(h, (100.0, 100.0), (0.1, 0.2, 0.4, 0.6)))
    assert p[:, 100:].sum() == pytest.approx(0.75, abs=0.005)
    assert _within(p, (100.0, 100.0), 200) == pytest.approx(0.5, abs=0.01)


def test_band_edges():
    assert band_edges((1, 2, 3, 5)).tolist() == [0, 1000, 2000, 3000, 5000, 7000]


@pytest.mark.parametrize("bad", [[1, 2, 3], [1, 2, 2, 3], [0, 1, 2, 3], [1, 2, 3, "4"],
                                 [1, 2, 3, float("nan")], "1,2,3,4", [1, 2, 3, True],
                                 [1, 2, 3, 2000]])
def test_bad_rings_are_refused_in_one_line(bad):
    with pytest.raises(HmapsearchError, match=r"target.distance_rings_km must be \[d25"):
        check_rings(bad)


@pytest.mark.parametrize("rings", [(1e-4, 2e-4, 3e-4, 4e-4), (1e-300, 2e-300, 3e-300, 4e-300)])
def test_rings_finer_than_a_cell_put_the_target_in_the_sighting_cell(rings):
    p, rest = ring_density(*_fake(np.ones((20, 20)), (10.5, 10.5), rings))
    assert rest == pytest.approx(0.0, abs=1e-12) and p[10, 10] == pytest.approx(1.0)
