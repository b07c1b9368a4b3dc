"""Fuzz: generated mission files through ``plan``."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from missiongen import check_mission, mission

pytest.importorskip("rasterio")  # the field extra is part of the dev install


@given(case=mission(), default_out=st.booleans())
def test_a_generated_mission_is_planned_or_refused_in_one_line(warm, log_case, case,
                                                               default_out):
    data, files = case
    check_mission(data, files, default_out, log_case)
