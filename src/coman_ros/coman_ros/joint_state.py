"""JointState <-> numpy in the project's joint order, with validation and no per-message allocation.

Incoming messages name their joints in any order; `JointStateReader` maps them into a preallocated array
and rejects (with a reason) NaN/inf, mismatched lengths and unknown joints, leaving its buffers untouched.
"""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import JointState


class JointStateReader:
    """Reads position/velocity/effort of `joint_names` (a subset of the model's) from JointState messages."""

    def __init__(self, joint_names, *, require_all: bool = True, fields=("position", "velocity")):
        self.joint_names = tuple(joint_names)
        self._slot = {n: i for i, n in enumerate(self.joint_names)}
        self.require_all = require_all
        self.fields = tuple(fields)
        n = len(self.joint_names)
        self.values = {f: np.zeros(n) for f in self.fields}
        self._scratch = {f: np.zeros(n) for f in self.fields}
        self.received = np.zeros(n, dtype=bool)
        self._cached_names: list | None = None
        self._cached_map: np.ndarray | None = None  # message index -> our slot (-1: not ours)
        self._in_order: list | None = None  # the name list that is exactly `joint_names`, in order (the fast path)

    def _map(self, names) -> tuple[np.ndarray | None, str | None]:
        if names == self._cached_names:
            return self._cached_map, None
        slots = np.full(len(names), -1, dtype=np.intp)
        seen = set()
        for k, name in enumerate(names):
            if name in seen:
                return None, f"joint {name!r} appears twice"
            seen.add(name)
            slots[k] = self._slot.get(name, -1)
        self._cached_names, self._cached_map = list(names), slots
        return slots, None

    def read(self, msg: JointState, known_names=None) -> str | None:
        """Update `values` from `msg`; returns None on success or a reason (buffers unchanged) on rejection.

        `known_names` (a set) lets joints outside our subset pass if they belong to the robot; any other
        name is an error.
        """
        names = msg.name
        if names is self._in_order:  # the same list object as last time (coman_ros.cdr keeps it): no mapping
            return self._read_in_order(msg)
        slots, err = self._map(names)
        if err:
            return err
        n_msg = len(names)
        ours = slots >= 0
        if known_names is not None:
            for k in np.flatnonzero(~ours):
                if names[k] not in known_names:
                    return f"unknown joint {names[k]!r}"
        elif not ours.all():
            return f"unknown joint {names[int(np.flatnonzero(~ours)[0])]!r}"
        if self.require_all and int(ours.sum()) != len(self.joint_names):
            missing = [n for n in self.joint_names if n not in set(names)]
            return f"missing joints: {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}"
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
            if not np.isfinite(data).all():
                return f"{f} contains NaN or inf"
        for f in self.fields:
            np.copyto(self.values[f], getattr(msg, f))
        return None


def make_joint_state(joint_names) -> JointState:
    """A JointState whose name list is filled once; callers overwrite position/velocity/effort per message."""
    msg = JointState()
    msg.name = list(joint_names)
    return msg
