"""The timing loop of the bench scripts. A script run as ``python bench/NAME.py`` has bench/ on
its import path, so each does ``from timing import wall_times``."""

from __future__ import annotations

import time
from collections.abc import Callable


def wall_times(step: Callable[[], object], repeats: int, warmup: int = 0,
               sync: Callable[[], object] | None = None) -> list[float]:
    """Wall-clock seconds of ``repeats`` calls of ``step``, after ``warmup`` untimed ones.
    ``sync`` (e.g. torch.cuda.synchronize) runs after every call, so queued device work counts."""
    finish = sync or (lambda: None)
    for _ in range(warmup):
        step()
        finish()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        step()
        finish()
        times.append(time.perf_counter() - start)
    return times
