"""The particle density's settings: the largest count it accepts is one a trial can run."""

import numpy as np
import pytest

from hmapsearch import three_roads
from hmapsearch.density import ParticleDensity, ParticleModel, gaussian_initial
from hmapsearch.density.cloud import MAX_PARTICLES
from hmapsearch.errors import HmapsearchError


def test_more_particles_than_a_trial_can_move_is_refused_with_the_cost():
    with pytest.raises(HmapsearchError, match=r"density.particles must be <= 1000000, got "
                       r"10000000: every particle moves every step of every trial .* so "
                       r"10000000 particles take about 0.12 s a step and 1.2 GB per trial"):
        ParticleModel(particles=10**7)


def test_the_largest_count_runs():
    h = three_roads(56, 1)
    p0 = gaussian_initial(h.grid, h.roads.junction, 1.0, h)
    d = ParticleDensity.start(ParticleModel(particles=MAX_PARTICLES), h, p0,
                              np.random.default_rng(0))
    d.step(np.random.default_rng(1))
    assert d.density().sum() == pytest.approx(1.0) and d.steps == 1
