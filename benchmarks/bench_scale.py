"""Scalability (scenarios/scale/): per-step cost against map size and vehicle count with the
fitted growth exponents, the beliefs' memory and the peak memory of the largest trials, and the
cost of a trial (what the P/T table at N = 200, ``hmapsearch reproduce scale``, costs), and
that table's P and T per cell as ``make results`` committed them (``results/scale``).

Each cell runs consecutive trials 0, 1, ... of its variant (each from step 0 to its end) until
``STEPS`` steps are done, and gives this process's CPU seconds per step (other work on a
shared machine does not inflate it). The exponents are least-squares slopes of log cost: ``a``
over the map's cells at a fixed vehicle count, ``b`` over the vehicles at a fixed map size.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from common import header

SIZES = (56, 128, 256, 512)
COUNTS = (1, 4, 16, 64)
CHANNELS = ("perfect", "limited")
STEPS = int(os.environ.get("HMAPSEARCH_BENCH_SCALE_STEPS", "40"))


def _setup(n: int, variant: str, sets: dict | None = None):
    from hmapsearch.config.assemble import build_setup
    from hmapsearch.config.catalog import shipped
    from hmapsearch.runs.runner import prepare

    sc = prepare(shipped(f"scale/n{n}"), variant=variant)
    sc = sc.override(sets) if sets else sc
    return build_setup(sc), sc.run.seed


def cell_cost(n: int, variant: str, steps: int = STEPS) -> tuple[float, float, int]:
    """``(CPU s per step, CPU s per trial, trials)`` over consecutive trials until ``steps``
    steps are done (the last trial run to its end)."""
    from hmapsearch.sim import trial_seed

    setup, seed = _setup(n, variant)
    done = trials = 0
    cpu = 0.0
    while done < steps:
        trial = setup.comms.trial_class(setup, trial_seed(seed, trials))
        t0 = time.process_time()
        while not trial.done:
            trial.run_until(trial.k + 1)
        cpu += time.process_time() - t0
        done += trial.k
        trials += 1
    return cpu / done, cpu / trials, trials


def slope(xs, ys) -> float:
    """The least-squares slope of ``log y`` against ``log x``."""
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def costs() -> dict[tuple[str, int, int], tuple[float, float, int]]:
    cell_cost(56, "limited/4", steps=1)  # compile
    out = {}
    for ch in CHANNELS:
        for n in SIZES:
            for m in COUNTS:
                out[(ch, n, m)] = cell_cost(n, f"{ch}/{m}")
    return out


def print_costs(out) -> None:
    for ch in CHANNELS:
        header(f"Per-step cost, {ch} channel: ms CPU per step (b: exponent in vehicles)")
        print(f"{'map':>6} " + " ".join(f"{m:>5} UAV" for m in COUNTS) + f" {'b':>6}")
        for n in SIZES:
            row = [1e3 * out[(ch, n, m)][0] for m in COUNTS]
            print(f"{n:>4}^2 " + " ".join(f"{c:>9.2f}" for c in row)
                  + f" {slope(COUNTS, row):>6.2f}")
        a = [slope([n * n for n in SIZES], [out[(ch, n, m)][0] for n in SIZES]) for m in COUNTS]
        print(f"{'a':>6} " + " ".join(f"{x:>9.2f}" for x in a) + "   (a: exponent in cells)")
    header(f"CPU s per trial, and N = 200 trials of the cell on one core (min); {STEPS} "
           "steps timed per cell")
    print(f"{'channel':<8} {'map':>6} " + " ".join(f"{m:>13} UAV" for m in COUNTS))
    for ch in CHANNELS:
        for n in SIZES:
            row = [out[(ch, n, m)][1] for m in COUNTS]
            print(f"{ch:<8} {n:>4}^2 " + " ".join(f"{t:>7.2f} ({200 * t / 60:>5.0f})"
                                                   for t in row))


_PEAK = """
import json, resource, sys
def hwm():  # this process's own peak (VmHWM; ru_maxrss keeps the parent's across fork + exec)
    try:
        with open("/proc/self/status") as fh:
            return next(int(x.split()[1]) for x in fh if x.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
from hmapsearch.comms.belief import belief_bytes, distinct
from hmapsearch.comms.engine import CommsTrial
from hmapsearch.sim import trial_seed
sys.path.insert(0, {here!r})
from bench_scale import _setup
CommsTrial.share_beliefs = {share}
CommsTrial.merge_beliefs = {merge}
setup, seed = _setup({n}, {variant!r}, {sets!r})
rss0 = hwm()
t = setup.comms.trial_class(setup, trial_seed(seed, 0))
most, groups = 0, 0
while not t.done and t.k < {cap}:
    t.run_until(t.k + 1)
    most = max(most, belief_bytes(t.beliefs))
    groups = max(groups, len(distinct(t.beliefs)))
print(json.dumps([rss0 / 1024, hwm() / 1024,
                  most / 2**20, groups, t.k]))
"""


def peak(n: int, variant: str, share: bool = True, cap: int = 10**9, *, merge: bool = True,
         sets: dict | None = None) -> list:
    """``[RSS after the setup MB, peak RSS MB, most belief MB, most distinct beliefs,
    steps]`` of trial 0 of a cell, run in a fresh process (``merge``: beliefs that agree
    again are shared again; ``sets``: scenario keys changed)."""
    code = _PEAK.format(here=os.path.dirname(os.path.abspath(__file__)), share=share, n=n,
                        variant=variant, cap=cap, merge=merge, sets=sets)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    return json.loads(out.splitlines()[-1])


def memory() -> None:
    header("Memory: one trial in a fresh process (peak RSS; the beliefs' arrays at their "
           "largest, a shared array counted once)")
    print(f"{'cell':<40} {'setup MiB':>9} {'peak MiB':>8} {'beliefs MiB':>11} {'distinct':>9} "
          f"{'per UAV MiB':>11} {'steps':>6}")
    # the last two: a broadcast every third step (latency 0) tells every UAV everything, and
    # the beliefs agree again at each; shared again, or kept apart once parted
    third = {"comms.period": 3}
    cells = [(256, "limited/64", True, None, True, None),
             (512, "perfect/64", True, None, True, None),
             (512, "perfect/64", False, 40, True, None),
             (512, "limited/64", True, None, True, None),
             (512, "perfect/64", True, None, True, third),
             (512, "perfect/64", True, None, False, third)]
    for n, variant, share, cap, merge, sets in cells:
        rss0, rss, most, groups, k = peak(n, variant, share, cap or 10**9, merge=merge,
                                          sets=sets)
        label = f"{n}^2 {variant}" + ("" if share else " unshared") + (
            f" ({cap} steps)" if cap else "") + (" period 3" if sets else "") + (
            "" if merge else " not re-merged")
        print(f"{label:<40} {rss0:>9.0f} {rss:>8.0f} {most:>11.1f} {groups:>9} "
              f"{most / 64:>11.2f} {k:>6}")
    cell = 8 * 512 * 512 / 2**20
    print(f"one 512^2 float64 array: {cell:.1f} MiB; a converging vehicle's own belief holds "
          f"4 + 2 x comms.history of them (static prior, two density buffers, search map, "
          f"and a density and search map per kept step): {6 * cell:.0f} MiB at history 1")


RECORDS = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "results",
                       "scale", "records.csv")


def outcomes(path: str = RECORDS) -> None:
    """P and mean T per cell from the committed records of ``make results`` (``hmapsearch
    reproduce scale``: 200 trials per cell are minutes to hours, not a benchmark's run);
    ``docs/how-to/scale.md`` has them with intervals and the paired comparison."""
    import csv

    if not os.path.exists(path):
        print(f"no {os.path.relpath(path)}: run make results for P and T")
        return
    cells: dict[tuple[str, str], list[tuple[int, float]]] = {}
    with open(path, newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            t = float(r["T"]) if r["T"] else float("nan")
            cells.setdefault((r["scenario"], r["variant"]), []).append((int(r["found"]), t))
    n = {len(v) for v in cells.values()}
    header(f"P and T per cell (results/scale/records.csv, make results: "
           f"{'/'.join(str(k) for k in sorted(n))} trials per cell; T in steps over the found)")
    print(f"{'channel':<8} {'map':>6} " + " ".join(f"{m:>13} UAV" for m in COUNTS))
    for ch in CHANNELS:
        for size in SIZES:
            row = []
            for m in COUNTS:
                got = cells.get((f"scale/n{size}", f"{ch}/{m}"))
                if not got:
                    row.append(f"{'-':>17}")
                    continue
                found = [t for ok, t in got if ok]
                tm = f"{np.mean(found):.1f}" if found else "-"
                row.append(f"{100 * len(found) / len(got):>8.0f}% {tm:>7}")
            print(f"{ch:<8} {size:>4}^2 " + " ".join(row))


def main() -> None:
    out = costs()
    print_costs(out)
    memory()
    outcomes()


if __name__ == "__main__":
    main()
