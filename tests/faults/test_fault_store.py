"""Class 6, the store under concurrency and restrictions: a second writer is refused at once, a
repeated variant runs once, a read-only complete store is summarised and exported."""

from __future__ import annotations

import csv
import time

import pytest
from faultkit import ROOT, assert_one_line, cli, stored_rows

from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import run_experiment, store_digest
from hmapsearch.experiments.store import Store

TABLE1 = ROOT / "scenarios" / "paper" / "table1.toml"
MC = ["--workers", "1", "--no-progress", "--variant", "ppp/1"]


@pytest.fixture(scope="module")
def table1():
    return load_scenario(TABLE1)


def test_a_second_writer_is_refused_at_once(tmp_path, table1):
    st = tmp_path / "s.sqlite"
    run_experiment(table1, trials=4, variants=["ppp/1"], workers=1, store=str(st),
                   progress=False)
    holder = Store(st, store_digest(table1), table1.name)  # another run writing this store
    assert holder.lock()
    try:
        t0 = time.monotonic()
        proc = cli("mc", TABLE1, "--trials", "8", *MC, "--store", st)
        assert time.monotonic() - t0 < 60  # at once: no waiting on the lock
        assert_one_line(proc, "is in use by another run")
        assert stored_rows(st) == 4
        proc = cli("mc", TABLE1, "--trials", "4", *MC, "--store", st)  # nothing left to run
        assert proc.returncode == 0, proc.stderr
        assert "0 trial(s) run, 4 taken from the store" in proc.stdout
    finally:
        holder.close()
    proc = cli("mc", TABLE1, "--trials", "8", *MC, "--store", st)  # released: it resumes
    assert proc.returncode == 0 and "4 trial(s) run, 4 taken" in proc.stdout, proc.stderr


def test_a_repeated_variant_runs_once(tmp_path, table1):
    res = run_experiment(table1, trials=6, variants=["ppp/1", "lawnmower/1", "ppp/1"],
                         workers=1, store=str(tmp_path / "s.sqlite"), progress=False)
    assert [v.variant for v in res.variants] == ["ppp/1", "lawnmower/1"]
    assert res.ran == 12 and stored_rows(tmp_path / "s.sqlite") == 12


def test_a_read_only_complete_store_is_summarised_and_exported(tmp_path, table1,
                                                              make_readonly):
    folder = tmp_path / "ro"
    folder.mkdir()
    st = folder / "s.sqlite"
    run_experiment(table1, trials=4, variants=["ppp/1"], workers=1, store=str(st),
                   progress=False)
    before = st.read_bytes()
    make_readonly(st)
    make_readonly(folder)
    proc = cli("mc", TABLE1, "--trials", "4", *MC, "--store", st, "--csv", tmp_path / "t.csv")
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "t.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 4
    assert_one_line(cli("mc", TABLE1, "--trials", "6", *MC, "--store", st),
                    "is read-only, and 2 trial(s) are still to run")
    assert st.read_bytes() == before
    with pytest.raises(HmapsearchError, match="read-only"):
        run_experiment(table1, trials=6, variants=["ppp/1"], workers=1, store=str(st),
                       progress=False)


@pytest.mark.parametrize("change, where, needle", [
    ("T = NULL", "found = 1", "(T = NULL, found = 1)"),
    ("T = 5", "found = 0", "(T = 5, found = 0)"),
    ("T = -1", "found = 1", "(T = -1, found = 1)"),
    ("T = 100000", "found = 1", "(T = 100000, found = 1)"),  # more than the steps it ran
    ("found = 2", "found = 1", "(found = 2, found = 2)"),
    ("steps = 'many'", "found = 0", "(steps = 'many', found = 0)"),
])
def test_a_damaged_store_row_is_one_line_naming_the_row(tmp_path, table1, change, where,
                                                        needle):
    import sqlite3

    st = tmp_path / "s.sqlite"
    run_experiment(table1, trials=12, variants=["ppp/1"], workers=1, store=str(st),
                   progress=False)
    con = sqlite3.connect(st)
    with con:  # 12 trials of ppp/1 hold some found and some not
        (trial,) = con.execute(f"SELECT MIN(trial) FROM trials WHERE {where}").fetchone()
        con.execute(f"UPDATE trials SET {change} WHERE trial = ?", (trial,))
    con.close()
    assert_one_line(cli("mc", TABLE1, "--trials", "12", *MC, "--store", st),
                    f"the row of variant 'ppp/1', trial {trial} is damaged {needle}",
                    "delete that row")
