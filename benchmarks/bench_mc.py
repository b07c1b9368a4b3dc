"""Monte Carlo throughput: the paper's tables end to end, engines, workers, memory in N."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import header
from hmapsearch.common.guards import cores
from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import load_scenario
from hmapsearch.experiments.experiment import run_experiment
from hmapsearch.experiments.reproduce import reproduce
from hmapsearch.runs.demo import paper_scenario
from hmapsearch.runs.runner import prepare
from hmapsearch.sim import run_trial, run_trials, trial_seed


def engines() -> None:
    header("Engines, one process: trials/s on one core")
    print(f"{'setup':<24} {'python loop':>12} {'compiled':>10} {'batched':>10} "
          f"{'batched/python':>15} {'batched/compiled':>17}")
    for table, variant, n in (("table1", "ppp/1", 200), ("table1", "exhaustive-road/2", 200),
                              ("table2", "ppp/1", 60)):
        setup = build_setup(prepare(paper_scenario(table), variant=variant))
        seeds = [trial_seed(0, i) for i in range(n)]
        run_trials(setup, seeds[:2])
        run_trial(setup, seeds[0], engine="python")
        t0 = time.perf_counter()
        for s in seeds[: max(n // 10, 5)]:
            run_trial(setup, s, engine="python")
        py = max(n // 10, 5) / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        for s in seeds:
            run_trial(setup, s)
        comp = n / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        run_trials(setup, seeds)
        bat = n / (time.perf_counter() - t0)
        print(f"{table + ' ' + variant:<24} {py:>12.0f} {comp:>10.0f} {bat:>10.0f} "
              f"{bat / py:>14.1f}x {bat / comp:>16.2f}x")


def workers() -> None:
    header("Workers: table2 (ppp/1, exhaustive-road/1), 60 trials each")
    sc = load_scenario(paper_scenario("table2"))
    rates = {}
    for w in (1, 2):
        run_experiment(sc, trials=2, variants=["ppp/1"], workers=w, progress=False)  # warm
        t0 = time.perf_counter()
        run_experiment(sc, trials=60, variants=["ppp/1", "exhaustive-road/1"], workers=w,
                       progress=False)
        rates[w] = 120 / (time.perf_counter() - t0)
        print(f"{w} worker(s): {rates[w]:7.1f} trials/s")
    print(f"speed-up of 2 workers over 1: {rates[2] / rates[1]:.2f}x")


def reproduce_trials(trials: int) -> int:
    """Trials ``reproduce all`` runs at ``trials`` per row (both readings, the speed sweep)."""
    from hmapsearch.experiments.studies import planned_studies, study_name, study_scenario

    return trials * sum(len(v) if v else len(study_scenario(study_name(t, r, s)).variants)
                        for t, r, s, v in planned_studies(["table1", "table2"]))


def reproduce_all(trials: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        reproduce("all", trials=trials, out=Path(d), workers=cores(), progress=False)
        return time.perf_counter() - t0


def peak_rss_mb(trials: int) -> tuple[float, float]:
    """Wall time and the peak RSS of ``hmapsearch mc table2`` run as a child process."""
    # a fresh wrapper process, so that the peak is this run's alone
    cmd = [sys.executable, "-m", "hmapsearch.cli", "mc", str(paper_scenario("table2")),
           "--trials", str(trials), "--no-progress", "--variant", "ppp/1"]
    code = (
        "import resource, subprocess, sys, time\n"
        "t0 = time.perf_counter()\n"
        f"subprocess.run({cmd!r}, "
        "check=True, stdout=subprocess.DEVNULL)\n"
        "print(time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout.split()
    return float(out[0]), float(out[1]) / 1024


def sweeps() -> None:
    header("Sweeps: load and validate a [sweep] of n variants (linear in n)")
    from hmapsearch.config.scenario import scenario_from_dict

    for n in (1000, 4000, 16000):
        t0 = time.perf_counter()
        scenario_from_dict({"sweep": {"run.seed": list(range(n))}})
        wall = time.perf_counter() - t0
        print(f"n = {n:>6}: {wall:6.2f} s, {1e6 * wall / n:5.0f} us per variant")


def main() -> None:
    engines()
    workers()
    sweeps()
    header(f"hmapsearch reproduce all, N = 50 per row, {cores()} workers")
    reproduce_all(2)  # warm the compile cache
    wall = reproduce_all(50)
    n = reproduce_trials(50)
    print(f"{wall:.1f} s wall for {n} trials: {n / wall:.0f} trials/s, "
          f"{n / wall / cores():.0f} trials/s per core")
    header("Memory in N: hmapsearch mc table2 --variant ppp/1 (peak RSS of any process)")
    for trials in (100, 1000):
        wall, rss = peak_rss_mb(trials)
        print(f"N = {trials:>5}: {wall:6.1f} s wall, peak RSS {rss:6.0f} MB")
    if os.environ.get("HMAPSEARCH_BENCH_FULL"):
        header("hmapsearch reproduce all, N = 1000 per row")
        wall = reproduce_all(1000)
        print(f"{wall:.0f} s wall for {reproduce_trials(1000)} trials")


if __name__ == "__main__":
    main()
