"""Minimum-effort task: descend the gravity effort f(q) = tau_g^T W tau_g (paper, after OpenSoT's MinimumEffort).

tau_g = g(q)[6:] are the joint torques that hold the free-floating model against gravity (no contact forces:
as in OpenSoT, the weight carried by the stance leg is not modelled). W is diagonal on the joints:
"effort_limits" W = diag(1 / tau_max^2) (OpenSoT's choice, f dimensionless), "identity" (W in (N m)^-2), or
an array of 29 weights in the project's order.

    A = I (nv rows),  b = -(lambda/dt) grad f,  grad f = 2 (dg/dq)^T W g   (tangent space, 1/rad)
(OpenSoT: b = -lambda grad f on the step dq, i.e. an implicit gradient step of 1 rad^2 per tick).

gradient = "analytic" uses pinocchio's computeGeneralizedGravityDerivatives; "numerical" the paper's
two-point estimate grad_i = (f(q + h e_i) - f(q - h e_i)) / 2h on the manifold (pin.integrate), 2 nv gravity
evaluations. `error` holds grad f and `effort` holds f.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model import BASE_NV
from .base import Task


class MinimumEffort(Task):
    kind = "min_effort"
    full_rank = True
    constant_A = True  # A = I

    def __init__(self, name: str = "min_effort", gain: float = 1.0, weight: float = 1.0,
                 weights="effort_limits", gradient: str = "analytic", step: float = 1e-6):
        if gradient not in ("analytic", "numerical"):
            raise ValueError("gradient is 'analytic' or 'numerical'")
        super().__init__(name, 0, gain=gain, weight=weight)
        self.weights_spec = weights
        self.gradient = gradient
        self.step = float(step)
        self.effort = 0.0

    def _bind(self, model):
        nv = model.nv
        self.dim = nv
        self.A = np.eye(nv)
        self.b = np.zeros(nv)
        self.error = np.zeros(nv)
        self.W = np.zeros(nv)  # diagonal of W over v (0 on the base)
        spec = self.weights_spec
        if isinstance(spec, str):
            if spec == "effort_limits":
                self.W[BASE_NV:] = 1.0 / model.effort_limit**2
            elif spec == "identity":
                self.W[BASE_NV:] = 1.0
            else:
                raise ValueError("weights: 'effort_limits', 'identity' or 29 values")
        else:
            w = np.asarray(spec, dtype=float)
            self.W[model.idx_v] = w  # project order -> v order
        if self.gradient == "analytic":
            model.require(gravity_derivatives=True)
        else:
            model.require(gravity=True)
            self._data = model.model.createData()
            self._dq = np.zeros(nv)
        self._Wg = np.zeros(nv)

    def gram(self, state):
        return self.A  # I

    def effort_of(self, g: np.ndarray) -> float:
        return float(g @ (self.W * g))

    def gradient_analytic(self, state) -> np.ndarray:
        np.multiply(self.W, state.g, out=self._Wg)
        return 2.0 * state.dg_dq.T @ self._Wg

    def gradient_numerical(self, state, step: float | None = None) -> np.ndarray:
        m = self.model.model
        h = self.step if step is None else step
        grad = np.empty(self.model.nv)
        dq = np.zeros(self.model.nv)
        for i in range(self.model.nv):
            dq[i] = h
            fp = self.effort_of(pin.computeGeneralizedGravity(m, self._data_numeric(), pin.integrate(m, state.q, dq)))
            dq[i] = -h
            fm = self.effort_of(pin.computeGeneralizedGravity(m, self._data_numeric(), pin.integrate(m, state.q, dq)))
            dq[i] = 0.0
            grad[i] = (fp - fm) / (2.0 * h)
        return grad

    def _data_numeric(self):
        if not hasattr(self, "_data"):
            self._data = self.model.model.createData()
        return self._data

    def update(self, state, dt):
        self.effort = self.effort_of(state.g)
        grad = self.gradient_analytic(state) if self.gradient == "analytic" else self.gradient_numerical(state)
        np.copyto(self.error, grad)
        np.multiply(grad, -self.gain / dt, out=self.b)

    def parameters(self):
        w = self.weights_spec if isinstance(self.weights_spec, str) else list(np.asarray(self.weights_spec, float))
        return {"type": self.kind, "gain": self.gain, "weights": w, "gradient": self.gradient}
