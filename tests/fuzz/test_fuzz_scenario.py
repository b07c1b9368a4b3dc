"""Fuzz: generated scenario files through ``mc`` and ``run``."""

from __future__ import annotations

import tempfile
from pathlib import Path

import fuzzkit
from hypothesis import given
from hypothesis import strategies as st
from scenariogen import scenario, scenario_text

COMMANDS = st.sampled_from(["mc", "mc", "mc-json", "mc-store", "run", "run-default-out"])


def argv_for(command: str, trials: int) -> list[str]:
    mc = ["mc", "s.toml", "--trials", str(trials), "--workers", "1", "--no-progress"]
    return {
        "mc": mc,
        "mc-json": [*mc, "--json"],
        "mc-store": [*mc, "--store", "out/s.sqlite", "--csv", "out/s.csv"],
        "run": ["run", "s.toml", "--out", "out", "--no-gif"],
        "run-default-out": ["run", "s.toml", "--no-gif"],
    }[command]


def check_scenario(data: dict, files: dict, command: str, trials: int, log=None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        box = fuzzkit.Sandbox(Path(tmp) / "root")
        text = scenario_text(data)
        box.write("s.toml", text)
        for name, content in files.items():
            box.write(name, content)
        argv = argv_for(command, trials)
        out = fuzzkit.run(argv, box)
        if log:
            log(out)
        fuzzkit.check(out, box, argv, f"--- s.toml ---\n{text}")


@given(case=scenario(), command=COMMANDS, trials=st.integers(0, 2))
def test_a_generated_scenario_is_run_or_refused_in_one_line(warm, log_case, case, command,
                                                            trials):
    data, files = case
    check_scenario(data, files, command, trials, log_case)
