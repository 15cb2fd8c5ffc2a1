"""One limb's impedance controller on the measured state: setpoint hold + contact-consistent gravity + law.

ROS-free: the node feeds it decoded messages, the closed-loop test feeds it simulated sensors.
"""
from __future__ import annotations

import math
import time
from collections.abc import Mapping

import numpy as np

from coman_description.robot import load_description
from coman_impedance.gains import GainRamp
from coman_impedance.gravity import FEET, ContactConsistentGravity
from coman_impedance.law import ImpedanceLaw
from coman_impedance.setpoint import STAMP_TOLERANCE_S, SetpointHold
from coman_impedance.stance import StanceDetector

LEGS = ("right_leg", "left_leg")
NO_CONTACT = (False,) * len(FEET)
# The limb's clock (the stamps of the joint states it steps on) never goes back and never runs faster than the
# robot's clock can, as wbc_node's: a stamp older than the clock, or further ahead of it than
# STAMP_TOLERANCE_S (setpoint.py) + MAX_CLOCK_RATE x the wall time since it last took a stamp, is not the robot's time
# (a stray, replayed or forged message) and moves no clock. Only restart() (the node's declared robot restart)
# lets the clock start again from an earlier stamp.
MAX_CLOCK_RATE = 5.0


class LimbGroup:
    """The robot-wide arrays of the limbs stepped together on one measured state, and what they share.

    Each limb's gains, setpoint, gravity torques and law torque are views of this group's 29-joint arrays (a
    limb's joints are one contiguous run of the project's order), so one call computes the gravity torques (one
    model, with the legs' stance) and one computes the law for all of them: a process hosting five limbs pays
    the numpy calls once, not five times. A limb alone is a group of one (LimbImpedance.step).

    Only the legs' gravity torques depend on the contacts (the contact Jacobians have no arm or waist columns),
    so a group without legs skips the contact distribution, and the arms of a group with legs get bit for bit the
    torques they would get alone.
    """

    def __init__(self, gravity=None):
        desc = load_description()
        self._desc = desc
        n = desc.n_joints
        self.gravity = ContactConsistentGravity() if gravity is None else gravity
        self.law = ImpedanceLaw(np.zeros(n), np.zeros(n), desc.effort_limit)
        self.q_desired = np.zeros(n)
        self.qdot_desired = np.zeros(n)
        self.tau_gravity = np.zeros(n)
        self._members: set[str] = set()

    def joints_of(self, limb: str) -> slice:
        """The slice of the group's arrays that is `limb`'s (each limb at most once in a group)."""
        if limb in self._members:
            raise ValueError(f"{limb} is in this group already")
        index = self._desc.limb_index(limb)
        if not np.array_equal(index, np.arange(index[0], index[0] + len(index))):
            raise ValueError(f"the joints of {limb} are not contiguous in the robot's joint order")
        self._members.add(limb)
        return slice(int(index[0]), int(index[0]) + len(index))

    def compute(self, q_robot: np.ndarray, qdot_robot: np.ndarray, limbs) -> None:
        """Gravity torques and law torques of `limbs` (LimbImpedance of this group, each `begin`-ed on this
        state) for the measured joints (29, project order); each limb's `finish` then gives its command."""
        stance, compensated = NO_CONTACT, False
        for limb in limbs:  # (no list per tick: the first leg's stance; the legs read the same F/T samples)
            compensated = compensated or limb.gravity_compensation
            if limb.uses_contacts and stance is NO_CONTACT:
                stance = limb.stance.stance_feet
        if compensated:
            np.copyto(self.tau_gravity, self.gravity.compute(q_robot, stance))
        for limb in limbs:
            if not limb.gravity_compensation:
                limb.tau_gravity[:] = 0.0
        self.law.compute(q_robot, qdot_robot, self.q_desired, self.qdot_desired, self.tau_gravity)


class LimbImpedance:
    """tau = Kq (q_d - q) + Kd (qdot_d - qdot) + tau_gravity for the joints of `limb`, saturated.

    Its arrays are views of a LimbGroup's (`group`: the process's, shared with the other limbs it hosts; default:
    a group of its own, with `gravity`).
    """

    def __init__(self, limb: str, stiffness: Mapping[str, float], damping: Mapping[str, float], *,
                 gravity_compensation: bool = True, contact_force_threshold: float = 40.0,
                 contact_force_hysteresis: float = 20.0, setpoint_timeout_s: float = 0.1, startup_ramp_s: float = 0.2,
                 gain_ramp_s: float = 0.5, solution_blend_s: float = 0.5, gravity=None, group: LimbGroup | None = None,
                 wall_clock=time.monotonic):
        """`wall_clock`: seconds of wall time (time.monotonic; a test's fake clock), for the clock's rate bound."""
        desc = load_description()
        self.limb = limb
        self.joint_names = desc.limbs[limb]
        self._index = desc.limb_index(limb)
        self.uses_contacts = limb in LEGS
        if group is not None and gravity is not None:
            raise ValueError("a limb of a group uses the group's gravity")
        self.group = LimbGroup(gravity) if group is None else group
        self.gravity = self.group.gravity
        self._joints = joints = self.group.joints_of(limb)
        self.stance = StanceDetector(contact_force_threshold, contact_force_hysteresis)
        self.setpoint = SetpointHold(self.joint_names, desc.joint_names, setpoint_timeout_s,
                                     lower=desc.lower[self._index], upper=desc.upper[self._index],
                                     velocity_limit=desc.velocity_limit[self._index], blend_s=solution_blend_s,
                                     out=(self.group.q_desired[joints], self.group.qdot_desired[joints]))
        self.law = self.group.law.part(joints)
        self.law.stiffness[:] = [stiffness[j] for j in self.joint_names]
        self.law.damping[:] = [damping[j] for j in self.joint_names]
        self.gain_ramp = GainRamp(self.law.stiffness, self.law.damping, gain_ramp_s)
        self.gravity_compensation = bool(gravity_compensation)
        n = len(self.joint_names)
        self.tau_gravity = self.group.tau_gravity[joints]
        self.now = 0.0  # the limb's clock: the robot time of the latest joint state it took (s)
        self._wall_clock = wall_clock
        self._clock_wall: float | None = None  # wall time the clock last took a stamp; None: takes the next stamp as is
        self.clock_rejection: str | None = None  # why the last step's stamp moved no clock (None: it did)
        # Torque ramp-in at start (e.g. a restart while the bridge's watchdog damps this limb): blend from the
        # torque the joints were getting to the law's, so the motor torque is continuous, not a step of g(q).
        # Not at robot time 0: the simulation is held in its start posture until every limb answers, so there
        # is no motion to be continuous with and the robot must get its full gravity torque from the first step.
        self.startup_ramp_s = float(startup_ramp_s)
        self._start_time: float | None = None
        self._tau_at_start = np.zeros(n)
        self._tau = np.zeros(n)
        self._effort_limit = self.law.effort_limit
        self._lowest = -self._effort_limit

    def restart(self) -> None:
        """A new robot session: start again as at the node's start (hold the measured posture; the torque ramp
        re-armed, which a restart from robot time 0 skips, as a first start does; the clock takes the next stamp,
        earlier or not)."""
        self.setpoint.restart()
        self._start_time = None
        self._clock_wall = None

    def _advance_clock(self, stamp: float) -> None:
        """Move the limb's clock to `stamp` if it can be the robot's time (see MAX_CLOCK_RATE), else keep it and
        say why in `clock_rejection`."""
        wall = self._wall_clock()
        if not math.isfinite(stamp):
            self.clock_rejection = f"stamped {stamp}: not a time"
            return
        if self._clock_wall is None:
            self.now, self._clock_wall, self.clock_rejection = stamp, wall, None
            return
        if stamp < self.now:
            self.clock_rejection = f"stamped {stamp:.3f} s, before the robot's time {self.now:.3f} s"
            return
        bound = STAMP_TOLERANCE_S + MAX_CLOCK_RATE * (wall - self._clock_wall)
        if stamp - self.now > bound:
            self.clock_rejection = (f"stamped {stamp:.3f} s, {stamp - self.now:.3f} s after the robot's time "
                                    f"{self.now:.3f} s (at most {bound:.3f} s): not the robot's clock")
            return
        self.now, self._clock_wall, self.clock_rejection = stamp, wall, None

    def set_gains(self, stiffness=None, damping=None) -> None:
        """New gains for the limb's joints (arrays in `joint_names` order, None = keep), reached over
        `gain_ramp.duration_s` of robot time from the next step on: the torque never jumps (gains.GainRamp)."""
        self.gain_ramp.set_targets(stiffness, damping)

    def _check_sensor_stamp(self, stamp: float | None) -> str | None:
        if stamp is not None and abs(stamp - self.now) > STAMP_TOLERANCE_S:
            return f"stamped {stamp:.3f} s, more than {STAMP_TOLERANCE_S:g} s from the robot's time {self.now:.3f} s"
        return None

    def set_base_orientation(self, imu_orientation, stamp: float | None = None) -> str | None:
        """An IMU sample stamped `stamp` (s; None: not checked); a reason if it is rejected (state unchanged)."""
        return self._check_sensor_stamp(stamp) or self.gravity.set_base_orientation(imu_orientation)

    def set_foot_force(self, foot: int, normal_force: float, stamp: float | None = None) -> str | None:
        return self._check_sensor_stamp(stamp) or self.stance.update(foot, normal_force)

    def offer_solution(self, names, position, velocity, stamp: float | None = None) -> str | None:
        return self.setpoint.offer(names, position, velocity, self.now, stamp)

    def step(self, q_robot: np.ndarray, qdot_robot: np.ndarray, now: float,
             tau_applied_robot: np.ndarray | None = None) -> np.ndarray:
        """The limb's torque for the robot's measured joints (29, project order) at robot time `now`, computed
        alone (the group's other limbs not stepped): `begin`, the group's `compute` for this limb, `finish`."""
        self.begin(q_robot, now, tau_applied_robot)
        self.group.compute(q_robot, qdot_robot, (self,))
        return self.finish()

    def begin(self, q_robot: np.ndarray, now: float, tau_applied_robot: np.ndarray | None = None) -> None:
        """This limb's part of a step before the law: its clock, setpoint and gains at robot time `now`.

        `tau_applied_robot` (29): the torque the joints are getting now (/joint_states effort); the first call
        records it (clipped to the effort limits; NaN read as 0) and the output ramps from it to the law over
        `startup_ramp_s`. The output is always within the effort limits.

        A `now` that cannot be the robot's time (older than the limb's clock, or too far ahead: `_advance_clock`)
        moves no clock (setpoint timeout, blends, ramps): the torque is the law's for the state given, at the
        limb's own time `self.now`, and `clock_rejection` says why.
        """
        self._advance_clock(float(now))
        now = self.now
        if self._start_time is None:
            self._start_time = now if (now > 0.0 and tau_applied_robot is not None) else -np.inf
            if tau_applied_robot is not None:
                np.take(tau_applied_robot, self._index, out=self._tau_at_start)
                np.nan_to_num(self._tau_at_start, copy=False, nan=0.0)
                np.clip(self._tau_at_start, self._lowest, self._effort_limit, out=self._tau_at_start)
        if self.setpoint.state == SetpointHold.WAITING:
            self.setpoint.start_from_measured(q_robot[self._joints])
        self.setpoint.update_time(now)
        self.gain_ramp.update(now)

    def finish(self) -> np.ndarray:
        """The limb's torque once its group computed the law (`LimbGroup.compute`): the law's, or during the
        start-up ramp the blend from the torque the joints were getting (an array overwritten by the next step)."""
        tau = self.law.tau
        elapsed = self.now - self._start_time  # >= 0: the clock never goes back without restart()
        if elapsed < self.startup_ramp_s:
            s = elapsed / self.startup_ramp_s
            np.multiply(tau, s, out=self._tau)
            self._tau += (1.0 - s) * self._tau_at_start
            # the law's saturation: both ends are within the limits, the rounding of the blend need not be
            np.minimum(self._tau, self._effort_limit, out=self._tau)
            np.maximum(self._tau, self._lowest, out=self._tau)
            return self._tau
        return tau
