import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import load_scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.experiment import run_experiment, store_digest, summarise
from hmapsearch.experiments.store import COLUMNS, Store
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.sim import run_trial, run_trials, trial_seed

VARIANTS = ["ppp/1", "exhaustive-road/2"]


@pytest.fixture(scope="module")
def table1():
    return load_scenario(paper_scenario("table1"))


def records(store_path, sc):
    db = Store(store_path, store_digest(sc), sc.name)
    try:
        return [tuple(r[c] for c in COLUMNS if c != "seconds") for r in db.rows()]
    finally:
        db.close()


def test_batched_trials_equal_single_trials_and_seeds_are_reusable(table1):
    setup = build_setup(table1.resolve("exhaustive-road/1"))
    seeds = [trial_seed(9, i) for i in range(12)]
    single = [run_trial(setup, s).record() for s in seeds]
    assert [r.record() for r in run_trials(setup, seeds)] == single
    assert [run_trial(setup, s).record() for s in seeds] == single  # a seed does not drift


def test_one_worker_two_workers_and_dask_give_the_same_records(tmp_path, table1):
    a, b, c = tmp_path / "a.sqlite", tmp_path / "b.sqlite", tmp_path / "c.sqlite"
    r1 = run_experiment(table1, trials=20, variants=VARIANTS, workers=1, store=str(a),
                        progress=False)
    r2 = run_experiment(table1, trials=20, variants=VARIANTS, workers=2, store=str(b),
                        progress=False, chunk=3)
    r3 = run_experiment(table1, trials=20, variants=VARIANTS, workers=2, store=str(c),
                        progress=False, dask="local")
    assert records(a, table1) == records(b, table1) == records(c, table1)
    assert len(records(a, table1)) == 40

    def strip(r):
        return [{k: v for k, v in d.as_dict().items() if k != "wall_s"} for d in r.variants]

    assert strip(r1) == strip(r2) == strip(r3)


def test_resume_skips_finished_trials(tmp_path, table1):
    st = tmp_path / "s.sqlite"
    first = run_experiment(table1, trials=10, variants=["ppp/1"], workers=1, store=str(st),
                           progress=False)
    again = run_experiment(table1, trials=16, variants=["ppp/1"], workers=1, store=str(st),
                           progress=False)
    assert first.ran == 10 and again.ran == 6 and again.skipped == 10
    full = run_experiment(table1, trials=16, variants=["ppp/1"], workers=1, progress=False)
    assert again.variants[0].as_dict() | {"wall_s": 0} == full.variants[0].as_dict() | {
        "wall_s": 0}


def _wait_for_rows(st, n: int, proc, timeout: float) -> int:
    """Poll the store until it holds ``n`` trials (or the process ended, or time is up)."""
    deadline = time.monotonic() + timeout
    rows = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if st.exists():
            try:
                con = sqlite3.connect(f"file:{st}?mode=ro", uri=True, timeout=1)
                rows = con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
                con.close()
            except sqlite3.OperationalError:
                rows = 0
            if rows >= n:
                return rows
        time.sleep(0.05)
    return rows


def test_killed_run_resumes_to_the_uninterrupted_records(tmp_path, table1):
    st = tmp_path / "killed.sqlite"
    cmd = [sys.executable, "-m", "hmapsearch.cli", "mc", str(paper_scenario("table2")),
           "--trials", "100", "--workers", "2", "--store", str(st), "--no-progress",
           "--variant", "ppp/1", "--variant", "exhaustive-road/1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    n = _wait_for_rows(st, 16, proc, timeout=240)
    os.killpg(proc.pid, signal.SIGKILL)  # kill -9, workers too
    proc.wait()
    assert 0 < n < 200, n
    partial = len(records(st, load_scenario(paper_scenario("table2"))))
    assert partial < 200
    rc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert rc.returncode == 0, rc.stderr
    sc2 = load_scenario(paper_scenario("table2"))
    resumed = records(st, sc2)
    ref = tmp_path / "ref.sqlite"
    run_experiment(sc2, trials=100, variants=["ppp/1", "exhaustive-road/1"], workers=2,
                   store=str(ref), progress=False)
    assert resumed == records(ref, sc2)
    assert len(resumed) == 200 == len(set((r[0], r[1]) for r in resumed))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"trials": 0}, r"--trials must be an integer >= 1, got 0"),
    ({"trials": 5, "variants": ["ppp/7"]}, r"unknown variant 'ppp/7'"),
    ({"trials": 5, "dask": "tcp://127.0.0.1:9"}, r"cannot reach a scheduler at"),
])
def test_bad_input_leaves_the_store_untouched(tmp_path, table1, kwargs, match):
    st = tmp_path / "s.sqlite"
    run_experiment(table1, trials=3, variants=["ppp/1"], workers=1, store=str(st),
                   progress=False)
    before = st.read_bytes()
    with pytest.raises(HmapsearchError, match=match):
        run_experiment(table1, store=str(st), workers=1, progress=False, **kwargs)
    assert st.read_bytes() == before


def test_store_of_another_scenario_is_refused(tmp_path, table1):
    st = tmp_path / "s.sqlite"
    run_experiment(table1, trials=2, variants=["ppp/1"], workers=1, store=str(st),
                   progress=False)
    before = st.read_bytes()
    other = table1.override({"run.seed": 1})
    with pytest.raises(HmapsearchError, match=r"was written by scenario 'table1'"):
        run_experiment(other, trials=2, variants=["ppp/1"], workers=1, store=str(st),
                       progress=False)
    assert st.read_bytes() == before
    junk = tmp_path / "junk.sqlite"
    junk.write_text("not a database at all, just text" * 10)
    with pytest.raises(HmapsearchError, match="not a results store"):
        run_experiment(table1, trials=2, workers=1, store=str(junk), progress=False)


def test_summary_uses_wilson_and_t_intervals():
    from scipy import stats

    s = summarise([True] * 7 + [False] * 3, [10, 12, 14, 20, 8, 9, 30], variant="v",
                  planner="ppp", converging=1, wall_s=1.0)
    ci = stats.binomtest(7, 10).proportion_ci(method="wilson")
    assert s.P == 0.7 and s.P_ci95 == pytest.approx((ci.low, ci.high))
    t = np.array([10, 12, 14, 20, 8, 9, 30.0])
    assert s.T_mean == pytest.approx(t.mean()) and s.T_median == 12
    half = stats.t.ppf(0.975, 6) * t.std(ddof=1) / np.sqrt(7)
    assert s.T_ci95 == pytest.approx((t.mean() - half, t.mean() + half))
    none = summarise([False] * 4, [], variant="v", planner="ppp", converging=1, wall_s=0)
    assert none.T_mean is None and none.T_ci95 is None and none.P_ci95[0] == 0.0


def test_the_t_interval_of_the_mean_is_cut_at_zero():
    # T = 0, 0, 0, 10: mean 2.5, sd 5, sem 2.5; t(0.975, 3) = 3.18245, so the t interval is
    # 2.5 -+ 7.956 = (-5.456, 10.456): T cannot be negative, the lower end is 0
    s = summarise([True] * 4, [0, 0, 0, 10], variant="v", planner="ppp", converging=1,
                  wall_s=0)
    assert s.T_mean == 2.5
    assert s.T_ci95[0] == 0.0 and s.T_ci95[1] == pytest.approx(2.5 + 3.18245 * 2.5, abs=1e-4)


def test_cli_json_export_and_errors(tmp_path):
    st = tmp_path / "s.sqlite"
    base = [sys.executable, "-m", "hmapsearch.cli", "mc", str(paper_scenario("table1")),
            "--trials", "6", "--workers", "1", "--no-progress", "--variant", "ppp/1"]
    out = subprocess.run([*base, "--json", "--store", str(st), "--csv", str(tmp_path / "t.csv"),
                          "--parquet", str(tmp_path / "t.parquet")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    text = out.stdout[: out.stdout.rindex("}") + 1]
    data = json.loads(text)
    assert data["scenario"] == "table1"
    v = data["variants"][0]
    assert set(v) >= {"planner", "converging", "trials", "found", "P", "P_ci95", "T_mean",
                      "T_median", "T_ci95", "wall_s"}
    assert v["trials"] == 6 and v["planner"] == "ppp" and v["converging"] == 1
    import csv

    import pyarrow.parquet as pq

    with (tmp_path / "t.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6
    assert pq.read_table(tmp_path / "t.parquet").num_rows == 6
    for extra, match in ((["--trials", "0"], "--trials must be an integer >= 1"),
                         (["--variant", "nope"], "unknown variant 'nope'"),
                         (["--dask", "tcp://127.0.0.1:9", "--trials", "8"],
                          "cannot reach a scheduler")):  # Dask is only asked when work is left
        bad = subprocess.run([*base, "--store", str(st), *extra], capture_output=True,
                             text=True, timeout=300)
        assert bad.returncode == 2
        assert bad.stderr.strip().count("\n") == 0 and match in bad.stderr, bad.stderr


def test_ctrl_c_stops_cleanly_and_keeps_the_store(tmp_path):
    st = tmp_path / "int.sqlite"
    proc = subprocess.Popen([sys.executable, "-m", "hmapsearch.cli", "mc",
                             str(paper_scenario("table2")), "--trials", "600", "--workers", "2",
                             "--store", str(st), "--no-progress", "--variant", "ppp/1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    assert _wait_for_rows(st, 4, proc, timeout=240) >= 4  # trials are being stored
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends to the foreground group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    con = sqlite3.connect(st)
    n = con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    con.close()
    assert 0 < n < 600


def test_dask_scheduler_address_and_a_scenario_without_variants(table1):
    from distributed import LocalCluster

    fig4 = load_scenario(paper_scenario("fig4")).override({"run.stop_on_detection": True})
    local = run_experiment(fig4, trials=12, workers=1, progress=False)
    assert [v.variant for v in local.variants] == ["default"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        remote = run_experiment(fig4, trials=12, dask=cluster.scheduler_address, progress=False)
    strip = [{k: v for k, v in d.as_dict().items() if k != "wall_s"} for d in local.variants]
    assert strip == [{k: v for k, v in d.as_dict().items() if k != "wall_s"}
                     for d in remote.variants]


def test_a_worker_that_died_before_a_submit_is_one_error(tmp_path, table1, monkeypatch):
    from concurrent.futures.process import BrokenProcessPool

    from hmapsearch.experiments import experiment
    from hmapsearch.experiments.backends import LocalBackend

    backend = LocalBackend(2)
    with pytest.raises(BrokenProcessPool):  # a worker dies: the next submit raises
        backend.submit(os._exit, 1).result()
    monkeypatch.setattr(experiment, "_backend", lambda *args: backend)
    with pytest.raises(HmapsearchError, match=r"^a worker process died .* the same command "
                                              r"resumes$"):
        run_experiment(table1, trials=4, variants=["ppp/1"], workers=2, progress=False,
                       store=str(tmp_path / "s.sqlite"))


def test_the_eta_counts_from_after_the_first_chunks():
    # a first chunk that compiled kernels for 100 s, then 10 trials a second: 89 s left,
    # where the rate over the whole run would say about 1000 s
    import io

    from tqdm import tqdm

    from hmapsearch.experiments.experiment import restart_rate

    clock = [0.0]
    out = io.StringIO()
    bar = tqdm(total=1000, file=out, smoothing=0, mininterval=0)
    bar._time = lambda: clock[0]
    bar.start_t = bar.last_print_t = 0.0
    clock[0] = 100.0
    bar.update(10)
    shown = len(out.getvalue())
    restart_rate(bar)
    assert " 0/1000" not in out.getvalue()[shown:]  # the count shown never goes back to 0
    for _ in range(10):
        clock[0] += 1.0
        bar.update(10)
    d = bar.format_dict
    assert d["n"] == 110 and d["total"] == 1000
    rate = (d["n"] - d["initial"]) / d["elapsed"]
    assert rate == pytest.approx(10.0)
    assert (d["total"] - d["n"]) / rate == pytest.approx(89.0)
    bar.close()


def test_a_scenario_without_variants_takes_the_name_its_run_is_tabled_under():
    """A scenario with no variants is stored and tabled as ``default``: ``--variant default``
    names its one run (``mc``, ``run``, ``forecast``); any other name is refused as such."""
    fig4 = load_scenario(paper_scenario("fig4")).override({"run.max_steps": 5})
    assert not fig4.variants
    assert fig4.resolve("default") is fig4
    res = run_experiment(fig4, trials=2, variants=["default"], workers=1, progress=False)
    assert [v.variant for v in res.variants] == ["default"] and res.variants[0].trials == 2
    for call in (lambda: fig4.resolve("ppp/1"),
                 lambda: run_experiment(fig4, trials=2, variants=["ppp/1"], workers=1,
                                        progress=False)):
        with pytest.raises(HmapsearchError, match=r"^--variant: the scenario has no variants "
                                                  r"\(its one run is 'default'\), got 'ppp/1'$"):
            call()
