"""A setting that moves to a new value linearly over a span of robot time instead of stepping.

Why for posture_beta (the paper's switch of the last level from pure posture to a mix with the minimum effort):
a step of the last level's weights moves every joint at its velocity limit for tens of milliseconds (16 mrad per
4 ms tick on the paper's stack), and at that speed the first-order IK leaves a second-order error in the tasks
it holds above: 0.02 mm per 4 ms tick on the wrists and the CoM, 0.037 mm when a tick spans 8 ms. Ramped over
0.5 s the joints move ten times slower, the held tasks stay within 0.0002-0.0006 mm, and the gravity torques
reach the same value (measured offline on config/wbc_stack.yaml, docs/wbc.md).
"""
from __future__ import annotations


class LinearRamp:
    """`value` goes from where it is to `set_target`'s target in `duration_s` of the caller's clock."""

    def __init__(self, value: float):
        self.reset(value)

    def reset(self, value: float) -> None:
        """At `value` now, no ramp."""
        self.value = self._start = self.target = float(value)
        self._t0 = 0.0
        self._duration = 0.0

    def set_target(self, target: float, t: float, duration_s: float) -> None:
        """From the value at time `t` (mid-ramp: the ramp's value then, whether or not `at` was called since: a
        standby IK mirrors the ramp without ticking) to `target` at `t + duration_s` (at once if duration_s <= 0)."""
        if duration_s <= 0.0:
            self.reset(target)
            return
        self._start, self.target = self.at(t), float(target)
        self._t0, self._duration = float(t), float(duration_s)

    @property
    def moving(self) -> bool:
        return self.value != self.target

    def at(self, t: float) -> float:
        """The value at time `t` (kept: time never runs back within a ramp)."""
        s = min(1.0, max(0.0, (t - self._t0) / self._duration)) if self._duration > 0.0 else 1.0
        self.value = self.target if s >= 1.0 else self._start + s * (self.target - self._start)
        return self.value
