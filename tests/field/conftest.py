from pathlib import Path

import pytest

pytest.importorskip("rasterio")  # the geo extra is part of the dev install; skip without it

from field_helpers import SYNTH


@pytest.fixture
def synth_mission(tmp_path) -> Path:
    """Two UAVs on the paper's three-road map placed on the globe (fast to build)."""
    path = tmp_path / "synth.toml"
    path.write_text(SYNTH, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def synth_plan(tmp_path_factory):
    """A written plan of the synthetic mission: ``(plan, output folder)``."""
    from hmapsearch.field.mission import load_mission
    from hmapsearch.field.outputs import write_outputs
    from hmapsearch.field.plan import plan_mission

    folder = tmp_path_factory.mktemp("synth")
    (folder / "synth.toml").write_text(SYNTH, encoding="utf-8")
    plan = plan_mission(load_mission(folder / "synth.toml"))
    out = folder / "out"
    write_outputs(plan, out)
    return plan, out
