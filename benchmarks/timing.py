"""The one timing helper of the benchmark scripts: median wall time of repeated calls."""
from __future__ import annotations

import statistics
import time
from typing import Any, Callable


def timed_median(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Median wall time [s] of ``repeats`` calls of ``fn`` and the last call's result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn``."""
    return timed_median(fn, repeats)[0]
