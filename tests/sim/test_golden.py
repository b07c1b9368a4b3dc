"""Every trial of the paper scenarios, as they stood when the engine was split
(``tests/data/golden/table1.toml``, ``table2.toml``), equals the records committed before the
split (``tests/data/golden/records.json``: every variant, trials 0-199, seed 2004).

The suite checks a part of them on both engines; ``python tests/sim/test_golden.py`` checks all
200 trials of every variant on both engines.

With a perfect ``[comms]`` channel (``range = inf``, ``loss = 0``, ``latency = 0``, a broadcast
every step) every vehicle keeps its own belief (:mod:`hmapsearch.comms`) and the PPP variants'
trials are the same records (the exhaustive and lawnmower planners have no decentralised form
and are refused with ``[comms]``).
"""

from __future__ import annotations

import json
import math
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


#: The perfect channel: every belief is the shared one at every step.
PERFECT = {"comms.range": math.inf, "comms.loss": 0.0, "comms.latency": 0, "comms.period": 1}


def _check(table: str, variant: str, n: int, engine: str) -> None:
    sc = load_scenario(DATA / f"{table}.toml")
    comms = engine == "comms"
    if comms:
        sc = sc.override(PERFECT)
    setup = build_setup(sc.resolve(variant))
    assert (setup.comms is not None) == comms  # a belief per vehicle exactly with the channel
    seeds = [trial_seed(sc.run.seed, i) for i in range(n)]
    if engine == "batch":
        got = [_row(r) for r in run_trials(setup, seeds)]
    else:
        got = [_row(run_trial(setup, s, engine="auto" if comms else engine)) for s in seeds]
    want = GOLDEN[f"{table}:{variant}"][:n]
    diff = [i for i, (a, b) in enumerate(zip(got, want, strict=True)) if a != b]
    assert not diff, f"{table} {variant} {engine}: trials {diff[:10]} differ"


VARIANTS = sorted({k.split(":", 1)[1] for k in GOLDEN})


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("table, n_batch, n_python", [("table1", 200, 20), ("table2", 40, 8)])
def test_paper_trials_equal_the_committed_records(table, variant, n_batch, n_python):
    _check(table, variant, n_batch, "batch")
    _check(table, variant, n_python, "python")


#: The variants with a decentralised form (PPP).
PPP_VARIANTS = [v for v in VARIANTS if v.startswith("ppp/")]


@pytest.mark.parametrize("variant", PPP_VARIANTS)
@pytest.mark.parametrize("table, n", [("table1", 40), ("table2", 8)])
def test_with_a_perfect_channel_the_paper_trials_equal_the_committed_records(table, variant, n):
    _check(table, variant, n, "comms")


if __name__ == "__main__":  # the whole check: 2 tables x 9 variants x 200 trials x 3 engines,
    for table in ("table1", "table2"):  # and the PPP variants with a perfect channel
        for variant in VARIANTS:
            engines = ("batch", "compiled", "python") + (("comms",) if variant in PPP_VARIANTS
                                                         else ())
            for engine in engines:
                _check(table, variant, 200, engine)
            print(table, variant, "equal on every engine", flush=True)
    sys.exit(0)
