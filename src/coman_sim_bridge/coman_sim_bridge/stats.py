"""Per-step cost of the bridge's own work (step + publish), as 1 us histograms: O(1) per sample, no allocation."""
from __future__ import annotations

import time

import numpy as np

_BINS_US = 20_000  # 1 us bins up to 20 ms; slower samples land in the last bin


def _quantiles_us(hist: np.ndarray) -> tuple[float, float]:
    total = int(hist.sum())
    if total == 0:
        return float("nan"), float("nan")
    cumulative = np.cumsum(hist)
    median = int(np.searchsorted(cumulative, 0.5 * total))
    p99 = int(np.searchsorted(cumulative, 0.99 * total))
    return float(median), float(p99)


class StepTimer:
    def __init__(self):
        self._total = np.zeros(_BINS_US + 1, dtype=np.int64)
        self._recent = np.zeros(_BINS_US + 1, dtype=np.int64)
        self._started = 0.0

    def start(self) -> None:
        self._started = time.perf_counter()

    def stop(self, steps: int = 1) -> None:
        """Record the time since `start` as `steps` samples of an equal share each."""
        per_step_us = (time.perf_counter() - self._started) * 1e6 / steps
        slot = min(int(per_step_us), _BINS_US)
        self._total[slot] += steps
        self._recent[slot] += steps

    def recent_us(self) -> tuple[float, float]:
        """(median, p99) since the previous call."""
        result = _quantiles_us(self._recent)
        self._recent[:] = 0
        return result

    def total_us(self) -> tuple[float, float]:
        return _quantiles_us(self._total)
