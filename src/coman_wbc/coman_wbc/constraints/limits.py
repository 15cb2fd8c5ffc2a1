"""Joint position limits (paper eq. 7-8) and velocity limits with velocity allocation (eq. 9-12).

Joint limits, as velocity bounds over one tick:
    gain (q_min - q) / dt  <=  qdot_j  <=  gain (q_max - q) / dt
gain = 1 is eq. 7-8 (the limit may be reached in one tick); a smaller gain approaches it exponentially. If q is
outside its range (a measured seed), the bound on the far side is widened to 0: the joint may come back, or
stay, but never go further out, and qdot = 0 stays feasible.

Velocity limits, per level i (0-based, N levels):  |qdot_j| <= alpha_i qdot_max_j, and for the floating base
|v_lin| <= alpha_i base_linear (m/s), |w| <= alpha_i base_angular (rad/s) (pinocchio's base velocity, in the base
frame). Velocity allocation (eq. 11-12): the higher levels get a fraction of the limits so that the levels below
keep room to move. With a scalar alpha (the paper's alpha_1):
    alpha_i = alpha_1 + (1 - alpha_1) i / (N - 1)      (alpha_1 at the top, 1 at the last level; 1 if N = 1)
which is OpenSoT's VelocityAllocation with min_velocity = alpha_1 qdot_max and max_velocity = qdot_max
(linear interpolation over the levels). A list gives alpha_i explicitly. Because level i+1 contains level i's
solution (|qdot_i*| <= alpha_i qdot_max) and may use up to alpha_{i+1} qdot_max, every lower level keeps at
least (alpha_{i+1} - alpha_i) qdot_max per joint in the null space of the levels above.
"""
from __future__ import annotations

import numpy as np

from ..model import BASE_NQ, BASE_NV
from .base import BoundConstraint


class JointLimits(BoundConstraint):
    type_name = "joint_limits"

    def __init__(self, name: str = "joint_limits", gain: float = 1.0):
        super().__init__(name)
        if not 0.0 < gain <= 1.0:
            raise ValueError("joint-limit gain must be in (0, 1]")
        self.gain = float(gain)

    def _bind(self, model):
        # both sides in one (2, n_joints) array, so that each step is one numpy call for both
        self._limits = np.stack([model.lower, model.upper])
        self._bounds = np.zeros_like(self._limits)
        self._lo, self._hi = self._bounds
        self._zeros = np.zeros(model.n_joints)  # (an array: numpy converts a scalar argument at every call)

    def apply(self, state, dt, level, n_levels, lb, ub):
        np.subtract(self._limits, state.q[BASE_NQ:], out=self._bounds)
        self._bounds *= self.gain / dt
        np.minimum(self._lo, self._zeros, out=self._lo)
        np.maximum(self._hi, self._zeros, out=self._hi)
        lb_joints, ub_joints = lb[BASE_NV:], ub[BASE_NV:]
        np.maximum(lb_joints, self._lo, out=lb_joints)
        np.minimum(ub_joints, self._hi, out=ub_joints)

    def parameters(self):
        return {"type": self.type_name, "gain": self.gain}


class VelocityLimits(BoundConstraint):
    type_name = "velocity_limits"
    level_dependent = True

    def __init__(self, name: str = "velocity_limits", limits=None, alpha=1.0, base_linear: float = 1.0,
                 base_angular: float = 2.0):
        super().__init__(name)
        self.limits_spec = limits
        self.alpha = alpha if np.isscalar(alpha) else tuple(float(a) for a in alpha)
        if np.isscalar(alpha) and not 0.0 < float(alpha) <= 1.0:
            raise ValueError("alpha_1 must be in (0, 1]")
        if not (np.isfinite(base_linear) and np.isfinite(base_angular) and base_linear > 0 and base_angular > 0):
            raise ValueError("the floating-base velocity bounds must be finite and positive")
        self.base_linear = float(base_linear)
        self.base_angular = float(base_angular)
        self._same_key, self._same = None, True  # same_for_all_levels' last answer and its (alpha, n_levels)

    def _bind(self, model):
        v = np.empty(model.nv)
        v[:3] = self.base_linear
        v[3:BASE_NV] = self.base_angular
        spec = self.limits_spec
        if spec is None:
            v[BASE_NV:] = model.velocity_limit
        elif np.isscalar(spec):
            v[BASE_NV:] = float(spec)
        else:
            v[model.idx_v] = np.asarray(spec, dtype=float)  # project order
        if not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ValueError("velocity limits must be finite and positive")
        v.setflags(write=False)  # (the scaled bounds below are made from it once)
        self.vmax = v
        self._scaled = {}  # level -> (alpha_i, -alpha_i vmax, alpha_i vmax), remade when alpha_i changes

    def alpha_of(self, level: int, n_levels: int) -> float:
        """alpha_i of level `level` (0-based) in a stack of n_levels (velocity allocation)."""
        if not np.isscalar(self.alpha):
            if len(self.alpha) != n_levels:
                raise ValueError(f"{len(self.alpha)} alphas for a stack of {n_levels} levels")
            return self.alpha[level]
        if n_levels <= 1:
            return 1.0
        a1 = float(self.alpha)
        return a1 + (1.0 - a1) * level / (n_levels - 1)

    def same_for_all_levels(self, n_levels: int) -> bool:
        key = (self.alpha, n_levels)  # (asked every tick; alpha may change online)
        if self._same_key != key:
            first = self.alpha_of(0, n_levels)
            self._same = all(self.alpha_of(i, n_levels) == first for i in range(1, n_levels))
            self._same_key = key
        return self._same

    def apply(self, state, dt, level, n_levels, lb, ub):
        alpha = self.alpha_of(level, n_levels)
        scaled = self._scaled.get(level)
        if scaled is None or scaled[0] != alpha:
            upper = alpha * self.vmax
            scaled = self._scaled[level] = (alpha, -upper, upper)
        np.maximum(lb, scaled[1], out=lb)
        np.minimum(ub, scaled[2], out=ub)

    def parameters(self):
        spec = self.limits_spec
        if spec is not None and not np.isscalar(spec):
            spec = [float(x) for x in spec]
        return {"type": self.type_name, "limits": spec, "alpha": self.alpha, "base_linear": self.base_linear,
                "base_angular": self.base_angular}
