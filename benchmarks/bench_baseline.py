"""The compiled trial against an earlier commit of the package, in one run.

The earlier sources are exported with ``git archive`` into a temporary folder; each side times
the same trials (table2 ``ppp/1`` and table1 ``ppp/1`` of the paper scenarios as they stood at
the split, ``tests/data/golden/``) in its own process, alternately, by
CPU time of the thread (other load on the machine then counts little), and the ratio of the
medians is printed. ``HMAPSEARCH_BENCH_BASELINE`` names the commit (default: :data:`DEFAULT`,
the last one before the trial setup became a view over its bundles; the performance page of
the docs names it too).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from common import header

ROOT = Path(__file__).resolve().parents[1]
#: The paper scenarios as they stood at the split (both trees read them alike).
GOLDEN = ROOT / "tests" / "data" / "golden"
#: The commit compared against when none is named: the package before ``assemble`` built the
#: trial's bundles itself (the one before, the split of the engine into ``sim/``: 8ecba85).
DEFAULT = "48dd5c159470"
SCRIPT = r"""
import sys, time, statistics
from hmapsearch.runs.runner import prepare
try:
    from hmapsearch.config.assemble import build_setup
except ImportError:  # the engine before the split
    from hmapsearch.sim import build_setup
from hmapsearch.sim import run_trial, trial_seed
path, variant, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
setup = build_setup(prepare(path, variant=variant))
run_trial(setup, trial_seed(0, 0), engine="compiled")
ts = []
for i in range(n):
    t0 = time.thread_time()
    run_trial(setup, trial_seed(0, i), engine="compiled")
    ts.append(time.thread_time() - t0)
print(statistics.median(ts))
"""


def _time(src: Path, table: str, variant: str, n: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(src)}
    path = str(GOLDEN / f"{table}.toml")
    out = subprocess.run([sys.executable, "-c", SCRIPT, path, variant, str(n)], env=env,
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    rev = os.environ.get("HMAPSEARCH_BENCH_BASELINE", DEFAULT)
    header(f"Compiled trial: this tree against commit {rev} (same run, alternating, CPU ms)")
    try:
        arch = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src", "scenarios"],
                              capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        print(f"(skipped: commit {rev} is not in this clone's history)")
        return
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(["tar", "-x", "-C", tmp], input=arch, check=True)
        old = Path(tmp) / "src"
        print(f"{'scenario':<16} {'before ms':>10} {'now ms':>8} {'now/before':>11}")
        for table, variant, n in (("table2", "ppp/1", 60), ("table1", "ppp/1", 200)):
            before, now = [], []
            for _ in range(5):
                before.append(_time(old, table, variant, n))
                now.append(_time(ROOT / "src", table, variant, n))
            b, a = statistics.median(before), statistics.median(now)
            print(f"{table + ' ' + variant:<16} {b * 1e3:>10.2f} {a * 1e3:>8.2f} {a / b:>11.2f}")


if __name__ == "__main__":
    main()
