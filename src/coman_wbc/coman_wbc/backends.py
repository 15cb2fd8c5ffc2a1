"""QP back-ends for one level (the solver's back-end side; the hierarchy lives in solver.py).

Every back-end solves the same problem, in one layout (DAQP's):

    min_x 1/2 x^T H x + g^T x   s.t.   lo[:n] <= x <= hi[:n]                 (simple bounds)
                                       lo[n:] <= G x <= hi[n:]                (rows: n_eq equalities first,
                                                                               lo = hi there, then n_in ranges)

The regularisation is already inside H; no solver-side regularisation changes the solution (DAQP's proximal
term is switched off, proxsuite's proximal/ALM parameters only affect its iterations).

- "daqp": daqp.Model, set up once per structure and `update()`d every tick; it keeps its working set from the
  previous tick (warm start). Bounds are native simple bounds, G rows two-sided, the first n_eq equalities.
- "proxsuite": proxsuite.proxqp.dense.QP with box constraints, `init` once per structure, `update` every tick.
  Warm start with the previous result is switched on only after the first solve (setting it before the first
  solve after init segfaults in proxsuite 0.8). Its infeasibility threshold is lowered (see settings).
- "qpsolvers:<solver>" (e.g. qpsolvers:proxqp, qpsolvers:daqp): a cold qpsolvers.solve_problem every tick, for
  cross-checks (range rows become G = [C; -C], only the finite sides).
`reset()` forgets the warm start; `solve_from(x0, ...)` is a cold solve started at a feasible point x0 (the
retry path of the solver).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class QPResult:
    x: np.ndarray
    ok: bool
    iterations: int
    status: str


class Backend:
    name = "backend"

    def __init__(self, n: int, n_eq: int, n_in: int, settings):
        self.n, self.n_eq, self.n_in = n, n_eq, n_in
        self.settings = settings

    def reset(self) -> None:
        pass

    def solve(self, H, g, G, lo, hi) -> QPResult:  # pragma: no cover - interface
        raise NotImplementedError

    def solve_from(self, x0, H, g, G, lo, hi) -> QPResult:
        """A cold solve started at x0 (a feasible point: the solution of the level above)."""
        self.reset()
        return self.solve(H, g, G, lo, hi)


class DaqpBackend(Backend):
    name = "daqp"
    EXIT = {1: "optimal", 2: "soft_optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
            -4: "iteration_limit", -5: "nonconvex", -6: "overdetermined_initial", -7: "time_limit"}

    def __init__(self, n, n_eq, n_in, settings):
        import daqp
        super().__init__(n, n_eq, n_in, settings)
        self._daqp = daqp
        self.sense = np.zeros(n + n_eq + n_in, dtype=np.int32)
        self.sense[n:n + n_eq] = 5  # equality
        self.model = None
        self._opts = {"eps_prox": 0.0, "iter_limit": settings.max_iter, "primal_tol": settings.primal_tolerance}

    def reset(self):
        self.model = None

    def _result(self, x, flag, info):
        # only 1 (optimal) and 2 (soft optimal) are solutions; 0.11 also returns undocumented positive flags
        # with violated constraints on degenerate problems. A finite sum means a finite x (one reduction instead
        # of isfinite + all); a sum that overflows (|x| ~ 1e307) is no solution either
        ok = flag in (1, 2) and math.isfinite(np.add.reduce(x))
        return QPResult(x, ok, int(info["iterations"]), self.EXIT.get(flag) or f"exitflag {flag}")

    def solve(self, H, g, G, lo, hi):
        if self.model is None:
            self.model = self._daqp.Model()
            flag, _ = self.model.setup(H, g, G, hi, lo, self.sense)
            self.model.settings = self._opts
            if flag < 0:
                self.model = None
                return QPResult(np.zeros(self.n), False, 0, f"setup:{self.EXIT.get(flag, flag)}")
        else:
            # (daqp 0.11's update() indexes A even when it has no rows: leave it out then)
            self.model.update(H=H, f=g, A=G if len(G) else None, bupper=hi, blower=lo)
        x, _, flag, info = self.model.solve()
        res = self._result(x, flag, info)
        if not res.ok:
            self.model = None  # the next solve starts from scratch
        return res

    def solve_from(self, x0, H, g, G, lo, hi):
        """A cold one-shot solve whose initial working set is read off the feasible point x0 (DAQP's
        primal_start), which gets through heavily degenerate vertices (many saturated bounds plus the
        optimality band) where the warm-started model may report infeasibility."""
        self.model = None
        x, _, flag, info = self._daqp.solve(H, g, G, hi, lo, self.sense, primal_start=x0, **self._opts)
        return self._result(x, flag, info)


class ProxsuiteBackend(Backend):
    name = "proxsuite"
    BIG = 1e20  # proxsuite's bounds must be finite

    def __init__(self, n, n_eq, n_in, settings):
        import proxsuite
        super().__init__(n, n_eq, n_in, settings)
        self._px = proxsuite.proxqp
        self.qp = None
        self.lo = np.zeros(n + n_eq + n_in)
        self.hi = np.zeros(n + n_eq + n_in)

    def reset(self):
        self.qp = None

    def _new(self, initial_guess):
        s, px = self.settings, self._px
        qp = px.dense.QP(self.n, self.n_eq, self.n_in, True)
        qp.settings.eps_abs = s.eps_abs
        qp.settings.eps_rel = 0.0
        # the default infeasibility threshold (1e-4) fires on thin feasible sets such as the optimality bands
        # of the hierarchy (the notes' "spurious infeasible"): detect only true infeasibility
        qp.settings.eps_primal_inf = s.eps_primal_inf
        qp.settings.max_iter = s.max_iter
        qp.settings.verbose = False
        qp.settings.initial_guess = initial_guess
        return qp

    def _args(self, H, g, G, lo, hi):
        np.clip(lo, -self.BIG, self.BIG, out=self.lo)
        np.clip(hi, -self.BIG, self.BIG, out=self.hi)
        n, ne = self.n, self.n_eq
        E, C = G[:ne], G[ne:]
        return (H, g, E if ne else None, self.lo[n:n + ne] if ne else None,
                C if self.n_in else None, self.lo[n + ne:] if self.n_in else None,
                self.hi[n + ne:] if self.n_in else None, self.lo[:n], self.hi[:n])

    def _result(self, qp):
        px = self._px
        info = qp.results.info
        ok = info.status == px.QPSolverOutput.PROXQP_SOLVED and np.isfinite(qp.results.x).all()
        x = qp.results.x.copy() if ok else np.zeros(self.n)
        return QPResult(x, bool(ok), int(info.iter), str(info.status).rsplit(".", 1)[-1])

    def solve(self, H, g, G, lo, hi):
        px = self._px
        args = self._args(H, g, G, lo, hi)
        if self.qp is None:
            self.qp = self._new(px.InitialGuess.NO_INITIAL_GUESS)
            self.qp.init(*args)
            self.qp.solve()
            # only now is the warm start safe (setting it before the first solve segfaults in proxsuite 0.8)
            self.qp.settings.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        else:
            self.qp.update(*args, update_preconditioner=False)
            self.qp.solve()
        res = self._result(self.qp)
        if not res.ok:
            self.reset()
        return res

    def solve_from(self, x0, H, g, G, lo, hi):
        """Cold init, then a solve warm-started at x0 (the next tick starts cold again)."""
        self.reset()
        qp = self._new(self._px.InitialGuess.WARM_START)
        qp.init(*self._args(H, g, G, lo, hi))
        qp.solve(x0, None, None)
        return self._result(qp)


class QpsolversBackend(Backend):
    def __init__(self, n, n_eq, n_in, settings, solver: str):
        import qpsolvers
        super().__init__(n, n_eq, n_in, settings)
        if solver not in qpsolvers.available_solvers:
            raise ValueError(f"qpsolvers has no solver {solver!r}; available: {qpsolvers.available_solvers}")
        self._qps = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"

    def solve(self, H, g, G, lo, hi):
        qps, n, ne = self._qps, self.n, self.n_eq
        Gin, G_, h = G[ne:], None, None
        if self.n_in:
            cl, cu = lo[n + ne:], hi[n + ne:]
            up, dn = np.isfinite(cu), np.isfinite(cl)
            G_ = np.vstack([Gin[up], -Gin[dn]])
            h = np.concatenate([cu[up], -cl[dn]])
        prob = qps.Problem(H, g, G_, h, G[:ne] if ne else None, lo[n:n + ne].copy() if ne else None,
                           lo[:n].copy(), hi[:n].copy())
        kwargs = {}
        if self.solver == "daqp":
            kwargs = {"eps_prox": 0.0}
        elif self.solver == "proxqp":
            # (the one-shot proxsuite.proxqp.dense.solve behind it takes no infeasibility threshold)
            kwargs = {"eps_abs": self.settings.eps_abs, "eps_rel": 0.0}
        sol = qps.solve_problem(prob, solver=self.solver, **kwargs)
        ok = bool(sol.found) and sol.x is not None and np.isfinite(sol.x).all()
        return QPResult(sol.x if ok else np.zeros(n), ok, 0, "optimal" if ok else "failed")


class DaqpHierarchy:
    """A whole stack in one call of DAQP's hierarchical solver (daqp_hiqp), the "daqp" hierarchy of the solver.

    Layout: simple bounds lo[:n] <= x <= hi[:n]; rows A = [E; C; Abar_1; ...; Abar_N] with lo = hi = e on the
    contacts, cl <= C x <= cu, lo = hi = bbar_i on level i's (weighted) task rows; break points after the
    constraints and after every level. DAQP makes each level's rows soft, minimises their slack given the levels
    above, then fixes it (a lexicographic least-squares stack, the cascade's with a zero-width band). Two
    settings keep the cascade's meaning: every soft row gets the same explicit weight (`soft_weights`; DAQP's
    default normalises each row first, which would re-weight a level's tasks by the norms of their Jacobian
    rows), so a level minimises sum_k w_k ||A_k x - b_k||^2 as in the cascade; and H = (mu / rho) I with
    rho = DAQP's soft weight, which is the cascade's regularisation mu ||x||^2 per unit task cost (it also picks
    the minimum-norm x among the optima of the last level); mu is the tick's (the chatter damping included),
    H goes to the update when it changed. The model is set up once per structure and updated
    every tick, from a cold working set. Exit flags 1, 2 (soft optimal: a level is not met
    exactly, the normal case) and 3 (no degrees of freedom left for the lower levels) are solutions."""

    RHO = 1e-6  # DAQP's soft-constraint weight (its rho_soft default), set explicitly on every soft row
    OK = (1, 2, 3)

    def __init__(self, n: int, n_eq: int, n_rows: int, break_points, settings):
        import daqp
        self._daqp = daqp
        self.n, self.m = n, n + n_rows
        self.sense = np.zeros(self.m, dtype=np.int32)
        self.sense[n:n + n_eq] = 5  # the contacts are equalities
        self.break_points = np.asarray(break_points, dtype=np.int32)
        self.H = np.eye(n) * (settings.regularization / self.RHO)
        self._H_diag = np.einsum("ii->i", self.H)
        self._mu = settings.regularization  # the mu that H holds
        self.f = np.zeros(n)
        self.rho = np.full(self.m, self.RHO)
        self._opts = {"iter_limit": settings.max_iter, "primal_tol": settings.primal_tolerance}
        self.model = None

    def reset(self) -> None:
        self.model = None

    def solve(self, A, lo, hi, mu: float) -> QPResult:
        """`mu`: this tick's regularisation (the solver's chatter damping included)."""
        H = None
        if mu != self._mu:
            self._H_diag[:] = mu / self.RHO
            self._mu, H = mu, self.H
        if self.model is None:
            self.model = self._daqp.Model()
            flag, _ = self.model.setup(self.H, self.f, A, hi, lo, self.sense, break_points=self.break_points)
            if flag < 0:
                self.model = None
                return QPResult(np.zeros(self.n), False, 0, f"setup:{DaqpBackend.EXIT.get(flag, flag)}")
            self.model.settings = self._opts
            self.model.soft_weights(rho_l=self.rho, rho_u=self.rho)
        else:  # the sense resets the working set: DAQP's warm start measured no faster on a hierarchy, and
            # a cold start gives every tick the answer of a fresh solve
            self.model.update(H=H, A=A, bupper=hi, blower=lo, sense=self.sense)
        x, _, flag, info = self.model.solve()
        ok = flag in self.OK and np.isfinite(x).all()
        if not ok:
            self.model = None
        status = {3: "no_freedom_left"}.get(flag) or DaqpBackend.EXIT.get(flag, f"exitflag {flag}")
        return QPResult(x, bool(ok), int(info["iterations"]), status)


def make_backend(name: str, n: int, n_eq: int, n_in: int, settings) -> Backend:
    if name == "daqp":
        return DaqpBackend(n, n_eq, n_in, settings)
    if name == "proxsuite":
        return ProxsuiteBackend(n, n_eq, n_in, settings)
    if name.startswith("qpsolvers:"):
        return QpsolversBackend(n, n_eq, n_in, settings, name.split(":", 1)[1])
    raise ValueError(f"unknown back-end {name!r}: daqp, proxsuite or qpsolvers:<solver>")
