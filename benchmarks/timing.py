"""The one timing helper of the benchmark scripts: median wall time of repeated calls."""
from __future__ import annotations

import statistics
import time
from typing import Any, Callable


def timed_median(fn: Callable[[], Any], repeats: int, clock: Callable[[], float] = time.perf_counter
                 ) -> tuple[float, Any]:
    """Median time [s] of ``repeats`` calls of ``fn`` and the last call's result.

    ``clock`` is wall time by default; ``time.process_time`` (CPU time of this process) is less
    sensitive to other processes competing for the cores.
    """
    times, out = [], None
    for _ in range(repeats):
        t0 = clock()
        out = fn()
        times.append(clock() - t0)
    return statistics.median(times), out


def median_time(fn: Callable[[], Any], repeats: int, clock: Callable[[], float] = time.perf_counter) -> float:
    """Median time [s] of ``repeats`` calls of ``fn`` (see :func:`timed_median`)."""
    return timed_median(fn, repeats, clock)[0]
