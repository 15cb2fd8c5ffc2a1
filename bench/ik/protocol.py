"""The protocol's constants, the goals, and one error evaluator shared by every IK under test."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

DT = 0.01            # s
STEPS = 1000         # step budget per goal
N_GOALS = 30
SPREAD = 0.2         # m: goal = home r_wrist position + U(-SPREAD, SPREAD) per axis
SUCCESS = 1e-3       # m: OpenSoT's success threshold on the r_wrist position error
AT_BEST_MARGIN = 5e-4  # m: "at best" when the final error is within this of an unreachable goal's minimum
LAMBDA_TASK = 0.1    # wrists and CoM
LAMBDA_POSTURE = 0.01
MU = 1e-6            # regularisation: ours mu ||qdot||^2 (x dt^2) == pink/mink damping ||dq||^2
FEET = ("l_sole", "r_sole")
BASE_LINEAR, BASE_ANGULAR = 1.0, 2.0   # floating-base velocity bounds (m/s, rad/s, base frame), everyone


def make_goals(p0: np.ndarray, seed: int, n: int = N_GOALS, spread: float = SPREAD) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return p0 + rng.uniform(-spread, spread, size=(n, 3))


class Evaluator:
    """Errors at a pinocchio configuration (its own data: never the solvers')."""

    def __init__(self, rm, q0):
        self.m = rm.model
        self.d = self.m.createData()
        self.f_r = rm.frame_id("r_wrist")
        self.f_l = rm.frame_id("l_wrist")
        self.feet = [rm.frame_id(f) for f in FEET]
        pin.framesForwardKinematics(self.m, self.d, q0)
        self.p_r0 = self.d.oMf[self.f_r].translation.copy()
        self.M_l0 = self.d.oMf[self.f_l].copy()
        self.M_feet0 = [self.d.oMf[f].copy() for f in self.feet]
        self.c0 = pin.centerOfMass(self.m, self.m.createData(), q0).copy()

    def r_wrist_error(self, q, goal) -> float:
        pin.forwardKinematics(self.m, self.d, q)
        return float(np.linalg.norm(pin.updateFramePlacement(self.m, self.d, self.f_r).translation - goal))

    def drifts(self, q) -> dict:
        """Feet (max over both, position m / angle rad), CoM (m) and left-wrist pose drifts from the start."""
        pin.framesForwardKinematics(self.m, self.d, q)
        feet = [pin.log6(M0.actInv(self.d.oMf[f])).vector for f, M0 in zip(self.feet, self.M_feet0)]
        lw = pin.log6(self.M_l0.actInv(self.d.oMf[self.f_l])).vector
        c = pin.centerOfMass(self.m, self.d, q)
        return {"feet_pos": max(np.linalg.norm(e[:3]) for e in feet),
                "feet_rot": max(np.linalg.norm(e[3:]) for e in feet),
                "com": float(np.linalg.norm(c - self.c0)),
                "l_wrist_pos": float(np.linalg.norm(lw[:3])), "l_wrist_rot": float(np.linalg.norm(lw[3:]))}
