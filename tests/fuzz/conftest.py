"""The fuzz suite's settings and fixtures.

Profiles (``--hypothesis-profile`` or ``HYPOTHESIS_PROFILE``): ``default`` (``make test``) runs
a fixed, small number of examples per test, derandomized; ``long`` (``make fuzz``) many, with
a random seed per round. ``FUZZ_UNTIL`` (a Unix time) ends a long round: past it, no new case
starts (the test is skipped). ``FUZZ_LOG`` names a file that gets one line per case run
(``make fuzz`` counts them).
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, settings

_QUIET = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
          HealthCheck.function_scoped_fixture, HealthCheck.large_base_example]
# no shrinking in make test: a failure shows the case as generated, at once
settings.register_profile("default", max_examples=6, deadline=None, derandomize=True,
                          suppress_health_check=_QUIET, print_blob=True,
                          phases=(Phase.explicit, Phase.reuse, Phase.generate))
# a round of make fuzz: each test this many cases (then a new round, with a new seed)
# (no shrinking either: on this project a case costs seconds, shrinking one can take minutes;
# no example database: a round replaying the last round's failure first would find only it)
settings.register_profile("long", max_examples=60, deadline=None, database=None,
                          suppress_health_check=_QUIET, print_blob=True,
                          phases=(Phase.explicit, Phase.reuse, Phase.generate))
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

sys.path.insert(0, str(Path(__file__).parent))


def pytest_collection_modifyitems(items):
    for item in items:
        if Path(str(item.fspath)).parent == Path(__file__).parent:
            item.add_marker(pytest.mark.fuzz)


def pytest_configure(config):
    config.addinivalue_line("markers", "fuzz: a property-based test of the fuzz suite")


def time_is_up() -> bool:
    until = os.environ.get("FUZZ_UNTIL")
    return bool(until) and time.time() > float(until)


@pytest.fixture(autouse=True)
def _fuzz_budget():
    if time_is_up():
        pytest.skip("FUZZ_UNTIL has passed")


_WARM = """
name = "warm"
[map]
kind = "{kind}"
n = 12
[density]
model = "{model}"
{density}
[planner]
name = "{planner}"
[run]
max_steps = 4
snapshots = [2]
"""


@pytest.fixture(scope="session")
def warm(tmp_path_factory):
    """Compile (or load) the kernels in this process once, so that every forked case starts
    with them: a tiny ``mc`` per planner and density model."""
    from scenariogen import planner_names

    from hmapsearch.cli.main import main

    folder = tmp_path_factory.mktemp("warm")
    cases = [("cross", "diffusion", "", p) for p in planner_names()]
    cases += [("three_roads", "particles", "particles = 50", "ppp"),
              ("cross", "diffusion", 'hmap_mode = "barrier"', "ppp")]
    old = Path.cwd()
    try:
        os.chdir(folder)
        for i, (kind, model, density, planner) in enumerate(cases):
            sc = folder / f"w{i}.toml"
            sc.write_text(_WARM.format(kind=kind, model=model, density=density,
                                       planner=planner))
            with contextlib.redirect_stdout(io.StringIO()), \
                    contextlib.redirect_stderr(io.StringIO()):
                main(["mc", str(sc), "--trials", "1", "--workers", "1", "--no-progress"])
        # the geo stack, the terrain map and the figures of ``run``
        from layersgen import ROAD_LONLAT, road_geojson

        (folder / "road.geojson").write_text(road_geojson())
        (folder / "layers.toml").write_text('[grid]\ncell = 10.0\nmargin = 100.0\n[roads]\n'
                                            'file = "road.geojson"\n[combine]\noffroad = false\n')
        sc = folder / "terrain.toml"
        sc.write_text('name = "t"\n[map]\nkind = "terrain"\nlayers = "layers.toml"\n'
                      f"last_known_lonlat = {list(ROAD_LONLAT)}\n[run]\nmax_steps = 3\n")
        with contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(io.StringIO()):
            main(["mc", str(sc), "--trials", "1", "--workers", "1", "--no-progress"])
            main(["run", str(folder / "w0.toml"), "--out", str(folder / "out"), "--no-gif"])
    finally:
        os.chdir(old)
    return folder


@pytest.fixture
def log_case(request):
    """``log_case(outcome)``: one line per case in ``FUZZ_LOG`` (when set)."""
    path = os.environ.get("FUZZ_LOG")

    def log(outcome) -> None:
        if path:
            with open(path, "a", encoding="utf-8") as f:
                f.write(f"{request.node.name}\t{outcome.code}\t{outcome.seconds:.2f}\n")

    return log
