"""Fuzz: generated layers files through ``hmap build`` and as a terrain scenario's map."""

from __future__ import annotations

import tempfile
from pathlib import Path

import fuzzkit
import pytest
from hypothesis import given
from hypothesis import strategies as st
from layersgen import ROAD_LONLAT, layers
from tomlgen import document

pytest.importorskip("rasterio")  # the geo extra is part of the dev install


def check_layers(files: dict, how: str, log=None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        box = fuzzkit.Sandbox(Path(tmp) / "root")
        for name, content in files.items():
            box.write(name, content)
        if how == "build":
            argv = ["hmap", "build", "layers.toml", "--out", "out/h.tif"]
        else:
            box.write("s.toml", document({
                "name": "t", "map": {"kind": "terrain", "layers": "layers.toml",
                                     "last_known_lonlat": list(ROAD_LONLAT)},
                "run": {"max_steps": 5}}))
            argv = ["mc", "s.toml", "--trials", "1", "--workers", "1", "--no-progress"]
        out = fuzzkit.run(argv, box)
        if log:
            log(out)
        fuzzkit.check(out, box, argv, f"--- layers.toml ---\n{files['layers.toml']}")


@given(files=layers(), how=st.sampled_from(["build", "build", "mc"]))
def test_a_generated_layers_file_is_built_or_refused_in_one_line(warm, log_case, files, how):
    check_layers(files, how, log_case)
