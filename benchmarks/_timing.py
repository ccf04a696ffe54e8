"""Wall-time helper shared by the benchmark scripts (imported from the scripts' own folder)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def best_and_median(function: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Best and median wall time of ``function`` over ``repeats`` calls [s]."""
    elapsed = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        elapsed.append(time.perf_counter() - start)
    return min(elapsed), float(np.median(elapsed))
