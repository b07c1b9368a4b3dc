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
