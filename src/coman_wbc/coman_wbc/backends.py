"""QP back-ends for one level (the solver's back-end side; the hierarchy lives in solver.py).

Every back-end solves the same problem, with the regularisation already inside H (no solver-side
regularisation changes the solution: DAQP's proximal term is switched off, proxsuite's proximal/ALM
parameters only affect its iterations):

    min_x 1/2 x^T H x + g^T x   s.t.   lb <= x <= ub,   E x = e,   cl <= C x <= cu

- "daqp": daqp.Model, set up once per structure and `update()`d every tick; it keeps its working set from the
  previous tick (warm start). Bounds are native simple bounds, C rows are two-sided, E rows are equalities.
- "proxsuite": proxsuite.proxqp.dense.QP with box constraints, `init` once per structure, `update` every tick.
  Warm start with the previous result is switched on only after the first solve (setting it before the first
  solve after init segfaults in proxsuite 0.8).
- "qpsolvers:<solver>" (e.g. qpsolvers:proxqp, qpsolvers:daqp): a cold qpsolvers.solve_problem every tick, for
  cross-checks (C rows become G = [C; -C], only the finite sides).
`reset()` forgets the warm start (the next solve starts cold); `solve_from(x0, ...)` is a cold solve started at
a feasible point (the retry path of the solver).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INF = 1e30  # daqp's infinity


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

    def solve(self, H, g, lb, ub, E, e, C, cl, cu) -> QPResult:  # pragma: no cover - interface
        raise NotImplementedError

    def solve_from(self, x0, H, g, lb, ub, E, e, C, cl, cu) -> QPResult:
        """A cold solve started at x0 (a feasible point: the solution of the level above)."""
        self.reset()
        return self.solve(H, g, lb, ub, E, e, C, cl, cu)


class DaqpBackend(Backend):
    name = "daqp"
    EXIT = {1: "optimal", 2: "soft_optimal", -1: "infeasible", -2: "cycling", -3: "unbounded",
            -4: "iteration_limit", -5: "nonconvex", -6: "overdetermined_initial"}

    def __init__(self, n, n_eq, n_in, settings):
        import daqp
        super().__init__(n, n_eq, n_in, settings)
        self._daqp = daqp
        m = n_eq + n_in
        self.A = np.zeros((m, n))
        self.bu = np.zeros(n + m)
        self.bl = np.zeros(n + m)
        self.sense = np.zeros(n + m, dtype=np.int32)
        self.sense[n:n + n_eq] = 5  # equality
        self.model = None

    def reset(self):
        self.model = None

    def _fill(self, lb, ub, E, e, C, cl, cu):
        n, n_eq = self.n, self.n_eq
        if n_eq:
            self.A[:n_eq] = E
            self.bu[n:n + n_eq] = e
            self.bl[n:n + n_eq] = e
        if self.n_in:
            self.A[n_eq:] = C
            np.clip(cu, -INF, INF, out=self.bu[n + n_eq:])
            np.clip(cl, -INF, INF, out=self.bl[n + n_eq:])
        np.clip(ub, -INF, INF, out=self.bu[:n])
        np.clip(lb, -INF, INF, out=self.bl[:n])

    def solve_from(self, x0, H, g, lb, ub, E, e, C, cl, cu):
        """A cold one-shot solve whose initial working set is read off a feasible point x0 (the solution of
        the level above): DAQP's `primal_start`, which gets through heavily degenerate vertices (many
        saturated bounds plus the optimality band) where the warm-started model may report infeasibility."""
        self._fill(lb, ub, E, e, C, cl, cu)
        s = self.settings
        x, _, flag, info = self._daqp.solve(H, g, self.A, self.bu, self.bl, self.sense, primal_start=x0,
                                            eps_prox=0.0, iter_limit=s.max_iter, primal_tol=s.primal_tolerance)
        self.model = None
        ok = flag in (1, 2) and np.all(np.isfinite(x))
        return QPResult(x, bool(ok), int(info["iterations"]), self.EXIT.get(flag, str(flag)))

    def solve(self, H, g, lb, ub, E, e, C, cl, cu):
        self._fill(lb, ub, E, e, C, cl, cu)
        s = self.settings
        if self.model is None:
            self.model = self._daqp.Model()
            flag, _ = self.model.setup(H, g, self.A, self.bu, self.bl, self.sense)
            self.model.settings = {"eps_prox": 0.0, "iter_limit": s.max_iter, "primal_tol": s.primal_tolerance}
            if flag < 0:
                self.model = None
                return QPResult(np.zeros(self.n), False, 0, f"setup:{self.EXIT.get(flag, flag)}")
        else:
            # (daqp 0.11's update() indexes A even when it has no rows: leave it out then)
            self.model.update(H=H, f=g, A=self.A if len(self.A) else None, bupper=self.bu, blower=self.bl)
        x, _, flag, info = self.model.solve()
        ok = flag in (1, 2) and np.all(np.isfinite(x))
        if not ok:
            self.model = None  # next solve starts from scratch
        return QPResult(x, bool(ok), int(info["iterations"]), self.EXIT.get(flag, str(flag)))


class ProxsuiteBackend(Backend):
    name = "proxsuite"

    def __init__(self, n, n_eq, n_in, settings):
        import proxsuite
        super().__init__(n, n_eq, n_in, settings)
        self._px = proxsuite.proxqp
        self.qp = None
        self.E = np.zeros((n_eq, n))
        self.e = np.zeros(n_eq)
        self.C = np.zeros((n_in, n))
        self.cl = np.zeros(n_in)
        self.cu = np.zeros(n_in)
        self.lb = np.zeros(n)
        self.ub = np.zeros(n)
        self._solved_once = False

    def reset(self):
        self.qp = None
        self._solved_once = False

    def _copy(self, lb, ub, E, e, C, cl, cu):
        big = 1e20
        np.clip(lb, -big, big, out=self.lb)
        np.clip(ub, -big, big, out=self.ub)
        if self.n_eq:
            self.E[:] = E
            self.e[:] = e
        if self.n_in:
            self.C[:] = C
            np.clip(cl, -big, big, out=self.cl)
            np.clip(cu, -big, big, out=self.cu)

    def _args(self, H, g):
        return (H, g, self.E if self.n_eq else None, self.e if self.n_eq else None,
                self.C if self.n_in else None, self.cl if self.n_in else None, self.cu if self.n_in else None,
                self.lb, self.ub)

    def solve(self, H, g, lb, ub, E, e, C, cl, cu):
        px, s = self._px, self.settings
        self._copy(lb, ub, E, e, C, cl, cu)
        args = self._args(H, g)
        if self.qp is None:
            qp = px.dense.QP(self.n, self.n_eq, self.n_in, True)
            qp.settings.eps_abs = s.eps_abs
            qp.settings.eps_rel = 0.0
            # the default infeasibility threshold (1e-4) fires on thin feasible sets such as the optimality
            # bands of the hierarchy (the 'spurious infeasible' of the notes): detect only true infeasibility
            qp.settings.eps_primal_inf = s.eps_primal_inf
            qp.settings.max_iter = s.max_iter
            qp.settings.verbose = False
            qp.settings.initial_guess = px.InitialGuess.NO_INITIAL_GUESS
            qp.init(*args)
            self.qp = qp
        else:
            self.qp.update(*args, update_preconditioner=False)
        self.qp.solve()
        if not self._solved_once:  # only now is warm start safe (proxsuite 0.8 segfaults otherwise)
            self.qp.settings.initial_guess = px.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._solved_once = True
        info = self.qp.results.info
        ok = info.status == px.QPSolverOutput.PROXQP_SOLVED and np.all(np.isfinite(self.qp.results.x))
        status = str(info.status).rsplit(".", 1)[-1]
        x = self.qp.results.x
        if not ok:
            self.reset()
            x = np.zeros(self.n)
        return QPResult(x, bool(ok), int(info.iter), status)

    def solve_from(self, x0, H, g, lb, ub, E, e, C, cl, cu):
        """Cold init, then a solve warm-started at x0."""
        self.reset()
        px = self._px
        qp = px.dense.QP(self.n, self.n_eq, self.n_in, True)
        s = self.settings
        qp.settings.eps_abs, qp.settings.eps_rel = s.eps_abs, 0.0
        qp.settings.eps_primal_inf = s.eps_primal_inf
        qp.settings.max_iter = s.max_iter
        qp.settings.initial_guess = px.InitialGuess.WARM_START
        self._copy(lb, ub, E, e, C, cl, cu)
        qp.init(*self._args(H, g))
        qp.solve(x0, None, None)
        info = qp.results.info
        ok = info.status == px.QPSolverOutput.PROXQP_SOLVED and np.all(np.isfinite(qp.results.x))
        return QPResult(qp.results.x.copy() if ok else np.zeros(self.n), bool(ok), int(info.iter),
                        str(info.status).rsplit(".", 1)[-1])


class QpsolversBackend(Backend):
    def __init__(self, n, n_eq, n_in, settings, solver: str):
        import qpsolvers
        super().__init__(n, n_eq, n_in, settings)
        if solver not in qpsolvers.available_solvers:
            raise ValueError(f"qpsolvers has no solver {solver!r}; available: {qpsolvers.available_solvers}")
        self._qps = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"

    def solve(self, H, g, lb, ub, E, e, C, cl, cu):
        qps = self._qps
        G = h = None
        if self.n_in:
            up, lo = np.isfinite(cu), np.isfinite(cl)
            G = np.vstack([C[up], -C[lo]])
            h = np.concatenate([cu[up], -cl[lo]])
        prob = qps.Problem(H, g, G, h, E if self.n_eq else None, e if self.n_eq else None, lb.copy(), ub.copy())
        kwargs = {}
        if self.solver == "daqp":
            kwargs = {"eps_prox": 0.0}
        elif self.solver == "proxqp":
            kwargs = {"eps_abs": self.settings.eps_abs, "eps_rel": 0.0}
        sol = qps.solve_problem(prob, solver=self.solver, **kwargs)
        ok = bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x))
        return QPResult(sol.x if ok else np.zeros(self.n), ok, int(getattr(sol, "iterations", 0) or 0),
                        "optimal" if ok else "failed")


def make_backend(name: str, n: int, n_eq: int, n_in: int, settings) -> Backend:
    if name == "daqp":
        return DaqpBackend(n, n_eq, n_in, settings)
    if name == "proxsuite":
        return ProxsuiteBackend(n, n_eq, n_in, settings)
    if name.startswith("qpsolvers:"):
        return QpsolversBackend(n, n_eq, n_in, settings, name.split(":", 1)[1])
    raise ValueError(f"unknown back-end {name!r}: daqp, proxsuite or qpsolvers:<solver>")


BACKENDS = ("daqp", "proxsuite", "qpsolvers:<solver>")
