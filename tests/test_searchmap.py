import numpy as np
import pytest

from hmapsearch import HmapsearchError
from hmapsearch.grid import Grid
from hmapsearch.searchmap import (
    StaticTarget,
    sensor_matrix,
    static_prior,
    target_map,
    update_search_map,
)


def test_static_prior_eq9():
    g = Grid.square(21)
    m = static_prior(g, [StaticTarget(x=10.5, y=10.5, c=2.0, v=3.0)])
    assert m[10, 10] == pytest.approx(2.0)
    assert m[10, 13] == pytest.approx(2.0 * np.exp(-9.0 / 9.0))
    two = static_prior(g, [StaticTarget(x=10.5, y=10.5), StaticTarget(x=2.5, y=2.5, c=0.5)])
    assert two[2, 2] == pytest.approx(0.5 + np.exp(-128 / 9))


def test_target_and_sensor_matrix():
    g = Grid.square(5)
    mt = target_map(g, [(1.5, 3.5)])
    assert mt[3, 1] == 1.0 and mt.sum() == 1.0
    sensed = np.zeros((5, 5), bool)
    sensed[3, 1] = sensed[0, 0] = True
    ms = sensor_matrix(mt, sensed)
    assert ms[3, 1] == 1.0 and ms[0, 0] == 0.0 and ms[4, 4] == 1.0


def test_update_eq12():
    rng = np.random.default_rng(1)
    m, ms, mpd, mv = (rng.random((4, 4)) for _ in range(4))
    np.testing.assert_allclose(update_search_map(m, ms, mpd, mv, c=2.0), m * ms + mpd * mv / 2.0)
    with pytest.raises(HmapsearchError, match="mv has shape"):
        update_search_map(m, ms, mpd, mv[:2])


def test_bad_static_target():
    with pytest.raises(HmapsearchError, match="v must be > 0"):
        StaticTarget(x=1, y=1, v=0)
    with pytest.raises(HmapsearchError, match="off the map"):
        static_prior(Grid.square(5), [StaticTarget(x=7, y=1)])
