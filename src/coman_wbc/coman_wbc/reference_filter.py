"""Online trajectory generation for task references (ruckig), so that no reference can make the robot jump.

A new target pose (or a velocity command) is not handed to the IK as is: the reference the task tracks moves
towards it within velocity, acceleration and jerk limits, from its current position and velocity, like
CartesI/O's Reflexxes-based interpolation. Orientation is handled as a rotation vector relative to an anchor
orientation (the filtered orientation when the target was set), which is exact at the anchor and keeps the
geodesic to the target.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig, RuckigError


class _Axes:
    """ruckig for n axes with the same limits per group; position or velocity control."""

    def __init__(self, n: int, dt: float, vmax, amax, jmax):
        """`vmax`, `amax`, `jmax`: limits of the norm over the n axes (one value each, repeated per axis)."""
        self.otg = Ruckig(n, dt)
        self.inp = InputParameter(n)
        self.out = OutputParameter(n)
        # the limits are on the norm of the motion (m/s, not m/s per axis): each target splits them over the
        # axes in proportion to the change asked of each, so a move is a straight line at most that fast
        self._vmax, self._amax, self._jmax = float(vmax[0]), float(amax[0]), float(jmax[0])
        self._split(np.ones(n))
        self.n = n
        self.done = True

    def set_dt(self, dt: float) -> None:
        self.otg.delta_time = dt

    def reset(self, position) -> None:
        self.inp.current_position = list(position)
        self.inp.current_velocity = [0.0] * self.n
        self.inp.current_acceleration = [0.0] * self.n
        self.inp.target_position = list(position)
        self.inp.target_velocity = [0.0] * self.n
        self.inp.control_interface = ControlInterface.Position
        self.done = True

    def carry(self, velocity) -> None:
        """Be moving at `velocity` now (e.g. the motion of the reference another IK was tracking, taken over),
        from the position it was reset to, slowing to rest within the limits unless a new target or velocity
        follows."""
        self.inp.current_velocity = list(np.asarray(velocity, dtype=float))
        self.inp.current_acceleration = [0.0] * self.n
        self.target_velocity(np.zeros(self.n))

    def rebase(self, position) -> None:
        """Same motion state, positions expressed in a new origin (after re-anchoring the orientation)."""
        self.inp.current_position = list(position)

    def _split(self, change) -> None:
        change = np.abs(np.asarray(change, dtype=float))
        norm = float(np.sqrt(change @ change))
        share = change / norm if norm > 1e-12 else np.full(self.n, 1.0 / np.sqrt(self.n))
        share = np.maximum(share, 1e-6)  # ruckig needs positive limits on every axis
        self.inp.max_velocity = list(self._vmax * share)
        self.inp.max_acceleration = list(self._amax * share)
        self.inp.max_jerk = list(self._jmax * share)

    def target_position(self, position) -> None:
        self._split(np.asarray(position, dtype=float) - np.asarray(self.inp.current_position))
        self.inp.control_interface = ControlInterface.Position
        self.inp.target_position = list(position)
        self.inp.target_velocity = [0.0] * self.n
        self.done = False

    def target_velocity(self, velocity) -> None:
        velocity = np.asarray(velocity, dtype=float)
        speed = float(np.sqrt(velocity @ velocity))
        if speed > self._vmax:  # a command above the limit is tracked at the limit, in its direction
            velocity = velocity * (self._vmax / speed)
        self._split(velocity - np.asarray(self.inp.current_velocity))
        self.inp.max_velocity = [self._vmax] * self.n
        self.inp.control_interface = ControlInterface.Velocity
        self.inp.target_velocity = list(velocity)
        self.done = False

    def step(self) -> tuple[list, list]:
        if self.done:
            return self.inp.current_position, self.inp.current_velocity
        try:
            result = self.otg.update(self.inp, self.out)
        except RuckigError:
            # ruckig 0.19.4 throws "error in step 1" for some exact move lengths with finite jerk (e.g. 0.02 m at
            # 0.2 m/s, 1 m/s^2, 10 m/s^3): plan this motion acceleration-limited instead of failing the cycle
            self.inp.max_jerk = [float("inf")] * self.n
            try:
                result = self.otg.update(self.inp, self.out)
            except RuckigError as exc:
                raise RuntimeError(f"trajectory generation failed: {exc}") from exc
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"trajectory generation failed: {result}")
        self.out.pass_to_input(self.inp)
        if result == Result.Finished and (self.inp.control_interface == ControlInterface.Position
                                          or not any(self.inp.target_velocity)):
            self.done = True
        return self.inp.current_position, self.inp.current_velocity


class PoseReferenceFilter:
    """Filtered SE3 reference: `set_target(pose)` or `set_velocity(twist)`, then `step()` once per IK tick."""

    def __init__(self, dt: float, max_linear_velocity: float, max_linear_acceleration: float,
                 max_angular_velocity: float, max_angular_acceleration: float, jerk_per_acceleration: float = 10.0):
        lin = [max_linear_velocity] * 3, [max_linear_acceleration] * 3
        ang = [max_angular_velocity] * 3, [max_angular_acceleration] * 3
        self._lin = _Axes(3, dt, lin[0], lin[1], [jerk_per_acceleration * a for a in lin[1]])
        self._ang = _Axes(3, dt, ang[0], ang[1], [jerk_per_acceleration * a for a in ang[1]])
        self._anchor = np.eye(3)
        self.pose = pin.SE3.Identity()
        self.twist = np.zeros(6)  # [v, w] in the world frame

    def set_dt(self, dt: float) -> None:
        """A new tick period; the motion in progress continues."""
        self._lin.set_dt(dt)
        self._ang.set_dt(dt)

    def reset(self, pose: pin.SE3) -> None:
        self._anchor = pose.rotation.copy()
        self._lin.reset(pose.translation)
        self._ang.reset(np.zeros(3))
        self.pose = pose.copy()
        self.twist[:] = 0.0

    def carry(self, twist_world) -> None:
        """Be moving at `twist_world` ([v, w], world frame) from the pose it was reset to, as a reference that
        was already moving (a takeover from another IK, whose last q_d realises its reference): it slows to rest
        within the limits, unless a set_target or set_velocity that follows starts from this motion."""
        twist_world = np.asarray(twist_world, dtype=float)
        self._lin.carry(twist_world[:3])
        self._ang.carry(self._anchor.T @ twist_world[3:])
        self.twist[:] = twist_world

    def _reanchor(self) -> None:
        """Make the current orientation the anchor (rotation vector 0), keeping the angular motion state."""
        self._anchor = self.pose.rotation.copy()
        self._ang.rebase(np.zeros(3))

    def set_target(self, pose: pin.SE3) -> None:
        self._reanchor()
        self._lin.target_position(pose.translation)
        self._ang.target_position(pin.log3(self._anchor.T @ pose.rotation))

    def set_velocity(self, linear_world, angular_world) -> None:
        """Track a velocity (world frame) within the acceleration limits; zero stops smoothly."""
        self._reanchor()
        self._lin.target_velocity(linear_world)
        self._ang.target_velocity(self._anchor.T @ np.asarray(angular_world, dtype=float))

    @property
    def moving(self) -> bool:
        return not (self._lin.done and self._ang.done)

    @property
    def reference(self) -> tuple:
        """(pose, twist): what the IK's task tracks, and its feed-forward."""
        return self.pose, self.twist

    def hold(self) -> None:
        """Stop where it is (at rest)."""
        self.reset(self.pose)

    def step(self) -> pin.SE3:
        p, v = self._lin.step()
        r, w = self._ang.step()
        self.pose.translation = np.asarray(p)
        self.pose.rotation = self._anchor @ pin.exp3(np.asarray(r))
        self.twist[:3] = v
        self.twist[3:] = self._anchor @ np.asarray(w)
        return self.pose


class PointReferenceFilter:
    """Filtered 3-D point reference (the CoM)."""

    def __init__(self, dt: float, max_velocity: float, max_acceleration: float, jerk_per_acceleration: float = 10.0):
        self._axes = _Axes(3, dt, [max_velocity] * 3, [max_acceleration] * 3,
                           [jerk_per_acceleration * max_acceleration] * 3)
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)

    def set_dt(self, dt: float) -> None:
        self._axes.set_dt(dt)

    def reset(self, position) -> None:
        self._axes.reset(position)
        self.position[:] = position
        self.velocity[:] = 0.0

    def set_target(self, position) -> None:
        self._axes.target_position(position)

    def set_velocity(self, velocity) -> None:
        self._axes.target_velocity(velocity)

    def carry(self, velocity) -> None:
        """Be moving at `velocity` from the position it was reset to (see PoseReferenceFilter.carry)."""
        self._axes.carry(velocity)
        self.velocity[:] = velocity

    @property
    def moving(self) -> bool:
        return not self._axes.done

    @property
    def reference(self) -> tuple:
        """(position, velocity): what the IK's task tracks, and its feed-forward."""
        return self.position, self.velocity

    def hold(self) -> None:
        """Stop where it is (at rest)."""
        self.reset(self.position)

    def step(self) -> np.ndarray:
        p, v = self._axes.step()
        self.position[:] = p
        self.velocity[:] = v
        return self.position


class TaskReferences:
    """The filtered references of an IK's tasks (name -> filter), and their hand-over to the IK each tick.

    The IK tracks each reference as it was at the last tick, its velocity then as the feedforward, over the span
    since (the tick's dt): with b = v_ref - (lambda/dt) e, q_d then lands on the reference at this tick's time,
    and each step of q_d is the reference's motion over that tick's dt, however irregular the ticks. Handing
    the IK the reference stepped to this tick's time instead, with the feedforward on top, lands q_d a span
    ahead (at t + dt): its step is then the motion over 2 dt - dt_before, which turns back when a long tick is
    followed by a short one (measured on a loaded host: a 10 ms tick then a 3 ms one reversed q_d, tripped the
    chatter damping and put 6e-4 rad jumps in a takeover). So `hand_to(ik)` before the IK's cycle, then
    `advance(dt)` after it.
    """

    def __init__(self):
        self.filters: dict = {}
        self._due: set[str] = set()  # tasks whose filter moved since the IK last took its reference
        self._failed: list[tuple[str, RuntimeError]] = []  # (advance's answer, reused every tick)

    def clear(self) -> None:
        self.filters.clear()
        self._due.clear()

    def moved(self, name: str) -> None:
        """`name`'s filter state was changed outside `advance` (e.g. `carry`): the IK takes it at the next tick."""
        self._due.add(name)

    def hand_to(self, ik) -> None:
        """Give the IK the references (and their velocities) that moved since the last tick; active tasks only."""
        for name in self._due:
            if ik.task(name).active:
                ik.set_reference(name, *self.filters[name].reference)
        self._due.clear()

    def advance(self, ik, dt: float) -> list[tuple[str, RuntimeError]]:
        """Step the moving filters of the active tasks by `dt` (to this tick's time, for the next tick). A filter
        that fails holds where it is; returns those failures (task, error) for the caller to report (a list
        reused by the next call)."""
        failed = self._failed
        failed.clear()
        for name, f in self.filters.items():
            if f.moving and ik.task(name).active:
                f.set_dt(dt)
                try:
                    f.step()
                except RuntimeError as exc:  # never let a reference stop the IK: hold where the filter is
                    failed.append((name, exc))
                    f.hold()
                self._due.add(name)
        return failed
