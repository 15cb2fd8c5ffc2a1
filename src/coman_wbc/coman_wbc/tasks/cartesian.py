"""Cartesian task: the pose of a frame in the world, or relative to another frame.

Rows: [x y z rx ry rz]. With world Jacobians J = [Jv; Jw] (LOCAL_WORLD_ALIGNED):
    A = J,    e = [p - p_ref ; log3(R R_ref^T)],    b = v_ref - (lambda/dt) [e_p ; lambda_o e_o]
(v_ref: feedforward twist, linear velocity of the frame origin and angular velocity, in world).
d/dt log3(R R_ref^T) = Jl^-1(e_o) w and Jl^-1(e) e = e, so w = -k e_o decays e_o exponentially even for large
rotations: A = Jw needs no correction.

Relative to a base frame b (e.g. a wrist w.r.t. the torso), everything is expressed in b:
    p = R_b^T (p_a - p_b),  R = R_b^T R_a,
    A_lin = R_b^T (Jv_a - Jv_b + [p_a - p_b]x Jw_b),  A_ang = R_b^T (Jw_a - Jw_b),
and the feedforward twist is in b as well.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import Task


def _skew(v, out):
    out[0, 1], out[0, 2], out[1, 2] = -v[2], v[1], -v[0]
    out[1, 0], out[2, 0], out[2, 1] = v[2], -v[1], v[0]
    return out


def as_se3(pose) -> pin.SE3:
    """pin.SE3, a 4x4 homogeneous matrix, a 7-vector [xyz, qx qy qz qw] or a 3-vector (position only, identity
    rotation)."""
    if isinstance(pose, pin.SE3):
        return pose.copy()
    a = np.asarray(pose, dtype=float)
    if a.shape == (4, 4):
        return pin.SE3(a)
    if a.shape == (7,):
        return pin.XYZQUATToSE3(a)
    if a.shape == (3,):
        return pin.SE3(np.eye(3), a)
    raise ValueError(f"cannot read a pose from an array of shape {a.shape}")


class Cartesian(Task):
    axes = ("x", "y", "z", "rx", "ry", "rz")
    kind = "cartesian"

    def __init__(self, name: str, frame: str, base: str | None = None, gain: float = 1.0,
                 orientation_gain: float = 1.0, weight: float = 1.0):
        super().__init__(name, 6, gain=gain, weight=weight)
        self.frame = frame
        self.base = base
        self.orientation_gain = float(orientation_gain)
        self.reference: pin.SE3 | None = None  # None: hold the pose of the first update
        self.velocity = np.zeros(6)  # feedforward twist
        self._feedforward = False  # velocity != 0 (b += velocity is skipped otherwise)
        self._skew = np.zeros((3, 3))
        self._tmp = None
        self._Rerr = np.zeros((3, 3))
        self._ref_seen = None

    def _bind(self, model):
        ids = model.require(frames=[self.frame] + ([self.base] if self.base else []))
        self.fid = ids[0]
        self.bid = ids[1] if self.base else None
        self._tmp = np.zeros((3, model.nv))
        # the position and orientation rows of error, b and the feedforward, as views (made once: slicing costs
        # every tick)
        self._e_lin, self._e_ang = self.error[:3], self.error[3:]
        self._b_lin, self._b_ang = self.b[:3], self.b[3:]
        self._velocity_lin = self.velocity[:3]

    def set_frame(self, frame: str) -> None:
        """Track another frame (e.g. the swing foot changing sides). The reference is dropped: the task holds
        the new frame's pose at the next update unless a reference is set first."""
        if frame == self.frame:
            return
        self.frame = frame
        if self.model is not None:
            self.fid = self.model.require(frames=[frame])[0]
        self.reference = None
        self.velocity[:] = 0.0
        self._feedforward = False

    def set_reference(self, pose, velocity=None):
        """Desired pose (pin.SE3, 4x4, [xyz qxyzw]) in world, or in the base frame for a relative task; a
        position alone (xyz) keeps the reference orientation (the present one if there is no reference yet).
        Optional feedforward twist (6,) [linear; angular] in the same frame."""
        a = None if isinstance(pose, pin.SE3) else np.asarray(pose, dtype=float)
        if a is not None and a.shape == (3,):
            if self.reference is None:
                if self.model is None or self.model.state.tick == 0:
                    raise ValueError(f"task {self.name!r} has no reference orientation yet: give a full pose")
                self.reference = self.pose(self.model.state)
            self.reference = pin.SE3(self.reference.rotation.copy(), a.copy())
        else:
            self.reference = as_se3(pose)
        if velocity is None:
            self.velocity[:] = 0.0
        else:
            self.velocity[:] = velocity
        self._feedforward = bool(self.velocity.any())

    def pose(self, state) -> pin.SE3:
        """Current pose of the frame (in world, or in the base frame)."""
        oMa = state.placement(self.fid)
        if self.bid is None:
            return oMa.copy()
        return state.placement(self.bid).actInv(oMa)

    def hold(self, state):
        self.set_reference(self.pose(state))

    def update(self, state, dt):
        self._update(state, dt, True)

    def update_rows(self, state, dt, rows):
        # position rows only (a SubTask of x, y, z): no rotation error, and the orientation rows of error and b
        # are left as they are
        self._update(state, dt, bool(rows) and max(rows) >= 3)

    def _update(self, state, dt, orientation: bool):
        Ja = state.jacobian(self.fid)
        oMa = state.placement(self.fid)
        if self.bid is None:
            self.A[...] = Ja
            p, R = oMa.translation, None  # R is read below where needed (pinocchio copies it out)
        else:
            Jb = state.jacobian(self.bid)
            oMb = state.placement(self.bid)
            Rbt = oMb.rotation.T
            dp = oMa.translation - oMb.translation
            tmp = self._tmp
            np.subtract(Ja[:3], Jb[:3], out=tmp)
            tmp += _skew(dp, self._skew) @ Jb[3:]
            np.dot(Rbt, tmp, out=self.A[:3])
            np.subtract(Ja[3:], Jb[3:], out=tmp)
            np.dot(Rbt, tmp, out=self.A[3:])
            p, R = Rbt @ dp, Rbt @ oMa.rotation
        if self.reference is None:
            self.reference = pin.SE3(oMa.rotation if R is None else R, p)  # (SE3 copies them)
        ref = self.reference
        if ref is not self._ref_seen:  # cache the reference's arrays (pinocchio returns copies on access)
            self._ref_seen, self._p_ref, self._RrefT = ref, ref.translation, ref.rotation.T.copy()
        np.subtract(p, self._p_ref, out=self._e_lin)
        if not orientation:
            np.multiply(self._e_lin, -self.gain / dt, out=self._b_lin)
            if self._feedforward:
                self._b_lin += self._velocity_lin
            return
        np.dot(oMa.rotation if R is None else R, self._RrefT, out=self._Rerr)
        self._e_ang[...] = pin.log3(self._Rerr)
        np.multiply(self.error, -self.gain / dt, out=self.b)
        if self.orientation_gain != 1.0:
            self._b_ang *= self.orientation_gain
        if self._feedforward:
            self.b += self.velocity

    def parameters(self):
        return {"type": self.kind, "frame": self.frame, "base": self.base, "gain": self.gain,
                "orientation_gain": self.orientation_gain}
