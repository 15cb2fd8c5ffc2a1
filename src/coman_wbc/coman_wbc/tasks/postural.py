"""Postural task of the paper, optionally weighted by the joint-space inertia M(q).

The desired velocity is v = [0 (base) ; -(lambda/dt) (q_j - q_ref)] (tangent space, pinocchio's v order) and
the task minimises (qdot - v)^T W (qdot - v):
- weighting "mass" (the paper's W = M(q)): with M = U D U^T (pinocchio.cholesky, unit upper-triangular U),
  L = U D^1/2 gives M = L L^T and the task is A = L^T = D^1/2 U^T, b = L^T v, so ||A qdot - b||^2 =
  (qdot - v)^T M (qdot - v): the kinetic energy of the deviation from v. The base rows are part of it
  (v_base = 0: base motion costs its kinetic energy too). W has units of M (kg, kg m^2);
- weighting "identity": A = I (nv rows), b = v.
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
                 weighting: str = "mass", reference=None):
        if weighting not in ("mass", "identity"):
            raise ValueError("weighting is 'mass' (W = M(q)) or 'identity'")
        self.weighting = weighting
        self._reference_arg = reference
        self.reference: np.ndarray | None = None  # pinocchio-order joint positions
        super().__init__(name, 0, gain=gain, weight=weight)

    def _bind(self, model):
        self.dim = model.nv
        self.A = np.zeros((self.dim, model.nv))
        self.b = np.zeros(self.dim)
        self.error = np.zeros(self.dim)
        self.axes = BASE_AXES + model.pin_joint_names
        self._v = np.zeros(model.nv)
        self._sqrtD = np.zeros(model.nv)
        self._eye = np.eye(model.nv)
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

    def gram(self, state):
        return state.M if self.weighting == "mass" else self._eye

    def hold(self, state):
        pass  # the posture reference is the home posture (or what set_reference gave), not the present one

    def update(self, state, dt):
        e = self.error
        np.subtract(state.q[BASE_NQ:], self.reference, out=e[BASE_NV:])
        v = self._v
        np.multiply(e, -self.gain / dt, out=v)
        if self.weighting == "mass":
            np.sqrt(state.D, out=self._sqrtD)
            np.multiply(state.U.T, self._sqrtD[:, None], out=self.A)  # D^1/2 U^T
            np.dot(self.A, v, out=self.b)
        else:
            np.copyto(self.b, v)

    def parameters(self):
        return {"type": self.kind, "gain": self.gain, "weighting": self.weighting,
                "reference": None if self.reference is None else self.reference.round(12).tolist()}
