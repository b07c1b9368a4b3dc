"""A density model of your own from the command line: ``density.module`` names the file that
registers it, imported only with the user's consent, in every worker, and part of the store's
digest."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from hmapsearch.config.scenario import load_scenario
from hmapsearch.experiments.experiment import store_digest

MODEL = textwrap.dedent('''
    from collections import namedtuple

    import numpy as np
    from numba import njit

    from hmapsearch.density.model import DensityModel, grid_stepper

    P = namedtuple("FileSpreadParams", ["h", "u", "eps", "cinv"])

    @njit
    def _spread(dp, src, out):
        total = 0.0
        for i in range(src.shape[0]):
            for j in range(src.shape[1]):
                out[i, j] = 0.75 * src[i, j] + 0.25 * dp.u[i, j]
                total += out[i, j]
        return total

    class FileSpread(DensityModel, name="file-spread"):
        def params(self, h, *, cx, cy, nsub, absorbing, eps, c, pd=1.0, p0=None):
            h = np.ascontiguousarray(h, dtype=np.float64)
            return P(h, (h > 0) / np.count_nonzero(h > 0), float(eps), 1.0 / c)

        def stepper(self):
            return grid_stepper(_spread)
''')

SCENARIO = textwrap.dedent('''
    name = "own-density"
    [map]
    n = 15
    width = 1
    [density]
    model = "{model}"
    module = "spread_model.py"
    [vehicles]
    converging = 2
    [run]
    max_steps = 20
''')


def _write(tmp_path, model="file-spread"):
    (tmp_path / "spread_model.py").write_text(MODEL)
    path = tmp_path / "own.toml"
    path.write_text(SCENARIO.format(model=model))
    return path


def _mc(path, *args):
    return subprocess.run([sys.executable, "-m", "hmapsearch.cli", "mc", str(path),
                           "--trials", "4", "--no-progress", "--json", *args],
                          capture_output=True, text=True, timeout=600)


def test_the_module_runs_only_with_consent_and_names_the_file(tmp_path):
    out = _mc(_write(tmp_path), "--workers", "1")
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "density.module 'spread_model.py' names Python code" in out.stderr
    assert "--allow-code" in out.stderr


def test_an_own_model_runs_in_mc_the_same_on_one_and_two_workers(tmp_path):
    path = _write(tmp_path)
    one, two = (_mc(path, "--allow-code", "--workers", w) for w in ("1", "2"))
    assert one.returncode == 0, one.stderr
    assert two.returncode == 0, two.stderr
    a, b = json.loads(one.stdout), json.loads(two.stdout)
    for v in (*a["variants"], *b["variants"]):
        v.pop("wall_s")
    assert a["variants"] == b["variants"] and a["variants"][0]["trials"] == 4


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_name_the_module_does_not_register_lists_the_known_models(tmp_path, workers):
    """Checked in the process that starts the run, before any trial: nothing is stored."""
    store = tmp_path / "s.sqlite"
    out = _mc(_write(tmp_path, model="nope"), "--allow-code", "--workers", workers,
              "--store", str(store))
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "density.model must be one of diffusion, particles, mixture" in out.stderr
    assert "file-spread" in out.stderr and "got 'nope'" in out.stderr
    assert not store.exists()


def test_the_module_file_is_part_of_the_store_digest(tmp_path):
    path = _write(tmp_path)
    before = store_digest(load_scenario(path))
    (tmp_path / "spread_model.py").write_text(MODEL.replace("0.75", "0.5").replace("0.25",
                                                                                   "0.5"))
    assert store_digest(load_scenario(path)) != before


@pytest.mark.parametrize(("value", "match"), [
    ("", r"density.module must name a module or a .py file, got ''"),
    (3, r"density.module must be a string, got 3")])
def test_a_module_that_names_nothing_is_refused(value, match):
    from hmapsearch.config.scenario import Scenario
    from hmapsearch.errors import HmapsearchError

    with pytest.raises(HmapsearchError, match=match):
        Scenario(name="x").override({"density.module": value})
