"""What the benchmarks share: the best-of-N wall time of a call (scripts import it by name,
their folder being on the path when run as ``python benchmarks/bench_x.py``)."""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """(best wall time of ``repeat`` calls of ``fn`` [s], the last call's result)."""
    best = float('inf')
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result
