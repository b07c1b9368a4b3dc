"""Guards that refuse, in one line and before the work starts, what would run for minutes
before any message: long propagations, huge sweeps, long lists, huge files."""

import pytest

from hmapsearch.common import guards
from hmapsearch.config.scenario import load_scenario, scenario_from_dict
from hmapsearch.config.sections import MAX_SNAPSHOTS, RunConfig
from hmapsearch.errors import HmapsearchError


def test_durations_read_in_their_unit():
    assert [guards.format_duration(s) for s in (0.5, 42, 90, 7200, 3 * 86400, 2 * 3.16e7)] == [
        "0.5 s", "42 s", "1.5 min", "2 h", "3 days", "2 years"]


def test_work_beyond_the_limit_is_refused_with_its_cost(monkeypatch):
    guards.check_work(1e11, "x", "y")  # at the limit: runs
    with pytest.raises(HmapsearchError, match=r"^what: 2e\+11 cell updates, about 3.33 min of "
                       r"computing, more than the limit of 1e\+11: ask less, or raise the limit "
                       r"with HMAPSEARCH_MAX_CELL_UPDATES=2e\+11$"):
        guards.check_work(2e11, "what", "ask less")
    monkeypatch.setenv(guards.WORK_ENV, "3e11")
    guards.check_work(2e11, "what", "ask less")
    monkeypatch.setenv(guards.WORK_ENV, "lots")
    with pytest.raises(HmapsearchError, match="HMAPSEARCH_MAX_CELL_UPDATES must be a number"):
        guards.check_work(1, "what", "ask less")


def test_a_sweep_of_more_variants_than_the_limit_is_refused_before_any_is_made(tmp_path):
    # 20^5 combinations: 3.2 million variants, each checked as the file is read (~1 ms each)
    vals = ", ".join(str(i) for i in range(1, 21))
    p = tmp_path / "sweep.toml"
    p.write_text("[sweep]\n" + "".join(f'"{k}" = [{vals}]\n' for k in (
        "run.seed", "run.max_steps", "run.arrival_radius", "vehicles.drive_lookahead",
        "map.n")), encoding="utf-8")
    with pytest.raises(HmapsearchError, match=r"3200000 combinations: 3200000 variants, more "
                       r"than the limit of 10000: each is checked when the file is read \(about "
                       r"53.3 min for 3200000\).*HMAPSEARCH_MAX_VARIANTS=3200000"):
        load_scenario(p)
    many = [{"name": f"v{i}"} for i in range(10_001)]
    with pytest.raises(HmapsearchError, match=r"^variants: 10001 variants, more than the limit"):
        scenario_from_dict({"variants": many})
    assert len(scenario_from_dict({"variants": many[:10_000]}).variants) == 10_000


def test_more_snapshots_than_run_can_keep_are_refused_before_each_is_checked():
    with pytest.raises(HmapsearchError, match=r"run.snapshots lists 1001 steps, more than 1000"):
        scenario_from_dict({"run": {"snapshots": ["not checked"] * (MAX_SNAPSHOTS + 1)}})
    with pytest.raises(HmapsearchError, match=r"run.snapshots lists 1001 steps"):
        RunConfig(snapshots=tuple(range(MAX_SNAPSHOTS + 1)))
    assert len(RunConfig(snapshots=tuple(range(MAX_SNAPSHOTS))).snapshots) == MAX_SNAPSHOTS


def test_a_configuration_file_too_large_to_read_quickly_is_refused_unread(tmp_path):
    # a million snapshots: 7.9 MB of TOML, about 30 s to parse under load
    p = tmp_path / "big.toml"
    p.write_text("[run]\nsnapshots = [" + ", ".join(map(str, range(10**6))) + "]\n",
                 encoding="utf-8")
    with pytest.raises(HmapsearchError, match=r"scenario '.*big.toml' is 7.9 MB, more than the "
                       r"1 MB a configuration file may be"):
        load_scenario(p)


def test_all_cores_means_the_cores_this_process_may_run_on(monkeypatch):
    """``--workers 0`` counts the CPUs the process is allowed (a container's or taskset's),
    not the machine's: 64 cores on the machine, 2 in the affinity mask gives 2."""
    monkeypatch.setattr(guards.os, "cpu_count", lambda: 64)
    monkeypatch.setattr(guards.os, "sched_getaffinity", lambda pid: {3, 5}, raising=False)
    assert guards.cores(0) == 2
    assert guards.cores(7) == 7


def test_sizes_and_counts_past_a_floats_range_are_written_in_powers_of_ten(monkeypatch):
    assert guards.format_bytes(1.5e9) == "1.5 GB"
    assert guards.format_bytes(10**600) == "1.0e+585 PB"
    monkeypatch.setenv(guards.MEMORY_ENV, "1G")
    with pytest.raises(HmapsearchError) as err:
        guards.check_grid(10**300, 10**300, "grid.cell = 1e-300")
    message = str(err.value)
    assert "a grid of 1.0e+300 x 1.0e+300 cells needs about 2.0e+587 PB" in message
    assert f"{guards.MEMORY_ENV}=" not in message  # no machine has that much to raise the limit to
