"""Throttled warnings keyed by reason, so a flood of bad input produces one clear line per period."""
from __future__ import annotations

import time


class ThrottledLogger:
    def __init__(self, logger, period_s: float = 2.0):
        self._logger = logger
        self._period = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self._period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        extra = self._suppressed.pop(key, 0)
        self._last[key] = now
        self._logger.warning(text + (f" ({extra} more like this suppressed)" if extra else ""))
