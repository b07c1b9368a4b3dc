"""Small timing helpers shared by the benchmarks (median of repeats, after a warm-up)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_time(fn: Callable[[], object], *, repeat: int = 7, number: int = 1,
                warmup: int = 1) -> float:
    """Median wall seconds of one call of ``fn`` over ``repeat`` rounds of ``number`` calls."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)


def header(title: str) -> None:
    print(f"\n## {title}")
