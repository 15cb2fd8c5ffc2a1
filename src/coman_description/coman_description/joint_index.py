"""Where given joints are in a message's list of joint names: the one name-to-slot mapping of the project.

A JointState (or an IK solution) names its joints in any order; readers of it (coman_ros.joint_state, the limbs'
setpoint) need, for each name of the message, the slot of that joint in their own order, and a reason to reject
the message when a name repeats or is not one they know. The mapping is cached per name list: senders keep theirs.
"""
from __future__ import annotations

import numpy as np


class JointIndex:
    """Slots of `joint_names` in messages; `known_names` (default: `joint_names`) are the names a message may
    carry (a known name that is not ours gets the slot -1)."""

    def __init__(self, joint_names, known_names=None):
        self.joint_names = tuple(joint_names)
        self._slot = {name: k for k, name in enumerate(self.joint_names)}
        if len(self._slot) != len(self.joint_names):
            raise ValueError(f"joint names repeat: {self.joint_names}")
        self._known = frozenset(self.joint_names if known_names is None else known_names)
        unknown = set(self.joint_names) - self._known
        if unknown:
            raise ValueError(f"joints {sorted(unknown)} are not among the known names")
        self._cached_names: list | None = None
        self._cached_slots: np.ndarray | None = None
        self._cached_count = 0

    def slots(self, names) -> np.ndarray | str:
        """For each of `names` (a message's), the slot of that joint in `joint_names` (-1: a known joint that is not
        ours); or the reason the list is refused (a name twice, a name not known). Reused while `names` stays
        the same list: do not modify the array."""
        if names == self._cached_names:
            return self._cached_slots
        slots = np.full(len(names), -1, dtype=np.intp)
        seen = set()
        for k, name in enumerate(names):
            if name in seen:
                return f"joint {name!r} appears twice"
            if name not in self._known:
                return f"unknown joint {name!r}"
            seen.add(name)
            slots[k] = self._slot.get(name, -1)
        self._cached_names, self._cached_slots = list(names), slots
        self._cached_count = int((slots >= 0).sum())
        return slots

    def missing(self, names) -> str | None:
        """After `slots(names)` succeeded: why not all of our joints are in `names` (None if they are)."""
        if self._cached_count == len(self.joint_names):
            return None
        present = set(names)
        missing = [n for n in self.joint_names if n not in present]
        return f"missing joints: {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}"
