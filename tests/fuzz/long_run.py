"""``make fuzz``: the fuzz suite in rounds for ``FUZZ_MINUTES`` minutes (default 30).

Each round runs ``pytest tests/fuzz`` with the ``long`` Hypothesis profile and a new random
seed (printed, so a round can be re-run). A failing test is reported (its case as generated,
not shrunk) and the rounds go on until the time is up. At the end: the failures and the number
of cases run, per test and in all, from the one line per case the suite writes to
``FUZZ_LOG``. Hypothesis's own statistics of every round are kept in ``fuzz-statistics.txt``
in the output folder (``out/fuzz``).
"""

from __future__ import annotations

import collections
import os
import random
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str]) -> int:
    minutes = float(argv[0]) if argv else float(os.environ.get("FUZZ_MINUTES", "30"))
    out = ROOT / "out" / "fuzz"
    out.mkdir(parents=True, exist_ok=True)
    log, stats = out / "cases.tsv", out / "fuzz-statistics.txt"
    log.write_text("")
    stats.write_text("")
    until = time.time() + 60 * minutes
    env = {**os.environ, "HYPOTHESIS_PROFILE": "long", "FUZZ_UNTIL": str(until),
           "FUZZ_LOG": str(log)}
    rounds, code, failures = 0, 0, []
    while time.time() < until - 10:
        rounds += 1
        seed = random.SystemRandom().randrange(2**32)
        print(f"fuzz round {rounds}: --hypothesis-seed={seed}", flush=True)
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", str(ROOT / "tests" / "fuzz"), "-q",
             "-p", "no:cacheprovider", f"--hypothesis-seed={seed}",
             "--hypothesis-show-statistics"],
            cwd=ROOT, env=env, capture_output=True, text=True)
        with stats.open("a") as f:
            f.write(f"=== round {rounds}, seed {seed}\n{proc.stdout}{proc.stderr}\n")
        if proc.returncode not in (0, 5):
            failed = [ln for ln in proc.stdout.splitlines() if ln.startswith("FAILED ")]
            failures += [f"round {rounds} (seed {seed}): {ln}" for ln in failed]
            print("\n".join(failed) or proc.stdout[-3000:], flush=True)
            code = 1
    per_test: collections.Counter[str] = collections.Counter()
    codes: collections.Counter[str] = collections.Counter()
    for line in log.read_text().splitlines():
        name, exit_code, _ = line.split("\t")
        per_test[name.split("[")[0]] += 1
        codes[exit_code] += 1
    for f in failures:
        print(f)
    for name, n in sorted(per_test.items()):
        print(f"{n:8d}  {name}")
    verdict = f"{len(failures)} failure(s)" if code else "no failure"
    print(f"fuzz: {sum(per_test.values())} cases in {rounds} round(s) over {minutes:g} min "
          f"(exit codes {dict(sorted(codes.items()))}); {verdict}; details in {stats}")
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
