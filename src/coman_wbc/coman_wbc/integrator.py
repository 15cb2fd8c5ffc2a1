"""Open-loop integration of the IK output: q_d <- q_d (+) qdot dt (pin.integrate: the base on SE(3)), then the
joint positions clipped to their limits."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .model import BASE_NQ


def integrate(model, q: np.ndarray, qdot: np.ndarray, dt: float, out: np.ndarray | None = None,
              clip: bool = True) -> np.ndarray:
    """q (+) qdot dt for a RobotModel; into `out` if given (may be q itself)."""
    qn = pin.integrate(model.model, q, qdot * dt)
    if clip:  # (np.maximum, np.minimum: np.clip's Python wrappers cost more than both)
        joints = qn[BASE_NQ:]
        np.maximum(joints, model.lower, out=joints)
        np.minimum(joints, model.upper, out=joints)
    if out is None:
        return qn
    out[...] = qn
    return out
