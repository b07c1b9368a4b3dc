"""Small timing helpers shared by the benchmarks (median of repeats, after a warm-up)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_time(fn: Callable[[], object], *, repeat: int = 7, number: int = 1,
                warmup: int = 1, clock: Callable[[], float] = time.perf_counter) -> float:
    """Median seconds of one call of ``fn`` over ``repeat`` rounds of ``number`` calls: wall
    seconds, or by ``clock`` (``time.process_time``: this process's CPU seconds, which other
    work on a shared machine does not inflate)."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        samples.append((clock() - t0) / number)
    return statistics.median(samples)


def header(title: str) -> None:
    print(f"\n## {title}")
