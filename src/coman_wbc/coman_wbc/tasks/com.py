"""Centre-of-mass task: A = J_com (3 x nv), e = c - c_ref, b = c_dot_ref - (lambda/dt) e.

For the CoM in the horizontal plane only, select rows: `com["x", "y"]`.
"""
from __future__ import annotations

import numpy as np

from .base import Task


class CoM(Task):
    axes = ("x", "y", "z")
    kind = "com"

    def __init__(self, name: str = "com", gain: float = 1.0, weight: float = 1.0):
        super().__init__(name, 3, gain=gain, weight=weight)
        self.reference: np.ndarray | None = None
        self.velocity = np.zeros(3)
        self._feedforward = False  # velocity != 0 (b += velocity is skipped otherwise)

    def _bind(self, model):
        model.require(com=True)

    def set_reference(self, position, velocity=None):
        self.reference = np.array(position, dtype=float).reshape(3)
        self.velocity[:] = 0.0 if velocity is None else velocity
        self._feedforward = bool(self.velocity.any())

    def hold(self, state):
        self.set_reference(state.com)

    def update(self, state, dt):
        if self.reference is None:
            self.reference = state.com.copy()
        self.A[...] = state.J_com
        np.subtract(state.com, self.reference, out=self.error)
        np.multiply(self.error, -self.gain / dt, out=self.b)
        if self._feedforward:
            self.b += self.velocity
