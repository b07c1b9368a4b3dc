"""Every trial of the paper scenarios, as they stood when the engine was split
(``tests/data/golden/table1.toml``, ``table2.toml``), equals the records committed before the
split (``tests/data/golden/records.json``: every variant, trials 0-199, seed 2004).

The suite checks a part of them on both engines; ``python tests/sim/test_golden.py`` checks all
200 trials of every variant on both engines.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import load_scenario
from hmapsearch.sim import run_trial, run_trials, trial_seed

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "golden"
GOLDEN = json.loads((DATA / "records.json").read_text())


def _row(r) -> list:
    return [r.found, r.T, r.k_detect, r.k_arrival, r.steps, r.false_alarms, r.static_found]


def _check(table: str, variant: str, n: int, engine: str) -> None:
    sc = load_scenario(DATA / f"{table}.toml")
    setup = build_setup(sc.resolve(variant))
    seeds = [trial_seed(sc.run.seed, i) for i in range(n)]
    if engine == "batch":
        got = [_row(r) for r in run_trials(setup, seeds)]
    else:
        got = [_row(run_trial(setup, s, engine=engine)) for s in seeds]
    want = GOLDEN[f"{table}:{variant}"][:n]
    diff = [i for i, (a, b) in enumerate(zip(got, want, strict=True)) if a != b]
    assert not diff, f"{table} {variant} {engine}: trials {diff[:10]} differ"


VARIANTS = sorted({k.split(":", 1)[1] for k in GOLDEN})


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("table, n_batch, n_python", [("table1", 200, 20), ("table2", 40, 8)])
def test_paper_trials_equal_the_committed_records(table, variant, n_batch, n_python):
    _check(table, variant, n_batch, "batch")
    _check(table, variant, n_python, "python")


if __name__ == "__main__":  # the whole check: 2 tables x 9 variants x 200 trials x 3 engines
    for table in ("table1", "table2"):
        for variant in VARIANTS:
            for engine in ("batch", "compiled", "python"):
                _check(table, variant, 200, engine)
            print(table, variant, "equal on every engine", flush=True)
    sys.exit(0)
