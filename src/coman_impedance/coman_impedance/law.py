"""The joint impedance law of one limb: tau = Kq (q_d - q) + Kd (qdot_d - qdot) + tau_g, saturated.

With qdot_d = 0 (holding a setpoint) it is the paper's tau = Kq (q_d - q) - Kd qdot + g(q). Gains are diagonal
(one stiffness and one damping per joint). All arrays are allocated once: `compute` allocates nothing.
"""
from __future__ import annotations

import numpy as np


class ImpedanceLaw:
    def __init__(self, stiffness, damping, effort_limit):
        self.stiffness = np.array(stiffness, dtype=float)
        self.damping = np.array(damping, dtype=float)
        self.effort_limit = np.array(effort_limit, dtype=float)
        n = self.stiffness.size
        if self.damping.shape != (n,) or self.effort_limit.shape != (n,):
            raise ValueError("stiffness, damping and effort_limit must have one value per joint")
        if (self.effort_limit <= 0).any():
            raise ValueError("effort limits must be positive")
        self._lowest = -self.effort_limit
        self.tau = np.zeros(n)
        self._error = np.zeros(n)

    def part(self, joints: slice) -> ImpedanceLaw:
        """The law of `joints` of this one, on views of its arrays: gains written into the part are this law's,
        and this law's `compute` computes the part's torque too (several limbs in one call, controller.LimbGroup)."""
        part = object.__new__(ImpedanceLaw)
        for name in ("stiffness", "damping", "effort_limit", "_lowest", "tau", "_error"):
            setattr(part, name, getattr(self, name)[joints])
        return part

    def compute(self, q, qdot, q_desired, qdot_desired, tau_gravity) -> np.ndarray:
        """The saturated torque (into `tau`, overwritten by the next call)."""
        tau, error = self.tau, self._error
        np.subtract(q_desired, q, out=error)
        np.multiply(self.stiffness, error, out=tau)
        np.subtract(qdot_desired, qdot, out=error)
        error *= self.damping
        tau += error
        tau += tau_gravity
        # saturation as two ufuncs: np.clip's wrapper costs ~4x as much per call here (measured)
        np.minimum(tau, self.effort_limit, out=tau)
        np.maximum(tau, self._lowest, out=tau)
        return tau
