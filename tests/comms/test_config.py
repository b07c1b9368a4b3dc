"""The [comms] section: bad values are one line naming the field; no table, no change."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from comms_helpers import small

from hmapsearch.comms.config import CommsConfig
from hmapsearch.config.scenario import scenario_from_dict
from hmapsearch.errors import HmapsearchError


@pytest.mark.parametrize("key,value,message", [
    ("loss", 1.5, "comms.loss must be <= 1, got 1.5"),
    ("latency", -1, "comms.latency must be >= 0, got -1"),
    ("range", 0, "comms.range must be > 0, got 0"),
    ("period", 0, "comms.period must be >= 1, got 0"),
    ("relay", "yes", "comms.relay must be"),
    ("rnage", 3, "rnage"),
])
def test_bad_values_are_refused_naming_the_field(key, value, message):
    with pytest.raises(HmapsearchError, match=message.replace("(", "\\(")):
        scenario_from_dict(small({key: value}))


def test_a_table_turns_the_channel_on_and_no_table_leaves_the_digest_alone():
    off = scenario_from_dict(small())
    on = scenario_from_dict(small({"range": 4}))
    assert not off.comms.enabled and on.comms.enabled and on.comms.range == 4
    assert "comms" not in off.to_dict() and "comms" in on.to_dict()
    assert on.override({"comms.loss": 0.3}).comms.loss == 0.3
    assert off.override({"comms.loss": 0.3}).comms.enabled  # a comms key turns it on
    from hmapsearch.config.scenario import digest

    assert digest(on, "pairing") == digest(off, "pairing")  # the same targets


def test_the_window_and_the_range_in_world_units():
    assert CommsConfig(latency=5, period=2).window == 7
    assert CommsConfig(history=0, latency=5).window == 0
    assert CommsConfig(range=math.inf).range_cells(2.0, 2.0) == (math.inf, 1.0, 1.0)
    assert CommsConfig(range_m=100.0).range_cells(25.0, 30.0) == (100.0, 25.0, 30.0)
    with pytest.raises(HmapsearchError, match="give one"):
        CommsConfig(range=3, range_m=10)


def test_a_bad_value_on_the_command_line_is_one_line_and_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\n[comms]\nloss = 1.5\n')
    proc = subprocess.run([sys.executable, "-m", "hmapsearch.cli", "mc", str(f), "--trials",
                           "1"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "comms.loss must be <= 1, got 1.5" in proc.stderr


def test_the_beliefs_bytes_per_cell_count_every_vehicle_diverged():
    # window = latency + period = 3: a converging vehicle holds 4 + 2 * 3 arrays, a
    # drive-search one its static prior
    assert CommsConfig(enabled=True, latency=2).belief_cell_bytes(5, 4) == 8 * (4 * 10 + 1)
    assert CommsConfig().belief_cell_bytes(5, 4) == 0


def test_a_comms_trial_whose_beliefs_would_not_fit_is_refused_before_it_runs(monkeypatch):
    from hmapsearch.config.assemble import build_setup

    # 512 x 512, 64 converging: 512² x (112 + 64) B = 46.1 MB of trial, and 512² x 8 B x 64 x 6
    # = 805.3 MB of beliefs
    big = {"map": {"kind": "road_network", "n": 512, "width": 4},
           "vehicles": {"count": 64, "converging": 64}}
    monkeypatch.setenv("HMAPSEARCH_MAX_MEMORY", "300M")
    build_setup(scenario_from_dict(big))  # without [comms]: fits
    with pytest.raises(HmapsearchError, match=r"^map\.n = 512: one trial on a 512 x 512 map "
                                              r"needs about 851\.4 MB"):
        build_setup(scenario_from_dict({**big, "comms": {"range": 16.0}}))
