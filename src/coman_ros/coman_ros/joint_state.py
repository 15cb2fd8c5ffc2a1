"""JointState <-> numpy in the project's joint order, with validation and no per-message allocation.

Incoming messages name their joints in any order; `JointStateReader` maps them into a preallocated array
and rejects (with a reason) NaN/inf, mismatched lengths and unknown joints, leaving its buffers untouched.
"""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState

from coman_description.joint_index import JointIndex
from coman_ros.finite import all_finite


class JointStateReader:
    """Reads position/velocity/effort of `joint_names` (a subset of the model's) from JointState messages."""

    def __init__(self, joint_names, *, require_all: bool = True, fields=("position", "velocity")):
        self.joint_names = tuple(joint_names)
        self._index = JointIndex(self.joint_names)  # a name that is not one of ours is refused
        self.require_all = require_all
        self.fields = tuple(fields)
        n = len(self.joint_names)
        self.values = {f: np.zeros(n) for f in self.fields}
        self._scratch = {f: np.zeros(n) for f in self.fields}
        self.received = np.zeros(n, dtype=bool)
        self._in_order: list | None = None  # the name list that is exactly `joint_names`, in order (the fast path)

    def read(self, msg: JointState) -> str | None:
        """Update `values` from `msg`; returns None on success or a reason (buffers unchanged) on rejection: a
        joint that is not one of ours, or twice; with `require_all`, one of ours missing; a field whose length
        is not the names'; NaN or inf."""
        names = msg.name
        if names is self._in_order:  # the same list object as last time (coman_ros.cdr keeps it): no mapping
            return self._read_in_order(msg)
        slots = self._index.slots(names)
        if isinstance(slots, str):
            return slots
        n_msg = len(names)
        ours = slots >= 0  # (all of them: the index refuses names that are not ours)
        if self.require_all:
            missing = self._index.missing(names)
            if missing:
                return missing
        for f in self.fields:
            data = getattr(msg, f)
            if len(data) != n_msg:
                return f"{f} has {len(data)} values for {n_msg} names"
            arr = np.asarray(data, dtype=float)
            if not np.isfinite(arr).all():
                return f"{f} contains NaN or inf"
            self._scratch[f][slots[ours]] = arr[ours]
        for f in self.fields:
            self.values[f][slots[ours]] = self._scratch[f][slots[ours]]
        self.received[slots[ours]] = True
        if n_msg == len(self.joint_names) and (slots == np.arange(n_msg)).all():
            self._in_order = names
        return None

    def _read_in_order(self, msg) -> str | None:
        """`read` for a message naming exactly our joints in our order (checked once for this name list)."""
        n = len(self.joint_names)
        for f in self.fields:
            data = getattr(msg, f)
            if len(data) != n:
                return f"{f} has {len(data)} values for {n} names"
            if not all_finite(data):
                return f"{f} contains NaN or inf"
        for f in self.fields:
            np.copyto(self.values[f], getattr(msg, f))
        return None


def make_joint_state(joint_names) -> JointState:
    """A JointState whose name list is filled once; callers overwrite position/velocity/effort per message."""
    msg = JointState()
    msg.name = list(joint_names)
    return msg
