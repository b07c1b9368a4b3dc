"""The field plan's figures."""

import warnings

import numpy as np

from hmapsearch.field.figures import success_figure


def test_a_sortie_of_one_step_draws_its_success_figure_without_a_warning(tmp_path):
    # a footprint wider than the whole flight: the plan has a single time, minute 0
    curves = [("1 UAV", np.array([0.0]), np.array([0.25]))]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = success_figure(curves, tmp_path / "success.png")
    assert path.stat().st_size > 0
    assert [str(w.message) for w in caught] == []
