"""The best r_wrist position error a stack allows: an independent constrained minimum (scipy SLSQP).

    min_q  1/2 ||p_r_wrist(q) - goal||^2
    s.t.   log6(M_foot0^-1 M_foot(q)) = 0          both soles (12 rows)
           c(q) = c0                               "com"         (3-D CoM held; L3, L4)
           log6(M_lw0^-1 M_l_wrist(q)) = 0         "com+l_wrist" (left wrist pose held; L4)
           q_min <= q_j <= q_max                   joint limits (bounds)

over q = q_home (+) x, x in the tangent space (base + joints, 35), with analytic gradients (pinocchio
frame Jacobians, Jlog6, dIntegrate). Several starts: the homing pose and a few random postures around it
(fixed seed), never the IK's own results, so that the minimum is independent of the IK under test. A start
whose solution has an error below `REACHED` m ends the search (the goal is reachable, the minimum is ~0).
With OPENBLAS/OMP threads at 1 a solve takes ~5 ms (reachable) to ~60 ms per start (not reachable), the
whole check a few seconds: nothing is cached. (With the default BLAS threading on the shared 2 cores the
same solve took 100x longer.)
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

REACHED = 1e-6          # m: a start that gets this close ends the search
FEASIBLE = 1e-6         # accepted equality violation (m, rad)
N_RANDOM_STARTS = 8
START_SPREAD = 0.3      # rad: random starts = home + U(-0.3, 0.3) on every joint, clipped into the limits
CONSTRAINT_SETS = {
    "feet": (),
    "com": ("com",),
    "com+l_wrist": ("com", "l_wrist"),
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

    def objective(self, x, goal):
        self._at(x)
        e = self.d.oMf[self.f_r].translation - goal
        J = pin.getFrameJacobian(self.m, self.d, self.f_r, pin.LOCAL_WORLD_ALIGNED)[:3] @ self.dI
        return 0.5 * float(e @ e), e @ J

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

    def solve(self, goal, held, seed=0):
        """(min error in m, violation, q at the minimum, starts tried)."""
        best = (np.inf, np.inf, self.q0.copy())
        tried = 0
        for x0 in self.starts(seed):
            tried += 1
            cons = {"type": "eq", "fun": lambda x: self.equalities(x, held)[0],
                    "jac": lambda x: self.equalities(x, held)[1]}
            res = minimize(lambda x: self.objective(x, goal), x0, jac=True, method="SLSQP", bounds=self.bounds,
                           constraints=[cons], options={"maxiter": 500, "ftol": 1e-14})
            x = np.clip(res.x, self.lo, self.hi)
            viol = float(np.max(np.abs(self.equalities(x, held)[0])))
            self._at(x)
            err = float(np.linalg.norm(self.d.oMf[self.f_r].translation - goal))
            if viol <= FEASIBLE and err < best[0]:
                best = (err, viol, self.q.copy())
            if best[0] < REACHED:
                break
        return best[0], best[1], best[2], tried


def constrained_minima(rm, q0, goals, sets=tuple(CONSTRAINT_SETS), seed=0):
    """{set name: {"error": (n,), "violation": (n,), "q": (n, nq), "tried": (n,)}}."""
    out = {}
    solver = ConstrainedBest(rm, q0)
    for name in sets:
        held = CONSTRAINT_SETS[name]
        res = [solver.solve(g, held, seed + i) for i, g in enumerate(goals)]
        out[name] = {"error": np.array([r[0] for r in res]), "violation": np.array([r[1] for r in res]),
                     "q": np.array([r[2] for r in res]), "tried": np.array([r[3] for r in res])}
    return out
