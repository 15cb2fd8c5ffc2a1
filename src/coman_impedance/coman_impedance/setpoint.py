"""The setpoint a limb holds: bumpless start, the IK's desired joints while they come, the last good one after.

- Before any desired joints arrive the limb holds the first measured posture (no jump at start-up).
- Each solution (names and positions of all the robot's joints, velocities optional) replaces this limb's
  q_desired and qdot_desired; a malformed one (NaN/inf, wrong sizes, unknown or repeated names, this limb's
  joints missing) is rejected with a reason and the last good setpoint stays.
- When solutions stop for longer than `timeout_s` of the robot's time, qdot_desired drops to zero and
  q_desired stays where it is, indefinitely: nothing integrates, so nothing drifts.
"""
from __future__ import annotations

import numpy as np


class SetpointHold:
    WAITING, MEASURED, FOLLOWING, HOLDING = "waiting", "measured", "following", "holding"

    def __init__(self, joint_names, robot_joint_names, timeout_s: float):
        self.joint_names = tuple(joint_names)
        self._robot_joints = frozenset(robot_joint_names)
        unknown = set(self.joint_names) - self._robot_joints
        if unknown:
            raise ValueError(f"joints {sorted(unknown)} are not the robot's")
        self.timeout_s = float(timeout_s)
        n = len(self.joint_names)
        self.q_desired = np.zeros(n)
        self.qdot_desired = np.zeros(n)
        self.state = self.WAITING
        self._solution_time = 0.0
        self._cached_names: list | None = None
        self._cached_slots: np.ndarray | None = None  # this limb's joint k is at message index _cached_slots[k]

    def start_from_measured(self, q_measured) -> None:
        """Hold `q_measured` (this limb's joints) if no setpoint exists yet."""
        if self.state == self.WAITING:
            self.q_desired[:] = q_measured
            self.state = self.MEASURED

    def restart(self) -> None:
        """A new robot session (the robot restarted): forget the setpoint, hold the next measured posture."""
        self.qdot_desired[:] = 0.0
        self._solution_time = 0.0
        self.state = self.WAITING

    def update_time(self, now: float) -> None:
        """Advance to the robot's time `now` (s): a solution older than the timeout stops moving the setpoint."""
        if now < self._solution_time:  # the clock restarted (a new simulation): count from here
            self._solution_time = now
        if self.state == self.FOLLOWING and now - self._solution_time > self.timeout_s:
            self.qdot_desired[:] = 0.0
            self.state = self.HOLDING

    def offer(self, names, position, velocity, now: float) -> str | None:
        """Take a solution received at robot time `now`; returns None, or why it was rejected (setpoint kept)."""
        n_names = len(names)
        if len(position) != n_names:
            return f"position has {len(position)} values for {n_names} names"
        if len(velocity) not in (0, n_names):
            return f"velocity has {len(velocity)} values for {n_names} names"
        slots = self._slots(names)
        if isinstance(slots, str):
            return slots
        q = np.asarray(position, dtype=float)
        if not np.isfinite(q).all():
            return "position contains NaN or inf"
        qdot = np.asarray(velocity, dtype=float)
        if not np.isfinite(qdot).all():
            return "velocity contains NaN or inf"
        self.q_desired[:] = q[slots]
        if len(qdot):
            self.qdot_desired[:] = qdot[slots]
        else:
            self.qdot_desired[:] = 0.0
        self._solution_time = now
        self.state = self.FOLLOWING
        return None

    def _slots(self, names) -> np.ndarray | str:
        """Message indices of this limb's joints (cached while the name list stays the same), or a reason."""
        if names == self._cached_names:
            return self._cached_slots
        index = {}
        for k, name in enumerate(names):
            if name not in self._robot_joints:
                return f"unknown joint {name!r}"
            if name in index:
                return f"joint {name!r} appears twice"
            index[name] = k
        missing = [n for n in self.joint_names if n not in index]
        if missing:
            return f"missing joints: {', '.join(missing)}"
        self._cached_names = list(names)
        self._cached_slots = np.array([index[n] for n in self.joint_names], dtype=np.intp)
        return self._cached_slots
