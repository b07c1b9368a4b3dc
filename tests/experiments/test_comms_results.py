"""The comms studies' tables and the paper's claim (``hmapsearch reproduce comms``), on records
made up so that the answer is known."""

from __future__ import annotations

import numpy as np

from hmapsearch.experiments import comms_results as cr
from hmapsearch.experiments.experiment import ExperimentResult, summarise
from hmapsearch.experiments.studies import study_scenario

N = 300


def _result(p_of):
    """Every channel and row; a trial of channel ``ch`` is found when a shared uniform of that
    trial is below ``p_of(ch)`` (so better channels find a superset: paired)."""
    u = np.random.default_rng(5).random(N)
    sc = study_scenario("comms/table2")
    res = ExperimentResult(scenario=sc)
    for conv in cr.ROWS:
        for ch in cr.channels():
            name = cr.variant(ch, conv)
            recs = [{"trial": i, "found": bool(u[i] < p_of(ch)), "T": 50 if u[i] < p_of(ch)
                     else None} for i in range(N)]
            res.records[name] = recs
            res.variants.append(summarise([r["found"] for r in recs],
                                          [r["T"] for r in recs if r["found"]], variant=name,
                                          planner="ppp", converging=conv, wall_s=0.0))
    return sc, res


def _quality(ch) -> float:
    r, loss, lat = ch
    reach = {"1": 0.0, "4": 0.1, "16": 0.2, "inf": 0.3}[r]
    return 0.4 + reach - 0.2 * float(loss) - 0.005 * int(lat)


def test_p_rising_with_channel_quality_holds_and_a_reversal_does_not():
    claims = cr.claims({"comms/table2": _result(_quality)})
    assert [c.holds for c in claims] == [True, True], [c.line() for c in claims]
    assert "reversals between neighbouring channels: none" in claims[0].figures

    def reversed_range(ch):  # range 16 better than inf, by far
        return _quality(ch) + (0.3 if ch[0] == "16" else 0.0)

    claims = cr.claims({"comms/table2": _result(reversed_range)})
    assert not claims[0].holds
    assert "range inf, loss 0, latency 0 below range 16, loss 0, latency 0" in claims[0].figures


def test_the_table_pairs_every_channel_with_perfect_communication(tmp_path):
    _, res = _result(_quality)
    md = cr.markdown("comms/table2", res, "reach")
    assert "| 2 | inf | 0 | 0 | " in md and "| 2 | 1 | 0.7 | 0 | " in md
    assert "(itself)" in md and md.count("\n| 3 |") == len(cr.channels())
    path = cr.range_figure("comms/table2", res, tmp_path / "f.png")
    assert path.stat().st_size > 0


def _made_up(name: str, seed: int, trials: int = 12):
    """Every variant of study ``name`` with made-up trials (a found one at T 40)."""
    u = np.random.default_rng(seed).random((len(cr.ROWS) * len(cr.channels()), trials))
    sc = study_scenario(name)
    res = ExperimentResult(scenario=sc)
    for row, name_v in zip(u, sc.variant_names(), strict=True):
        recs = [{"trial": i, "found": bool(x < 0.6), "T": 40 if x < 0.6 else None,
                 "steps": 60} for i, x in enumerate(row)]
        res.records[name_v] = recs
        res.variants.append(summarise([r["found"] for r in recs],
                                      [r["T"] for r in recs if r["found"]], variant=name_v,
                                      planner="ppp", converging=int(name_v[-1]),
                                      wall_s=float(seed)))
    return sc, res


def test_only_runs_that_study_and_reads_the_others_back_from_the_folder(tmp_path, monkeypatch):
    import json

    from hmapsearch.experiments import studies
    from hmapsearch.experiments.records import read_records
    from hmapsearch.experiments.reproduce import markdown_from_records

    runs = []

    def fake_run(names, **_):
        runs.append(list(names))
        return {n: _made_up(n, seed=len(runs)) for n in names}

    monkeypatch.setattr(studies, "run_studies", fake_run)
    monkeypatch.setattr(cr, "range_figure", lambda name, res, path: path)  # drawn above
    cr.reproduce_comms(trials=12, out=tmp_path, progress=False)
    before = json.loads((tmp_path / "reproduce.json").read_text())
    rows = read_records(tmp_path / "records.csv")
    _, written = cr.reproduce_comms(trials=12, out=tmp_path, progress=False,
                                    only=["comms/table1"])
    assert runs == [list(cr.STUDIES), ["comms/table1"]]
    assert tmp_path / "p-vs-range-table2.png" not in written  # its figure is kept
    after = json.loads((tmp_path / "reproduce.json").read_text())
    assert after["tables"]["comms/table2"] == before["tables"]["comms/table2"]  # run times too
    assert after["tables"]["comms/table1"] != before["tables"]["comms/table1"]
    now = read_records(tmp_path / "records.csv")
    assert [r for r in now if r["scenario"] == "comms/table2"] == [
        r for r in rows if r["scenario"] == "comms/table2"]
    assert (tmp_path / "reproduce.md").read_text() == markdown_from_records(after, now)


def test_only_refuses_an_unknown_study_and_a_folder_without_the_others(tmp_path, monkeypatch):
    import json

    import pytest

    from hmapsearch.errors import HmapsearchError
    from hmapsearch.experiments import studies

    monkeypatch.setattr(studies, "run_studies",
                        lambda names, **_: {n: _made_up(n, seed=1) for n in names})
    monkeypatch.setattr(cr, "range_figure", lambda name, res, path: path)
    with pytest.raises(HmapsearchError, match="--only 'comms/table3': the comms studies are"):
        cr.reproduce_comms(trials=12, out=tmp_path, only=["comms/table3"])
    with pytest.raises(HmapsearchError, match=r"comms/table2 is not in .* with 12 trials"):
        cr.reproduce_comms(trials=12, out=tmp_path, only=["comms/table1"])
    cr.reproduce_comms(trials=12, out=tmp_path, progress=False)
    with pytest.raises(HmapsearchError, match=r"comms/table2 is not in .* with 10 trials"):
        cr.reproduce_comms(trials=10, out=tmp_path, only=["comms/table1"])
    meta = json.loads((tmp_path / "reproduce.json").read_text())
    meta["tables"]["comms/table2"]["digest"] = "0" * 16  # the scenario changed since
    (tmp_path / "reproduce.json").write_text(json.dumps(meta))
    with pytest.raises(HmapsearchError, match=r"comms/table2 is not in .* as it is now"):
        cr.reproduce_comms(trials=12, out=tmp_path, only=["comms/table1"])
    assert not list(tmp_path.glob("*.tmp*"))


def test_only_is_for_reproduce_comms_alone(tmp_path, capsys):
    from hmapsearch.cli.main import main

    assert main(["reproduce", "table1", "--only", "comms/table1", "--out",
                 str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--only: reproduce table1 runs all its studies" in err
    assert not (tmp_path / "out" / "reproduce.json").exists()


SCALE_CASE = ["perfect/4", "limited/16"]


def _scale_records(store, sc):
    from hmapsearch.experiments.experiment import store_digest
    from hmapsearch.experiments.store import COLUMNS, Store

    db = Store(store, store_digest(sc), sc.name)
    try:
        return [tuple(r[c] for c in COLUMNS if c != "seconds") for r in db.rows()]
    finally:
        db.close()


def test_the_scaling_study_on_dask_is_the_study_on_local_workers(tmp_path):
    from distributed import LocalCluster

    from hmapsearch.experiments.experiment import run_experiment

    sc = study_scenario("scale/n56")
    paths = [str(tmp_path / f"{i}.sqlite") for i in range(4)]
    run = [dict(workers=1), dict(workers=2), dict(workers=2, dask="local")]
    for path, kw in zip(paths, run, strict=False):
        run_experiment(sc, trials=4, variants=SCALE_CASE, store=path, progress=False, **kw)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        run_experiment(sc, trials=4, variants=SCALE_CASE, store=paths[3], progress=False,
                       dask=cluster.scheduler_address)
    got = [_scale_records(p, sc) for p in paths]
    assert len(got[0]) == 8 and all(g == got[0] for g in got)


def test_reproduce_scale_writes_the_table_its_records_give(tmp_path, monkeypatch):
    from hmapsearch.experiments.reproduce import reproduce
    from hmapsearch.experiments.results import check_results

    monkeypatch.setattr(cr, "SCALE_STUDIES", ("scale/n56",))
    _, written = reproduce("scale", trials=2, out=tmp_path, workers=1, progress=False)
    assert {p.name for p in written} == {"reproduce.md", "reproduce.json", "records.csv"}
    md = (tmp_path / "reproduce.md").read_text(encoding="utf-8")
    assert [line.split(" | ")[1] for line in md.splitlines() if line.startswith("| 56² |")] == [
        "1", "4", "16", "64"]
    report = check_results(tmp_path, sample=4)
    assert not report.differences and report.checked == 4
