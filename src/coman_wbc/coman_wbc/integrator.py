"""Open-loop integration of the IK output: q_d <- q_d (+) qdot dt (pin.integrate: the base on SE(3)), then the
joint positions clipped to their limits."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .model import BASE_NQ

# A tick integrates the robot time since the last one, but over at most MAX_TICK_STRETCH nominal periods (after a
# stall the robot must not lurch) and at least MIN_TICK_SPAN of one.
MAX_TICK_STRETCH = 4.0
MIN_TICK_SPAN = 0.25


def tick_span(elapsed_s: float, period_s: float) -> float:
    """The span a tick integrates (q_d and the references), `elapsed_s` of robot time after the last one."""
    return min(max(elapsed_s, MIN_TICK_SPAN * period_s), MAX_TICK_STRETCH * period_s)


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
