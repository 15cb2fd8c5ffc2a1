"""Postural task of the paper, optionally weighted by the joint-space inertia M(q).

The desired joint velocity is v_j = -(lambda/dt) (q_j - q_ref) and the task minimises (qdot - v)^T W (qdot - v)
over the whole tangent space (pinocchio's v order), v = [v_b; v_j]:
- weighting "mass" (the paper's W = M(q)): with M = U D U^T (pinocchio.cholesky, unit upper-triangular U),
  L = U D^1/2 gives M = L L^T and the task is A = L^T = D^1/2 U^T, b = L^T v, so ||A qdot - b||^2 =
  (qdot - v)^T M (qdot - v): the kinetic energy of the deviation from v. W has units of M (kg, kg m^2);
- weighting "identity": A = I (nv rows), b = v.
The base part v_b: the paper's model is anchored at the stance foot (OpenSoT 2015 had no floating base), so
M(q) there is the inertia of the tree rooted at the foot, in which the legs carry the whole body. With a
floating base the same metric is the full M restricted to contact-consistent motions, which needs a
contact-consistent v: with `anchors` (the frames in contact; "contacts" = follow the stack's Contact
constraint, the default) v_b solves J_c,b v_b = -J_c,j v_j (least squares in double support), so that
qdot - v is a motion with the feet fixed. Without anchors (None) v_b = 0: measured on the 10 cm reach of
Table I in double support, the M-weighted posture then settles with the knees 0.94-0.96 rad off home (leg
joints with the base held swing only the light feet, so the free-floating M makes them cheap), against
0.02-0.05 rad (all leg joints within 0.08 rad) with anchors.
Rows are named by the variables: base_vx .. base_wz, then the joints in pinocchio's order, so
`postural["RShSag", "RElbj"]` selects joints (for the identity weighting: rows of A = I).
`error` is q - q_ref per variable (0 on the base rows).
"""
from __future__ import annotations

import numpy as np

from ..model import BASE_NQ, BASE_NV
from .base import Task

BASE_AXES = ("base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz")


class Postural(Task):
    kind = "postural"
    full_rank = True

    def __init__(self, name: str = "postural", gain: float = 1.0, weight: float = 1.0,
                 weighting: str = "mass", reference=None, anchors="contacts"):
        if weighting not in ("mass", "identity"):
            raise ValueError("weighting is 'mass' (W = M(q)) or 'identity'")
        self.weighting = weighting
        # None | "contacts" (resolved by the solver to the stack's Contact constraint) | frame names |
        # an object with a `frames` attribute (a Contact)
        self.anchors = anchors
        self._reference_arg = reference
        self.reference: np.ndarray | None = None  # pinocchio-order joint positions
        super().__init__(name, 0, gain=gain, weight=weight)

    def _bind(self, model):
        self.dim = model.nv
        self.A = np.zeros((self.dim, model.nv))
        self.b = np.zeros(self.dim)
        self.error = np.zeros(self.dim)
        self._e_joints = self.error[BASE_NV:]  # (the base rows stay 0)
        self.axes = BASE_AXES + model.pin_joint_names
        self._v = np.zeros(model.nv)
        self._sqrtD = np.zeros(model.nv)
        self._eye = np.eye(model.nv)
        self._anchor_ids = {}
        for f in self.anchor_frames():
            self._anchor_ids[f] = model.require(frames=[f])[0]
        if self.weighting == "mass":
            model.require(cholesky=True)
        else:
            self.A[:] = np.eye(model.nv)
        self.reference = np.array(model.home_joints)
        if self._reference_arg is not None:
            self.set_reference(self._reference_arg)

    def set_reference(self, joints):
        """Joint positions: 29 values in the project's order, or a dict joint name -> value (others kept)."""
        if self.model is None:
            self._reference_arg = joints
            return
        m = self.model
        if isinstance(joints, dict):
            idx = m.description.index(list(joints))
            self.reference[m.idx_v[idx] - BASE_NV] = np.fromiter(joints.values(), dtype=float)
        else:
            joints = np.asarray(joints, dtype=float)
            if joints.shape != (m.n_joints,):
                raise ValueError(f"expected {m.n_joints} joint positions in the project's order")
            self.reference[m.idx_v - BASE_NV] = joints

    @property
    def constant_A(self):
        return self.weighting == "identity"  # A = I

    def gram(self, state):
        return state.M if self.weighting == "mass" else self._eye

    def hold(self, state):
        pass  # the posture reference is the home posture (or what set_reference gave), not the present one

    def anchor_frames(self) -> tuple:
        a = self.anchors
        if a is None or isinstance(a, str):
            return ()  # "contacts" not linked to a Contact constraint: no anchor
        return tuple(getattr(a, "frames", a))

    def _base_velocity(self, state, v):
        """v_b with J_c,b v_b + J_c,j v_j = 0 for the anchor frames (least squares)."""
        frames = self.anchor_frames()
        if not frames:  # v_b = -(lambda/dt) e_b = 0 already (e_b = 0)
            return
        m = self.model
        Jb = np.empty((6 * len(frames), BASE_NV))
        r = np.empty(6 * len(frames))
        for k, f in enumerate(frames):
            fid = self._anchor_ids.get(f)
            if fid is None:  # a frame that came into contact after bind
                fid = self._anchor_ids[f] = m.require(frames=[f])[0]
            J = state.jacobian(fid)
            Jb[6 * k:6 * k + 6] = J[:, :BASE_NV]
            r[6 * k:6 * k + 6] = -(J[:, BASE_NV:] @ v[BASE_NV:])
        if len(frames) == 1:
            v[:BASE_NV] = np.linalg.solve(Jb, r)
        else:
            v[:BASE_NV] = np.linalg.solve(Jb.T @ Jb, Jb.T @ r)

    def update(self, state, dt):
        np.subtract(state.q[BASE_NQ:], self.reference, out=self._e_joints)
        v = self._v if self.weighting == "mass" else self.b  # (identity: b = v)
        np.multiply(self.error, -self.gain / dt, out=v)
        self._base_velocity(state, v)
        if self.weighting == "mass":
            np.sqrt(state.D, out=self._sqrtD)
            np.multiply(state.U.T, self._sqrtD[:, None], out=self.A)  # D^1/2 U^T
            np.dot(self.A, v, out=self.b)

    def parameters(self):
        a = self.anchors
        anchors = a if a is None or isinstance(a, str) else (
            f"<{a.name}>" if hasattr(a, "frames") else list(a))
        return {"type": self.kind, "gain": self.gain, "weighting": self.weighting, "anchors": anchors,
                "reference": None if self.reference is None else self.reference.round(12).tolist()}
