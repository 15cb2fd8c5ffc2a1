"""The robot's clock as a subscriber of /joint_states sees it: silence (the bridge or the link is down) and a
restart (the stamps begin again from an earlier time after a silence: a new robot session, e.g. the bridge
restarted from t = 0). ROS-free; the nodes feed it stamps and wall times and log what it reports.

A stamp that goes back *without* a silence is not a restart (an out-of-order or forged message must not make
the controllers drop what they hold); what a node does with such a message is its input checks' business.
"""
from __future__ import annotations


class RobotClock:
    def __init__(self, restart_silence_s: float = 1.0):
        self.restart_silence_s = float(restart_silence_s)
        self.latest: float | None = None  # last stamp [s, robot time]
        self._last_wall: float | None = None
        self.silent = False  # a silence has been reported and no state has come since

    def is_restart(self, stamp_s: float, wall_s: float) -> bool:
        """Whether a joint state stamped `stamp_s` arriving at `wall_s` would start a new robot session (an
        earlier stamp after a silence); changes nothing."""
        gap = 0.0 if self._last_wall is None else wall_s - self._last_wall
        return self.latest is not None and stamp_s < self.latest and gap >= self.restart_silence_s

    def observe(self, stamp_s: float, wall_s: float) -> tuple[bool, float]:
        """A joint state stamped `stamp_s` arrived at wall time `wall_s`: (new robot session, silence before it
        [s, wall])."""
        gap = 0.0 if self._last_wall is None else wall_s - self._last_wall
        restarted = self.is_restart(stamp_s, wall_s)
        self.latest, self._last_wall, self.silent = stamp_s, wall_s, False
        return restarted, gap

    def went_silent(self, wall_s: float) -> bool:
        """True once per silence: no joint state for `restart_silence_s` of wall time after at least one."""
        if self.silent or self._last_wall is None or wall_s - self._last_wall < self.restart_silence_s:
            return False
        self.silent = True
        return True
