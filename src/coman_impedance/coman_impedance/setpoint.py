"""The setpoint a limb holds: bumpless start, the IK's desired joints while they come, the last good one after.

- Before any desired joints arrive the limb holds the first measured posture (no jump at start-up).
- Each solution (names and positions of all the robot's joints, velocities optional) replaces this limb's
  q_desired and qdot_desired; a malformed one (NaN/inf, wrong sizes, unknown or repeated names, this limb's
  joints missing, a position of this limb outside its joint limits or a velocity above its velocity limit, a
  stamp more than STAMP_TOLERANCE_S away from the robot's time) is rejected with a reason and the last good
  setpoint stays. So the setpoint is always inside the joint limits: the measured posture held at start is clipped to
  them too (a simulated or real joint can sit a little beyond its limit).
- The first solution after the limb (re)started holding its measured posture is blended in over `blend_s` of
  robot time (q_desired moves linearly from the held posture to the IK's, qdot_desired scaled alike): a limb
  restarted while the IK runs held where its arm sagged on the watchdog's damping, and the IK's q_d is where the
  arm was before, so taking it at once is a torque step of Kq times the sag (0.8-4.4 N m measured on an arm).
- When solutions stop for longer than `timeout_s` of the robot's time, qdot_desired drops to zero and
  q_desired stays where it is, indefinitely: nothing integrates, so nothing drifts.
- Its clock (the robot times given to `update_time` and `offer`) never goes back: an earlier time (a stray or
  replayed message) is read as the latest one, so it neither restarts the timeout nor moves a blend. Only
  `restart()` (a new robot session) lets the clock start again from an earlier time.
"""
from __future__ import annotations

import numpy as np

from coman_description.joint_index import JointIndex

# Slack on the limits: the IK clips q_d to them exactly, another IK may round.
POSITION_TOLERANCE = 1e-6  # rad
VELOCITY_TOLERANCE = 1e-6  # rad/s
# The limb's one stamp tolerance: a message stamped further than this from the robot's time (the stamp of the
# latest joint state) is stale or from another clock, and is rejected: an IK solution here, an IMU or F/T sample
# in controller.py (the bridge stamps a step's sensor samples like its /joint_states). Not tighter: in realtime
# mode on a loaded machine the IK's solutions and a limb's joint states are up to ~0.15 s apart, and a limb
# handles its joint states up to ~0.15 s late while the newest sensor sample is current (measured).
STAMP_TOLERANCE_S = 0.5


class SetpointHold:
    WAITING, MEASURED, FOLLOWING, HOLDING = "waiting", "measured", "following", "holding"

    def __init__(self, joint_names, robot_joint_names, timeout_s: float, lower=None, upper=None,
                 velocity_limit=None, blend_s: float = 0.0, out=None):
        """`lower`, `upper`, `velocity_limit`: this limb's joint limits (default: none); `out`: the arrays
        (q_desired, qdot_desired) to hold the setpoint in (views of a group's, controller.LimbGroup; default: its
        own). They are only ever written in place."""
        self.joint_names = tuple(joint_names)
        try:  # a solution names any of the robot's joints; this limb's must all be there
            self._index = JointIndex(self.joint_names, known_names=robot_joint_names)
        except ValueError as err:
            raise ValueError(f"{err} (the robot's)") from None
        self.timeout_s = float(timeout_s)
        n = len(self.joint_names)
        self._lower = np.full(n, -np.inf) if lower is None else np.array(lower, dtype=float)
        self._upper = np.full(n, np.inf) if upper is None else np.array(upper, dtype=float)
        self._velocity_limit = np.full(n, np.inf) if velocity_limit is None else np.array(velocity_limit, dtype=float)
        self.q_desired, self.qdot_desired = (np.zeros(n), np.zeros(n)) if out is None else out
        if self.q_desired.shape != (n,) or self.qdot_desired.shape != (n,):
            raise ValueError(f"the setpoint's arrays must have {n} values")
        self.blend_s = float(blend_s)
        self._blend_from = np.zeros(n)
        self._blend_start: float | None = None  # robot time the blend began; None: not blending
        self._target_q = np.zeros(n)
        self._target_qdot = np.zeros(n)
        self.state = self.WAITING
        self._solution_time = 0.0
        self._now = -np.inf  # the latest robot time seen (update_time, offer)
        self._cached_names: list | None = None
        self._cached_slots: np.ndarray | None = None  # this limb's joint k is at message index _cached_slots[k]

    def start_from_measured(self, q_measured) -> None:
        """Hold `q_measured` (this limb's joints) if no setpoint exists yet."""
        if self.state == self.WAITING:
            np.clip(q_measured, self._lower, self._upper, out=self.q_desired)
            self.state = self.MEASURED

    def restart(self) -> None:
        """A new robot session (the robot restarted): forget the setpoint, hold the next measured posture."""
        self.qdot_desired[:] = 0.0
        self._solution_time = 0.0
        self._now = -np.inf
        self._blend_start = None
        self.state = self.WAITING

    def _clock(self, now: float) -> float:
        """The setpoint's clock after seeing robot time `now`: the latest time seen (never earlier)."""
        if now > self._now:
            self._now = float(now)
        return self._now

    def update_time(self, now: float) -> None:
        """Advance to the robot's time `now` (s): a solution older than the timeout stops moving the setpoint.
        An earlier `now` than one seen before changes nothing (the clock never goes back without restart())."""
        now = self._clock(now)
        if self._blend_start is not None:
            self._blend(now)
        if self.state == self.FOLLOWING and now - self._solution_time > self.timeout_s:
            self.qdot_desired[:] = 0.0
            self._target_qdot[:] = 0.0
            self.state = self.HOLDING

    def offer(self, names, position, velocity, now: float, stamp: float | None = None) -> str | None:
        """Take a solution stamped `stamp` (s, None: not checked) received at robot time `now` (an earlier time
        than one seen before reads as that one); returns None, or why it was rejected (setpoint kept)."""
        now = max(float(now), self._now) if np.isfinite(now) else self._now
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
        q_limb = q[slots]
        outside = (q_limb < self._lower - POSITION_TOLERANCE) | (q_limb > self._upper + POSITION_TOLERANCE)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            return (f"position {q_limb[k]:.6g} of {self.joint_names[k]} is outside its limits "
                    f"[{self._lower[k]:.6g}, {self._upper[k]:.6g}]")
        qdot_limb = qdot[slots] if len(qdot) else np.zeros(len(slots))
        too_fast = np.abs(qdot_limb) > self._velocity_limit + VELOCITY_TOLERANCE
        if too_fast.any():
            k = int(np.flatnonzero(too_fast)[0])
            return f"velocity {qdot_limb[k]:.6g} of {self.joint_names[k]} exceeds its limit {self._velocity_limit[k]:.6g}"
        if stamp is not None and abs(stamp - now) > STAMP_TOLERANCE_S:
            return f"stamped {stamp:.3f} s, more than {STAMP_TOLERANCE_S:g} s from the robot's time {now:.3f} s"
        now = self._clock(now)
        if self.state == self.MEASURED and self.blend_s > 0.0:
            np.copyto(self._blend_from, self.q_desired)
            self._blend_start = now
        self._solution_time = now
        self.state = self.FOLLOWING
        if self._blend_start is None:
            self.q_desired[:] = q_limb
            self.qdot_desired[:] = qdot_limb
        else:
            self._target_q[:] = q_limb
            self._target_qdot[:] = qdot_limb
            self._blend(now)
        return None

    def _blend(self, now: float) -> None:
        """q_desired on the line from the held posture to the latest solution, `(now - start) / blend_s` of the
        way (robot time); the blend ends there."""
        s = min(max((now - self._blend_start) / self.blend_s, 0.0), 1.0)
        np.subtract(self._target_q, self._blend_from, out=self.q_desired)
        self.q_desired *= s
        self.q_desired += self._blend_from
        np.multiply(self._target_qdot, s, out=self.qdot_desired)
        if s >= 1.0:
            self._blend_start = None

    def _slots(self, names) -> np.ndarray | str:
        """Message indices of this limb's joints (cached while the name list stays the same), or a reason."""
        if names == self._cached_names:
            return self._cached_slots
        slots = self._index.slots(names)  # message index -> this limb's slot
        if isinstance(slots, str):
            return slots
        missing = self._index.missing(names)
        if missing:
            return missing
        ours = np.flatnonzero(slots >= 0)
        message_index = np.empty(len(self.joint_names), dtype=np.intp)
        message_index[slots[ours]] = ours
        self._cached_names, self._cached_slots = list(names), message_index
        return message_index
