"""Fuzz: generated mission files through ``plan``."""

from __future__ import annotations

import tempfile
from pathlib import Path

import fuzzkit
import pytest
from hypothesis import given
from hypothesis import strategies as st
from missiongen import mission, mission_text

pytest.importorskip("simplekml")  # the field extra is part of the dev install


def check_mission(data: dict, files: dict, default_out: bool, log=None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        box = fuzzkit.Sandbox(Path(tmp) / "root")
        text = mission_text(data)
        box.write("m.toml", text)
        for name, content in files.items():
            box.write(name, content)
        argv = ["plan", "m.toml"] + ([] if default_out else ["--out", "out/plan"])
        out = fuzzkit.run(argv, box)
        if log:
            log(out)
        fuzzkit.check(out, box, argv, f"--- m.toml ---\n{text}")


@given(case=mission(), default_out=st.booleans())
def test_a_generated_mission_is_planned_or_refused_in_one_line(warm, log_case, case,
                                                               default_out):
    data, files = case
    check_mission(data, files, default_out, log_case)
