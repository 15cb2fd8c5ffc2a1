"""Throttled warnings keyed by input, so a flood of bad input produces a few clear lines per period.

Callers key by input (a topic, a parameter), never by the offending value: a fuzzer sending a new unknown name
in every message must not get one line per message, nor grow the table of keys. Malformed bytes get a key of
their own per input (`<input>.malformed`): a burst of bad contents must not hide that the wire itself is broken.
"""
from __future__ import annotations

import time


class ThrottledLogger:
    """At most `burst` lines per key per `period_s`; the lines left out are counted into the next one."""

    def __init__(self, logger, period_s: float = 2.0, burst: int = 5):
        self._logger = logger
        self._period = period_s
        self._burst = burst
        self._window: dict[str, list] = {}  # key -> [start of the current period, lines logged in it]
        self._suppressed: dict[str, int] = {}

    def warn(self, key: str, text: str) -> None:
        now = time.monotonic()
        window = self._window.get(key)
        if window is None or now - window[0] >= self._period:
            window = self._window[key] = [now, 0]
        if window[1] >= self._burst:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        window[1] += 1
        extra = self._suppressed.pop(key, 0)
        self._logger.warning(text + (f" ({extra} more like this suppressed)" if extra else ""))
