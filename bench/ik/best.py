"""The best r_wrist position error a stack allows: an independent constrained minimum (scipy SLSQP).

    min_q  sum_i c_i ||e_i(q)||^2 / 2                the r_wrist level's own objective (OBJECTIVES)
    s.t.   log6(M_foot0^-1 M_foot(q)) = 0          both soles (12 rows)
           c(q) = c0                               "com"         (3-D CoM held; L3, L4)
           log6(M_lw0^-1 M_l_wrist(q)) = 0         "com+l_wrist" (left wrist pose held; L4)
           q_min <= q_j <= q_max                   joint limits (bounds)

and the best error is r_wrist's position error at that minimum. Where r_wrist is alone in its level (L4, and the
reachability lines) the objective is its position error only. Where it shares a level with weighted tasks (soft
priorities: L1, L2, L3, the paper's stack, pink's and mink's L1) the level cannot end anywhere but at a stationary
point of sum_i w_i lambda_i ||e_i||^2 / 2 (with qdot = 0 its KKT conditions are sum_i w_i J_i^T (lambda_i e_i) +
bounds = 0, and for the orientation rows J^T log3 is the exact gradient of ||log3||^2 / 2 since Jlog3^T theta =
theta), so the best that stack allows r_wrist is its error at the constrained minimum of that weighted sum: the
weights' compromise, which no solver of that stack can beat. Errors as coman_wbc's tasks define them: position
p - p_ref (world), orientation log3(R R_ref^T), CoM c - c0, posture q_j - q_home.

over q = q_home (+) x, x in the tangent space (base + joints, 35), with analytic gradients (pinocchio
frame Jacobians, Jlog6, dIntegrate). Several starts: the homing pose and a few random postures around it
(fixed seed), never the IK's own results, so that the minimum is independent of the IK under test; the start
with the lowest objective wins. For r_wrist alone, a start whose error is below `REACHED` m ends the search
(the goal is reachable, the minimum is ~0).
With OPENBLAS/OMP threads at 1 a solve takes ~5 ms (reachable) to ~60 ms per start (not reachable), the
whole check under a minute: nothing is cached. (With the default BLAS threading on the shared 2 cores the
same solve took 100x longer.)
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from .protocol import LAMBDA_POSTURE, LAMBDA_TASK

REACHED = 1e-6          # m: a start that gets this close ends the search
FEASIBLE = 1e-6         # accepted equality violation (m, rad)
N_RANDOM_STARTS = 8
START_SPREAD = 0.3      # rad: random starts = home + U(-0.3, 0.3) on every joint, clipped into the limits
CONSTRAINT_SETS = {
    "feet": (),
    "com": ("com",),
    "com+l_wrist": ("com", "l_wrist"),
}
# The r_wrist level of each stack as the terms (task, w_i lambda_i) of its objective; lambda on the step dq as in
# the protocol (b = -(lambda/dt) e on qdot). "r_wrist_pose": the goal position and the start orientation (the
# paper's full-pose task).
_W = LAMBDA_TASK
OBJECTIVES = {
    "r_wrist": (("r_wrist", 1.0),),
    "L1": (("l_wrist", 0.1 * _W), ("r_wrist", _W), ("com", _W), ("postural", 1e-4 * LAMBDA_POSTURE)),
    "L2": (("com", _W), ("l_wrist", 0.1 * _W), ("r_wrist", _W)),
    "L3": (("l_wrist", 0.1 * _W), ("r_wrist", _W)),
    "paper": (("l_wrist", 1.0), ("r_wrist_pose", 1.0), ("com", 1.0)),
}
# The best error each stack allows: (its r_wrist level's objective, the constraints held above it).
STACK_REFERENCES = {
    "L1": ("L1", "feet"),
    "L2": ("L2", "feet"),
    "L3": ("L3", "com"),
    "L4": ("r_wrist", "com+l_wrist"),
    "paper": ("paper", "feet"),
}


class ConstrainedBest:
    def __init__(self, rm, q0: np.ndarray):
        self.rm = rm
        self.m = rm.model
        self.d = self.m.createData()
        self.q0 = np.array(q0)
        self.nv = self.m.nv
        self.f_r = rm.frame_id("r_wrist")
        self.f_l = rm.frame_id("l_wrist")
        self.feet = [rm.frame_id("l_sole"), rm.frame_id("r_sole")]
        d0 = self.m.createData()
        pin.framesForwardKinematics(self.m, d0, self.q0)
        self.M_feet0 = [d0.oMf[f].copy() for f in self.feet]
        self.M_l0 = d0.oMf[self.f_l].copy()
        self.M_r0 = d0.oMf[self.f_r].copy()
        self.c0 = pin.centerOfMass(self.m, d0, self.q0).copy()
        lo = np.full(self.nv, -np.inf)
        hi = np.full(self.nv, np.inf)
        lo[6:] = rm.lower - self.q0[7:]
        hi[6:] = rm.upper - self.q0[7:]
        self.lo, self.hi = lo, hi
        self.bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b) for a, b in zip(lo, hi)]
        self._key = None

    # ------------------------------------------------------------------ kinematics at x, cached
    def _at(self, x):
        k = x.tobytes()
        if k == self._key:
            return
        self._key = k
        m, d = self.m, self.d
        q = pin.integrate(m, self.q0, x)
        self.dI = pin.dIntegrate(m, self.q0, x, pin.ARG1)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        self.q = q

    def _log6(self, fid, M0):
        Mrel = M0.actInv(self.d.oMf[fid])
        e = pin.log6(Mrel).vector
        J = pin.Jlog6(Mrel) @ pin.getFrameJacobian(self.m, self.d, fid, pin.LOCAL) @ self.dI
        return e, J

    def objective(self, x, goal, terms=OBJECTIVES["r_wrist"]):
        """sum_i c_i ||e_i||^2 / 2 and its gradient in x."""
        self._at(x)
        value, grad = 0.0, np.zeros(self.nv)
        for task, c in terms:
            e, J = self._error(task, goal)
            value += 0.5 * c * float(e @ e)
            grad += c * (e @ J)
        return value, grad

    def _error(self, task, goal):
        """(e, de/dx) of a task as coman_wbc defines it (position world, orientation log3(R R_ref^T) whose
        gradient term J_w^T log3 is exact, see the module doc)."""
        m, d = self.m, self.d
        if task in ("r_wrist", "r_wrist_pose", "l_wrist"):
            fid = self.f_l if task == "l_wrist" else self.f_r
            J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED) @ self.dI
            M = d.oMf[fid]
            if task == "r_wrist":
                return M.translation - goal, J[:3]
            M_ref = self.M_l0 if task == "l_wrist" else pin.SE3(self.M_r0.rotation, np.asarray(goal, dtype=float))
            e = np.concatenate([M.translation - M_ref.translation, pin.log3(M.rotation @ M_ref.rotation.T)])
            return e, J
        if task == "com":
            c = pin.centerOfMass(m, d, self.q, False)
            return c - self.c0, pin.jacobianCenterOfMass(m, d, self.q, False) @ self.dI
        if task == "postural":
            return self.q[7:] - self.q0[7:], self.dI[6:]
        raise ValueError(f"unknown task {task!r}")

    def r_wrist_error(self, x, goal) -> float:
        self._at(x)
        return float(np.linalg.norm(self.d.oMf[self.f_r].translation - goal))

    def equalities(self, x, held):
        self._at(x)
        es, Js = [], []
        for fid, M0 in zip(self.feet, self.M_feet0):
            e, J = self._log6(fid, M0)
            es.append(e)
            Js.append(J)
        if "com" in held:
            c = pin.centerOfMass(self.m, self.d, self.q, False)
            Jc = pin.jacobianCenterOfMass(self.m, self.d, self.q, False)
            es.append(c - self.c0)
            Js.append(Jc @ self.dI)
        if "l_wrist" in held:
            e, J = self._log6(self.f_l, self.M_l0)
            es.append(e)
            Js.append(J)
        return np.concatenate(es), np.vstack(Js)

    # ------------------------------------------------------------------ one goal
    def starts(self, seed: int):
        rng = np.random.default_rng(seed)
        xs = [np.zeros(self.nv)]
        for _ in range(N_RANDOM_STARTS):
            x = np.zeros(self.nv)
            x[6:] = np.clip(rng.uniform(-START_SPREAD, START_SPREAD, self.nv - 6), self.lo[6:], self.hi[6:])
            xs.append(x)
        return xs

    def _minimize(self, x0, goal, held, terms):
        """One SLSQP run from x0: (objective, r_wrist error, violation, q) at its end."""
        cons = {"type": "eq", "fun": lambda x: self.equalities(x, held)[0],
                "jac": lambda x: self.equalities(x, held)[1]}
        res = minimize(lambda x: self.objective(x, goal, terms), x0, jac=True, method="SLSQP",
                       bounds=self.bounds, constraints=[cons], options={"maxiter": 500, "ftol": 1e-14})
        x = np.clip(res.x, self.lo, self.hi)
        viol = float(np.max(np.abs(self.equalities(x, held)[0])))
        return self.objective(x, goal, terms)[0], self.r_wrist_error(x, goal), viol, self.q.copy()

    def local(self, goal, held, q_end, terms=OBJECTIVES["r_wrist"]):
        """r_wrist's error at the constrained minimum SLSQP reaches from an IK's own final posture q_end (the
        local optimum of the basin the IK ended in; nan if SLSQP ends infeasible)."""
        x0 = np.clip(pin.difference(self.m, self.q0, q_end), self.lo, self.hi)
        _, error, viol, _ = self._minimize(x0, goal, held, terms)
        return error if viol <= FEASIBLE else np.nan

    def solve(self, goal, held, seed=0, terms=OBJECTIVES["r_wrist"]):
        """(r_wrist error at the minimum in m, violation, q at the minimum, starts tried)."""
        alone = tuple(terms) == OBJECTIVES["r_wrist"]
        best = (np.inf, np.inf, np.inf, self.q0.copy())  # (objective, error, violation, q)
        tried = 0
        for x0 in self.starts(seed):
            tried += 1
            value, error, viol, q = self._minimize(x0, goal, held, terms)
            if viol <= FEASIBLE and value < best[0]:
                best = (value, error, viol, q)
            if alone and best[1] < REACHED:
                break
        return best[1], best[2], best[3], tried


def constrained_minima(rm, q0, goals, sets=tuple(CONSTRAINT_SETS), seed=0, stacks=tuple(STACK_REFERENCES)):
    """{name: {"error": (n,), "violation": (n,), "q": (n, nq), "tried": (n,)}} for every constraint set (r_wrist
    alone) and every stack of `stacks` (its r_wrist level's objective, see STACK_REFERENCES)."""
    out = {}
    solver = ConstrainedBest(rm, q0)
    jobs = [(name, CONSTRAINT_SETS[name], OBJECTIVES["r_wrist"]) for name in sets]
    jobs += [(f"stack:{name}", CONSTRAINT_SETS[STACK_REFERENCES[name][1]], OBJECTIVES[STACK_REFERENCES[name][0]])
             for name in stacks]
    for name, held, terms in jobs:
        res = [solver.solve(g, held, seed + i, terms) for i, g in enumerate(goals)]
        out[name] = {"error": np.array([r[0] for r in res]), "violation": np.array([r[1] for r in res]),
                     "q": np.array([r[2] for r in res]), "tried": np.array([r[3] for r in res])}
    return out


def local_minima(rm, q0, goals, stack: str, q_ends) -> np.ndarray:
    """(n,) r_wrist errors at the constrained minima of `stack`'s r_wrist level (STACK_REFERENCES) that SLSQP
    reaches from an IK's final postures q_ends: where the IK's own basin bottoms out. An IK whose final error
    matches it converged; one far above it did not (a miss of the independent minimum with a match here is a
    different basin of the same objective, not a failure to converge)."""
    solver = ConstrainedBest(rm, q0)
    objective, held = STACK_REFERENCES[stack]
    terms, held = OBJECTIVES[objective], CONSTRAINT_SETS[held]
    return np.array([solver.local(g, held, q, terms) for g, q in zip(goals, q_ends)])
