"""Run every benchmark and print its figures (``make bench``). Nothing here is asserted."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

MODULES = ["bench_density", "bench_particles", "bench_sim", "bench_baseline", "bench_mc",
           "bench_env", "bench_mixture", "bench_forecast", "bench_scale"]

if __name__ == "__main__":
    only = sys.argv[1:]
    for name in MODULES:
        if only and name not in only:
            continue
        importlib.import_module(name).main()
