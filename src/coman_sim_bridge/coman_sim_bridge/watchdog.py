"""The bridge's per-limb watchdog (no ROS): which limbs are live, and the torque a dead limb's joints get.

A command is valid for `timeout_s` of simulation time after the state it answers: a limb whose latest command
has reached that age is not live (with the 20 ms default and a limb whose last answer was to t_a, its joints
get damping from the step that starts at t_a + 20 ms, 19 ms after the first state it left unanswered). A dead
limb's joints
get damping only, tau = -D qdot, like a motor board that lost its controller and shorts its windings. (The
URDF's joint damping is part of the physics and acts on every joint all the time; D comes on top of it.)

D (`damping_gains`) is chosen per joint from its URDF limits: D = effort_limit / velocity_limit, the damping
whose torque reaches the effort limit exactly at the velocity limit (12.5 N m s/rad for the 50 N m joints,
1.25 for the 5 N m forearm and wrist joints). It brakes a falling limb hard without exceeding what the motor
can give, and stays inside the bound under which a damping torque computed from the previous step's velocity
decays without oscillating (D dt / I < 1; with the armature alone as I it is 0.63 and 0.25 here).
"""
from __future__ import annotations

import numpy as np

# Largest D dt / I accepted: below 1, explicit damping decays without sign flips.
_MAX_EXPLICIT_DAMPING_RATIO = 1.0
# Times are whole nanoseconds turned into float seconds: an age of exactly the timeout must count as expired
# whatever the rounding of the subtraction.
_TIME_TOLERANCE_S = 1e-9


def damping_gains(description, dt: float) -> np.ndarray:
    """D per joint (project's order); raises if a joint's D would make the explicit damping oscillate."""
    gains = np.asarray(description.effort_limit, dtype=float) / np.asarray(description.velocity_limit, dtype=float)
    ratio = gains * dt / np.asarray(description.armature, dtype=float)
    if not (ratio < _MAX_EXPLICIT_DAMPING_RATIO).all():
        worst = int(np.argmax(ratio))
        raise ValueError(f"watchdog damping of {description.joint_names[worst]} ({gains[worst]:.3g} N m s/rad) is "
                         f"too stiff for dt={dt} and armature {description.armature[worst]:.3g}")
    return gains


class LimbWatchdog:
    """Per limb: the sim time of its latest command, whether it is live, and the torque policy."""

    def __init__(self, limbs: dict[str, np.ndarray], damping: np.ndarray, timeout_s: float):
        """`limbs`: limb -> indices of its joints in the project's order; `damping`: D per joint."""
        self.limbs = tuple(limbs)
        self.timeout_s = float(timeout_s)
        self._joints = {limb: np.asarray(idx, dtype=np.intp) for limb, idx in limbs.items()}
        self._damping = np.asarray(damping, dtype=float)
        self.last_command_time = dict.fromkeys(self.limbs, -np.inf)
        self.live = dict.fromkeys(self.limbs, False)
        self._joint_live = np.zeros(self._damping.size, dtype=bool)
        self._damping_torque = np.zeros(self._damping.size)

    def command(self, limb: str, sim_time: float) -> None:
        """Record a valid command of `limb` answering the state at `sim_time`."""
        if sim_time > self.last_command_time[limb]:
            self.last_command_time[limb] = sim_time

    def silent(self) -> list[str]:
        """Limbs that never sent a valid command."""
        return [limb for limb in self.limbs if self.last_command_time[limb] == -np.inf]

    def update(self, sim_time: float) -> list[tuple[str, bool]]:
        """Re-evaluate liveness at `sim_time`; returns the (limb, now_live) pairs that changed."""
        changed = []
        for limb in self.limbs:
            live = sim_time - self.last_command_time[limb] < self.timeout_s - _TIME_TOLERANCE_S
            if live != self.live[limb]:
                self.live[limb] = live
                self._joint_live[self._joints[limb]] = live
                changed.append((limb, live))
        return changed

    def torques(self, commanded: np.ndarray, qdot: np.ndarray, out: np.ndarray) -> np.ndarray:
        """`out` = the commanded torque on live limbs' joints, -D qdot on the others (no allocation)."""
        np.multiply(self._damping, qdot, out=self._damping_torque)
        np.negative(self._damping_torque, out=out)
        np.copyto(out, commanded, where=self._joint_live)
        return out
