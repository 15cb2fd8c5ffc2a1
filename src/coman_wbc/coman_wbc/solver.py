"""The hierarchical solver (the paper's eq. 2-16 with the constraints): by default the whole stack in one DAQP
hierarchical call (`hierarchy="daqp"`), and the paper's cascade of QPs, one per level, each built once and
warm-started, for the cycles that call cannot take (see coman_wbc/__init__.py) or with `hierarchy="cascade"`.
The cascade, as the paper states it:

Level i (0-based) with active tasks k, weights w_k, solves

    qdot_i* = argmin  sum_k w_k ||A_k qdot - b_k||^2 + mu ||qdot||^2
              s.t.    lb_i <= qdot <= ub_i                          (joint limits, velocity limits alpha_i, base)
                      E qdot = e                                    (contacts, every level)
                      cl <= C qdot <= cu                            (generic rows, every level)
                      |Abar_j qdot - Abar_j qdot_j*| <= tol   j < i (optimality of the levels above)

with Abar_j = [sqrt(w_k) A_k]_k the level's weighted rows. The last equality constraint of the paper,
A_j qdot = A_j qdot_j*, is relaxed into a band of half-width `hierarchy_tolerance` (in the units of
sqrt(w) b: m/s or rad/s for a unit weight), so stacked rank-deficient or conflicting rows never make a level
infeasible: qdot_j* itself satisfies every constraint of level i (its bounds are looser, alpha_i >= alpha_j),
hence lies strictly inside the band. Rows with zero weight are zero in Abar and constrain nothing.
mu (`regularization`) is absolute, in (rad/s)^-2 per unit task cost: the same for every back-end, since it is in
H and the back-ends add nothing (DAQP's proximal term off).
Chatter damping (Levenberg-Marquardt's rule, raise the damping after a step that the next one undoes): when two
consecutive solutions turn back (cos(qdot_k, qdot_k-1) < -0.5, both faster than 0.1 rad/s), every level's mu gets
`chatter_damping` more, doubled at each further reversal up to `chatter_damping_max`; it decays with the time
constant `chatter_damping_decay_s` while the solutions do not turn back. At the IK's rate a smooth motion never
turns back within one tick; a target out of reach does: measured on the paper's stack (dt 4 ms, r_wrist targets
2-4 mm beyond reach) and on OpenSoT's L2-L4, q_d flipped by the full velocity limit every tick, forever (a
period-2 cycle through the singular posture at the edge of the workspace, in the level holding the target and,
through its near-singular directions that its band does not hold, in the levels below). With it q_d comes to
rest near the target's best reach (< 1 mrad per tick in the test, against 16 mrad); reachable targets and tracking are untouched (nothing
turns back). The decay alone would cycle: once the damping is below the edge of stability the period-2 mode grows
again, and a reversal of qdot itself is caught only at 0.4-0.6 mrad per tick (measured: a burst every 1.3 s).
So a growing period-2 oscillation of the change of qdot (CHATTER_GROWTH_TICKS ticks in a row) also raises the
damping, 1.5x per tick, long before qdot turns back (measured on the paper's stack at 4 ms: q_d then moves at
most 0.06 mrad per tick, against bursts of 0.6). The tick's extra damping is `status.damping`; it ends
once decayed to 1 % of `chatter_damping`.
While it is on, the cascade solves every cycle: DAQP's one-call hierarchy damps far less for the same mu on H
(measured on an out-of-reach L4: mu = 0.1 on H left q_d flipping by 16 mrad per tick, the cascade 0.8 mrad). Bounds and contacts contain qdot = 0 by
construction (see constraints), so every level is feasible in exact arithmetic. Solvers still fail on heavily
degenerate levels (a saturated level above leaves a vertex with ~nv active bounds plus the band rows:
measured with DAQP, "infeasible" or exit flag 4 with a violated solution, and proxsuite, "primal infeasible").
Every result is verified (bounds, contacts, bands within `check_tolerance`); a failed level is retried cold
from the solution of the levels above (a feasible point, DAQP's primal_start), then with the `fallback`
back-end (daqp) from there, then once with the band widened `relaxed_band_factor` times. If it still fails,
with `on_failure="keep"` (default) the level keeps the solution of the levels above (it satisfies every
constraint and every higher priority; in the degenerate case it is the answer up to the band) and the cascade
goes on; with `"zero"`, or when level 1 fails, the cycle returns qdot = 0. The status says which.
The final qdot is checked against the last level's bounds and the contacts and clipped into the bounds.
A level below a level holding a full-rank task of positive weight (postural, minimum effort: A has rank nv)
is not solved (status "determined"): qdot is already fixed up to the band.

No allocation per tick where avoidable: every level's Abar, bbar, H, g, bounds and constraint rows are
preallocated per structure (the set of active tasks and the row counts of the constraints) and the QPs are
re-created only when that structure changes. Per tick the cost is mostly numpy's per-call overhead on these
small arrays (about a microsecond each), so the tick makes as few calls as it can: views are made once, and
the common path's copies are written `a[...] = b` (np.copyto runs numpy's Python-level dispatcher first: ~40 %
more per call).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import structure
from .backends import DaqpHierarchy, make_backend
from .constraints.base import BoundConstraint, EqualityConstraint, InequalityConstraint
from .stack import Stack
from .tasks.base import Task

_task_gram = Task.gram
# (rad/s)^2: only solutions faster than 0.1 rad/s (norm over the joints) count as turning back; slower reversals
# are a closed loop settling (seen at 1e-4 rad/s: the node's 10 cm reach damped to a stop 8 mm short), while the
# chatter this is for runs at the velocity limits (4 rad/s)
CHATTER_MIN_SPEED2 = 1e-2
CHATTER_OFF = 1e-2  # the chatter damping ends when it has decayed to this fraction of chatter_damping
# A growing period-2 oscillation: the change of qdot from one tick to the next turns back (cos < -0.5) and is at
# least as large as the change before, CHATTER_GROWTH_TICKS ticks in a row, above 1e-3 rad/s. That is the
# instability the damping cures, caught while it is still small: the decaying damping crosses the edge of
# stability and the mode grows by a few percent per tick (measured on the paper's stack at 4 ms: from 1e-3
# to 0.5 mrad per tick in about 1 s, before a reversal of qdot itself). A smooth motion, a settling loop (its
# oscillation shrinks) or a kink in the velocity (one turn of its change) never makes such a run.
CHATTER_GROWTH_MIN_SPEED2 = 1e-6
CHATTER_GROWTH_TICKS = 6
CHATTER_GROWTH_RAISE = 1.5  # the damping's factor at each further tick of such a run


@dataclass
class SolverSettings:
    backend: str = "daqp"               # "daqp" | "proxsuite" | "qpsolvers:<solver>"
    regularization: float = 1e-6        # mu, (rad/s)^-2 (per unit of weighted task cost)
    chatter_damping: float = 1e-4       # mu added when the solution turns back (module doc); 0: off
    chatter_damping_max: float = 1.0    # at most this much (doubled at each further reversal)
    chatter_damping_decay_s: float = 1.0  # time constant of its decay while the solution does not turn back
    hierarchy_tolerance: float = 1e-5   # half-width of the optimality band, task units (m/s, rad/s)
    max_iter: int = 1000
    primal_tolerance: float = 1e-9      # daqp primal feasibility tolerance
    eps_abs: float = 1e-9               # proxsuite absolute tolerance
    eps_primal_inf: float = 1e-12       # proxsuite primal infeasibility threshold (default 1e-4 is spurious)
    check_tolerance: float = 1e-6       # accepted violation of bounds, contacts, bands (rad/s, m/s)
    relaxed_band_factor: float = 100.0  # last retry of a failed level: band widened this many times
    hierarchy: str = "daqp"             # "cascade": one QP per level (any back-end) | "daqp": the whole stack in
                                        # one DAQP hierarchical call (the cascade when levels' bounds differ)
    fallback: str | None = "daqp"       # back-end of the last retry of a failed level (None: no fallback)
    on_failure: str = "keep"            # "keep": a failed lower level keeps the solution of the levels above
                                        # and the cascade goes on | "zero": the cycle returns qdot = 0

    def __post_init__(self):
        if not (self.regularization >= 0.0 and 0.0 <= self.chatter_damping <= self.chatter_damping_max
                and self.chatter_damping_decay_s > 0.0):
            raise ValueError("solver settings: need regularization >= 0, 0 <= chatter_damping <= "
                             "chatter_damping_max and chatter_damping_decay_s > 0")


@dataclass
class LevelStatus:
    index: int
    tasks: tuple
    rows: int
    ok: bool = True
    status: str = "skipped"
    iterations: int = 0
    time: float = 0.0
    residual: float = 0.0         # ||Abar_i qdot_i* - bbar_i|| at its own solve
    final_residual: float = 0.0   # ||Abar_i qdot - bbar_i|| for the qdot returned
    retried: bool = False


@dataclass
class CycleStatus:
    ok: bool = True
    message: str = ""
    levels: list = field(default_factory=list)
    t_model: float = 0.0
    t_assembly: float = 0.0     # rows, bounds and the QPs' data (the cascade's H, g per level included)
    t_qp: float = 0.0           # the QP solves alone
    t_assembly_qp: float = 0.0  # (the cascade's part of t_assembly, measured inside the level loop)
    t_total: float = 0.0
    zeroed: bool = False
    damping: float = 0.0        # the chatter damping added to mu this tick


class _Frames:
    """The frames of several contact constraints, as one anchor for a postural task."""

    def __init__(self, constraints):
        self.constraints = constraints
        self.name = "+".join(c.name for c in constraints)

    @property
    def frames(self):
        return tuple(dict.fromkeys(f for c in self.constraints for f in c.frames))


def _norm(v) -> float:
    return math.sqrt(np.dot(v, v))


def _clip(x, lower, upper, out):
    """np.clip(x, lower, upper, out=out) without its Python wrappers (which cost more than the two calls)."""
    np.maximum(x, lower, out=out)
    np.minimum(out, upper, out=out)


class _Level:
    """Preallocated data of one level for one structure, in the back-ends' layout:
    G = [E; C_generic; C_band] (rows), lo = [lb; e; cl], hi = [ub; e; cu]; lb, ub, E, C, ... are views.
    The first level has no band rows: its G, lo, hi are given (`rows_lo_hi`, the prefixes of the solver's
    stacked arrays, which the constraints fill), so nothing is copied for it."""

    def __init__(self, index, entries, nv, n_eq, n_gen, n_band, settings, Abar, bbar, rows_lo_hi=None):
        self.index = index
        self.entries = entries  # [(task, entry)] entry = [task, weight] of the Stack (weight read each tick)
        self.names = tuple(t.name for t, _ in entries)
        self.slices = []
        r = 0
        for t, _ in entries:
            self.slices.append(slice(r, r + t.dim))
            r += t.dim
        self.m = r
        self.Abar, self.bbar = Abar, bbar  # views into the solver's stacked rows (the "daqp" hierarchy's layout)
        self.full_rank_entries = [entry for t, entry in entries if t.full_rank]
        self.H = np.zeros((nv, nv))
        self.H_diag = np.einsum("ii->i", self.H)  # a view: the regularisation is added in place
        self.g = np.zeros(nv)
        self.n_eq = n_eq
        self.n_in = n_gen + n_band
        rows = n_eq + self.n_in
        self.shares_rows = rows_lo_hi is not None
        if self.shares_rows:
            self.G, self.lo, self.hi = rows_lo_hi
        else:
            self.G = np.zeros((rows, nv))
            self.lo = np.zeros(nv + rows)
            self.hi = np.zeros(nv + rows)
        self.lb, self.ub = self.lo[:nv], self.hi[:nv]
        self.band = slice(n_eq + n_gen, rows)            # rows of G
        self.band_b = slice(nv + n_eq + n_gen, nv + rows)  # entries of lo / hi
        self._y = np.zeros(nv + rows)  # [x; G x]
        self._y_x, self._y_rows = self._y[:nv], self._y[nv:]
        self._t = np.zeros(2 * (nv + rows))  # [lo - y; y - hi]
        self._below, self._above = self._t[:nv + rows], self._t[nv + rows:]
        self.x = np.zeros(nv)
        self.c = np.zeros(r)  # Abar x*
        self.res = None  # this level's residual Abar x - bbar: a view the solver sets (its stacked residuals)
        self._Abar_rows = [Abar[sl] for sl in self.slices]  # each task's rows (views)
        self._bbar_rows = [bbar[sl] for sl in self.slices]
        # tasks whose A never changes (identity posture, minimum effort): their rows of Abar are written again
        # only when their weight changes, and H keeps their part (with mu I) from one tick to the next
        self._constant = [t.constant_A for t, _ in entries]
        self._A_weights = [None] * len(entries)  # the weight each task's rows of Abar were written with
        self._varying = []  # row slices of the other tasks, consecutive ones merged
        for sl, constant in zip(self.slices, self._constant):
            if constant:
                continue
            if self._varying and self._varying[-1].stop == sl.start:
                self._varying[-1] = slice(self._varying[-1].start, sl.stop)
            else:
                self._varying.append(sl)
        self._H_constant = np.zeros((nv, nv)) if any(self._constant) else None
        self._H_constant_mu = None  # the mu _H_constant was made with (None: to be made)
        self.backend = None  # created at the first cascade solve (never, if the "daqp" hierarchy solves the stack)
        self.fallback = None
        # H = Abar^T Abar, but from A^T A directly for the tasks that know it (the M-weighted posture: M; the
        # minimum effort: I), when that saves rows: gram_rows are then the slices of the other tasks
        known = [t.gram is not None and type(t).gram is not _task_gram for t, _ in entries]
        self.gram_rows = None
        if any(known) and sum(t.dim for (t, _), k in zip(entries, known) if k) > nv:
            self.gram_rows = [sl for sl, k in zip(self.slices, known) if not k]

    def weighted_rows(self) -> None:
        """Abar = [sqrt(w_k) A_k], bbar = [sqrt(w_k) b_k] from the tasks' A, b (the weights are read every
        tick: set_weight changes them at run time)."""
        for k, ((t, entry), A_k, b_k) in enumerate(zip(self.entries, self._Abar_rows, self._bbar_rows)):
            w = entry[1]
            write_A = not self._constant[k] or self._A_weights[k] != w
            if write_A and self._constant[k]:
                self._A_weights[k] = w
                self._H_constant_mu = None
            if w == 1.0:
                if write_A:
                    A_k[...] = t.A
                b_k[...] = t.b
            else:
                sw = math.sqrt(w)
                if write_A:
                    np.multiply(t.A, sw, out=A_k)
                np.multiply(t.b, sw, out=b_k)

    def hessian(self, mu: float) -> None:
        """H = Abar^T Abar + mu I (after weighted_rows): the rows of the tasks whose A changes every tick, plus
        the part of the others and mu I, remade only when one of their weights or mu changed (mu includes the
        chatter damping: remade every tick while that decays)."""
        if self._H_constant is None:
            np.dot(self.Abar.T, self.Abar, out=self.H)
            self.H_diag += mu
            return
        if self._H_constant_mu != mu:
            Hc = self._H_constant
            Hc.fill(0.0)
            for sl, constant in zip(self.slices, self._constant):
                if constant:
                    Hc += self.Abar[sl].T @ self.Abar[sl]
            Hc[np.diag_indices_from(Hc)] += mu
            self._H_constant_mu = mu
        if self._varying:
            rows = self.Abar[self._varying[0]]
            np.dot(rows.T, rows, out=self.H)
            for sl in self._varying[1:]:
                self.H += self.Abar[sl].T @ self.Abar[sl]
            self.H += self._H_constant
        else:
            np.copyto(self.H, self._H_constant)

    def violation(self, x) -> float:
        """Largest violation of the bounds, contacts, generic rows and bands at x (nan if x is not finite)."""
        self._y_x[...] = x
        np.dot(self.G, x, out=self._y_rows)
        np.subtract(self.lo, self._y, out=self._below)
        np.subtract(self._y, self.hi, out=self._above)
        v = float(np.maximum.reduce(self._t))  # (propagates nan)
        return math.nan if math.isnan(v) else max(v, 0.0)


class HierarchicalSolver:
    def __init__(self, stack: Stack, model, settings: SolverSettings | None = None):
        self.stack = stack.bind(model)
        self.model = model
        self.settings = settings or SolverSettings()
        if self.settings.on_failure not in ("zero", "keep"):
            raise ValueError("on_failure is 'zero' or 'keep'")
        if self.settings.hierarchy not in ("cascade", "daqp"):
            raise ValueError("hierarchy is 'cascade' or 'daqp'")
        self.nv = model.nv
        cs = self.stack.constraints
        self.bounds_static = [c for c in cs if isinstance(c, BoundConstraint) and not c.level_dependent]
        self.bounds_level = [c for c in cs if isinstance(c, BoundConstraint) and c.level_dependent]
        self.equalities = [c for c in cs if isinstance(c, EqualityConstraint)]
        self.inequalities = [c for c in cs if isinstance(c, InequalityConstraint)]
        # postural tasks anchored to "contacts" follow the stack's contact constraint(s)
        for t in self.stack.tasks.values():
            if getattr(t, "anchors", None) == "contacts":
                contacts = [c for c in self.equalities if hasattr(c, "frames")]
                if len(contacts) == 1:
                    t.anchors = contacts[0]
                elif len(contacts) > 1:
                    t.anchors = _Frames(contacts)
        self._signature = None
        self._revision = -1
        self.qdot = np.zeros(self.nv)
        self._qdot_before = np.zeros(self.nv)  # the solution before self.qdot (the chatter test)
        self._speed2_before = 0.0  # its squared norm (last tick's ||qdot||^2: not computed twice)
        self._change = np.zeros(self.nv)  # qdot - qdot_before (the growth test)
        self._change_before = np.zeros(self.nv)
        self._change2_before = 0.0
        self._growing_ticks = 0
        self.damping = 0.0  # the chatter damping, added to mu
        self.status = CycleStatus()
        self.rebuilds = 0
        self.levels: list[_Level] = []

    # ------------------------------------------------------------------ structure
    def _current_signature(self):
        return (tuple(tuple((t.name, t.dim) for t in lv.tasks if t.active) for lv in self.stack.levels),
                tuple(c.rows for c in self.equalities), tuple(c.rows for c in self.inequalities))

    def _build(self, sig):
        nv, s = self.nv, self.settings
        n_eq = self.n_eq = sum(sig[1])
        n_gen = self.n_gen = sum(sig[2])
        entries = [[(t, e) for t, e in zip(lv.tasks, lv.entries) if t.active] for lv in self.stack.levels]
        sizes = [sum(t.dim for t, _ in es) for es in entries]
        # every row of the stack in one array, the "daqp" hierarchy's layout: rows [E; C_generic; Abar_1; ...],
        # lo = [lb; e; cl; bbar_1; ...], hi = [ub; e; cu; bbar_1; ...]; E, C, e, cl, cu and each level's Abar,
        # bbar are views of it, filled in place by the constraints and the assembly
        rows = n_eq + n_gen + sum(sizes)
        self.A_all = np.zeros((rows, nv))
        self.lo_all = np.zeros(nv + rows)
        self.hi_all = np.zeros(nv + rows)
        self.E, self.Cg = self.A_all[:n_eq], self.A_all[n_eq:n_eq + n_gen]
        self.e = self.lo_all[nv:nv + n_eq]
        self.lg, self.ug = self.lo_all[nv + n_eq:nv + n_eq + n_gen], self.hi_all[nv + n_eq:nv + n_eq + n_gen]
        self.e_hi = self.hi_all[nv:nv + n_eq]  # = e (contacts are lo = hi rows)
        self._tasks_lo = self.lo_all[nv + n_eq + n_gen:]
        self._tasks_hi = self.hi_all[nv + n_eq + n_gen:]
        self._check = np.zeros(nv)
        self._static_bounds = (np.zeros(nv), np.zeros(nv))  # the level-independent bounds of the tick
        self._check_rows = np.zeros(n_eq + n_gen)
        # every constraint's rows, as views (made once per structure: the constraints may cache views of them)
        self._equality_rows, self._inequality_rows = [], []
        r = 0
        for c, k in zip(self.equalities, sig[1]):
            self._equality_rows.append((c, self.E[r:r + k], self.e[r:r + k]))
            r += k
        r = 0
        for c, k in zip(self.inequalities, sig[2]):
            self._inequality_rows.append((c, self.Cg[r:r + k], self.lg[r:r + k], self.ug[r:r + k]))
            r += k
        self._active_tasks = [t for es in entries for t, _ in es]
        self.levels = []
        n_band, r = 0, n_eq + n_gen
        break_points = [nv + r]
        first_rows = (self.A_all[:r], self.lo_all[:nv + r], self.hi_all[:nv + r])
        for i, (es, m) in enumerate(zip(entries, sizes)):
            level = _Level(i, es, nv, n_eq, n_gen, n_band, s, self.A_all[r:r + m], self.lo_all[nv + r:nv + r + m],
                           first_rows if i == 0 else None)
            self.levels.append(level)
            n_band += m
            r += m
            if m:
                break_points.append(nv + r)
        # the levels' residuals, as views of one array (rows as in A_all's task part)
        self._A_tasks = self.A_all[n_eq + n_gen:]
        self._res_all = np.zeros(sum(sizes))
        r = 0
        for level in self.levels:
            level.res = self._res_all[r:r + level.m]
            r += level.m
        # one level is one QP: the cascade's (H = Abar^T Abar + mu I, warm-started) is faster than a hierarchy
        # of one level of soft rows (measured: 25 against 60 us on L1)
        self.daqp_hierarchy = (DaqpHierarchy(nv, n_eq, rows, break_points, s)
                               if s.hierarchy == "daqp" and len(break_points) > 2 else None)
        self._signature = sig
        self._bounds_checked = False
        self.rebuilds += 1

    def reset(self):
        """Forget the warm starts and the past solutions (the next cycle starts cold, undamped)."""
        self.damping = 0.0
        self.qdot[:] = 0.0
        self._qdot_before[:] = 0.0
        self._speed2_before = 0.0
        self._change_before[:] = 0.0
        self._change2_before = 0.0
        self._growing_ticks = 0
        for lv in self.levels:
            if lv.backend is not None:
                lv.backend.reset()
        if getattr(self, "daqp_hierarchy", None) is not None:
            self.daqp_hierarchy.reset()

    # ------------------------------------------------------------------ one level, with its retries
    def _accept(self, lv, res) -> bool:
        if res.ok and not lv.violation(res.x) <= self.settings.check_tolerance:
            res.ok = False
            res.status += ":violates_constraints"
        return res.ok

    def _solve_level(self, lv, x_above, st):
        """Warm solve; on failure: cold from the solution of the levels above (feasible), then the fallback
        back-end from there, then once more with the optimality band widened `relaxed_band_factor` times."""
        s = self.settings
        args = (lv.H, lv.g, lv.G, lv.lo, lv.hi)
        res = lv.backend.solve(*args)
        if self._accept(lv, res):
            return res
        st.retried = True
        trail = [res.status]
        res = lv.backend.solve_from(x_above, *args)
        if self._accept(lv, res):
            res.status = "->".join(trail + [res.status])
            return res
        trail.append(res.status)
        if s.fallback and s.fallback != s.backend:
            if lv.fallback is None:
                lv.fallback = make_backend(s.fallback, self.nv, self.n_eq, lv.n_in, s)
            res = lv.fallback.solve_from(x_above, *args)
            if self._accept(lv, res):
                res.status = "->".join(trail + [f"{s.fallback}:{res.status}"])
                return res
            trail.append(f"{s.fallback}:{res.status}")
        if s.relaxed_band_factor > 1.0 and lv.band.stop > lv.band.start:
            widen = (s.relaxed_band_factor - 1.0) * s.hierarchy_tolerance
            lv.lo[lv.band_b] -= widen
            lv.hi[lv.band_b] += widen
            solver = lv.fallback if lv.fallback is not None else lv.backend
            res = solver.solve_from(x_above, *args)
            if self._accept(lv, res):
                res.status = "->".join(trail + [f"relaxed:{res.status}"])
                return res
            trail.append(f"relaxed:{res.status}")
        res.status = "->".join(trail)
        res.ok = False
        return res

    # ------------------------------------------------------------------ one cycle
    def solve(self, state, dt: float) -> np.ndarray:
        """qdot (pinocchio v order) for the tick's state; the status of the cycle is in `self.status`."""
        t0 = time.perf_counter()
        if self._revision != structure.revision:  # something changed somewhere: compare the structure
            self._revision = structure.revision
            sig = self._current_signature()
            if sig != self._signature:
                self._build(sig)
        levels = self.levels
        status = CycleStatus()
        self._assemble_rows(state, dt)
        self._update_damping(dt)
        status.damping = self.damping
        t1 = time.perf_counter()
        status.t_assembly = t1 - t0
        x = self.qdot  # solution so far (qdot = 0 before any level)
        x.fill(0.0)
        statuses = None
        self._verified = False
        if self.daqp_hierarchy is not None and self.damping > 0.0:
            # DAQP's hierarchy damps far less than the cascade for the same mu on H (measured: mu = 0.1 left
            # the out-of-reach L4 flipping at the velocity limits, 16 mrad per tick; the cascade 0.8 mrad)
            status.message = "chatter damping: cascade"
        elif self.daqp_hierarchy is not None:
            statuses = self._solve_daqp_hierarchy(x, status)
        one_call = statuses is not None  # (no per-level optimum of its own: residual = final residual)
        if statuses is None:
            statuses = self._solve_cascade(state, x, status)
        t2 = time.perf_counter()
        status.t_qp = t2 - t1 - status.t_assembly_qp
        status.t_assembly += status.t_assembly_qp
        # the result: checked against the last level's bounds, the contacts and the generic rows, and clipped
        # into those bounds (the solvers meet them to their primal tolerance), unless the last level's own
        # solve was verified and clipped at this x already
        last = levels[-1] if levels else None
        if levels and not status.zeroed and not self._verified:
            viol = self._violation(x, last.lb, last.ub)
            if not viol <= self.settings.check_tolerance:
                status.ok = False
                status.zeroed = True
                status.message = f"solution violates bounds/contacts by {viol:.3g}; qdot = 0"
                x.fill(0.0)
            else:
                _clip(x, last.lb, last.ub, out=x)
        if levels:  # every level's residual at x in one product (their res, Abar, bbar are views of these)
            np.dot(self._A_tasks, x, out=self._res_all)
            self._res_all -= self._tasks_lo
        for lv, st in zip(levels, statuses):
            if lv.m:
                st.final_residual = _norm(lv.res)
                # the last level's own solve is this x when the cascade verified it (its residual was left
                # for here)
                if one_call or st.status in ("determined", "skipped", "not_solved") or (
                        lv is last and self._verified):
                    st.residual = st.final_residual
        status.levels = statuses
        status.t_total = time.perf_counter() - t0
        self.status = status
        return x

    def _assemble_rows(self, state, dt) -> None:
        """Every level's weighted rows and bounds, the contacts and the generic rows (what both hierarchies
        need); the cascade's per-level H, g come later, for the levels it solves."""
        levels, n_levels = self.levels, len(self.levels)
        for t in self._active_tasks:
            t.update(state, dt)
        for c, E, e in self._equality_rows:
            c.update(state, dt, E, e)
        self.e_hi[...] = self.e
        for c, C, lower, upper in self._inequality_rows:
            c.update(state, dt, C, lower, upper)
        if levels:
            # the level-independent bounds once, then the first level's own; the other levels' are made only
            # when the cascade solves them (the one-call hierarchy uses the first level's: it runs only when
            # every level has the same bounds)
            static_lb, static_ub = self._static_bounds
            static_lb.fill(-np.inf)
            static_ub.fill(np.inf)
            for c in self.bounds_static:
                c.apply(state, dt, 0, n_levels, static_lb, static_ub)
            self._bounds_of = (state, dt)
            self._levels_bounded = 0
            self._level_bounds(1)
        for lv in levels:
            lv.weighted_rows()
        if levels and not self._bounds_checked:
            self._level_bounds(n_levels)
            bad = np.flatnonzero(~(np.isfinite(levels[-1].lb) & np.isfinite(levels[-1].ub)))
            if len(bad):
                raise ValueError(f"variables {bad.tolist()} of qdot are unbounded: add JointLimits and "
                                 "VelocityLimits (which also bounds the floating base) to the stack")
            self._bounds_checked = True

    def _level_bounds(self, n: int) -> None:
        """This tick's bounds of the first n levels (the level-independent ones and each level's own)."""
        state, dt = self._bounds_of
        static_lb, static_ub = self._static_bounds
        n_levels = len(self.levels)
        for lv in self.levels[self._levels_bounded:n]:
            np.copyto(lv.lb, static_lb)
            np.copyto(lv.ub, static_ub)
            for c in self.bounds_level:
                c.apply(state, dt, lv.index, n_levels, lv.lb, lv.ub)
        self._levels_bounded = max(self._levels_bounded, n)

    def _violation(self, x, lb, ub) -> float:
        """Largest violation at x of the bounds [lb, ub], the contacts and the generic rows (nan if x is not
        finite)."""
        t = self._check
        np.subtract(lb, x, out=t)
        viol = t.max()
        np.subtract(x, ub, out=t)
        viol = max(viol, t.max(), 0.0)
        n_eq, n_gen = self.n_eq, self.n_gen
        if n_eq + n_gen:
            y = self._check_rows
            np.dot(self.A_all[:n_eq + n_gen], x, out=y)
            if n_eq:
                y[:n_eq] -= self.e
                viol = max(viol, -y[:n_eq].min(), y[:n_eq].max())
            if n_gen:
                viol = max(viol, (self.lg - y[n_eq:]).max(), (y[n_eq:] - self.ug).max())
        return viol if np.isfinite(x).all() else math.nan

    def _update_damping(self, dt: float) -> None:
        """The chatter damping of this tick, from the last two solutions (module doc)."""
        s = self.settings
        last, before = self.qdot, self._qdot_before
        n_last, n_before = float(np.dot(last, last)), self._speed2_before
        turned_back = (n_last > CHATTER_MIN_SPEED2 and n_before > CHATTER_MIN_SPEED2
                       and float(np.dot(last, before)) < -0.5 * math.sqrt(n_last * n_before))
        change, change_before = self._change, self._change_before
        np.subtract(last, before, out=change)
        c2, c2_before = float(np.dot(change, change)), self._change2_before
        growing = (c2_before > CHATTER_GROWTH_MIN_SPEED2 and c2 >= c2_before
                   and float(np.dot(change, change_before)) < -0.5 * math.sqrt(c2 * c2_before))
        self._growing_ticks = self._growing_ticks + 1 if growing else 0
        self._change, self._change_before = change_before, change  # (this change is the next tick's before)
        self._change2_before = c2
        if turned_back and s.chatter_damping > 0.0:
            self.damping = min(max(2.0 * self.damping, s.chatter_damping), s.chatter_damping_max)
        elif self._growing_ticks >= CHATTER_GROWTH_TICKS and s.chatter_damping > 0.0:
            self.damping = min(max(CHATTER_GROWTH_RAISE * self.damping, s.chatter_damping),
                               s.chatter_damping_max)
        elif self.damping > 0.0:
            self.damping *= math.exp(-dt / s.chatter_damping_decay_s)
            if self.damping < CHATTER_OFF * s.chatter_damping:
                self.damping = 0.0  # (and the one-call hierarchy is back)
        before[...] = last
        self._speed2_before = n_last

    # ------------------------------------------------------------------ the "daqp" hierarchy: one call
    def _solve_daqp_hierarchy(self, x, status):
        """The whole stack in one DAQP call when every level has the same bounds (no velocity allocation);
        None when the cascade must solve this cycle (allocation, or DAQP's answer failed its check)."""
        levels = self.levels
        first = levels[0]
        if not all(c.same_for_all_levels(len(levels)) for c in self.bounds_level):
            status.message = "daqp hierarchy: the levels have different bounds (velocity allocation); cascade"
            return None
        # (lo_all, hi_all begin with the first level's bounds and the contacts: see _build)
        np.copyto(self._tasks_hi, self._tasks_lo)
        ts = time.perf_counter()
        res = self.daqp_hierarchy.solve(self.A_all, self.lo_all, self.hi_all,
                                        self.settings.regularization + self.damping)
        elapsed = time.perf_counter() - ts
        viol = self._violation(res.x, first.lb, first.ub) if res.ok else math.nan
        if not (res.ok and viol <= self.settings.check_tolerance):
            self.daqp_hierarchy.reset()
            status.message = f"daqp hierarchy: {res.status}, violation {viol:.3g}; solved by the cascade"
            return None
        _clip(res.x, first.lb, first.ub, out=x)  # (within check_tolerance of them: DAQP's primal tolerance)
        self._verified = True  # against the bounds of every level, the contacts and the generic rows
        statuses = []
        label = f"hierarchy:{res.status}"
        for lv in levels:
            st = LevelStatus(lv.index, lv.names, lv.m, status=label)
            if lv.index == 0:
                st.iterations, st.time = res.iterations, elapsed
            statuses.append(st)
            np.copyto(lv.x, x)
        return statuses

    # ------------------------------------------------------------------ the cascade: one QP per level
    def _assemble_level_qp(self, lv, state) -> None:
        """H, g of a level and its copy of the contacts and generic rows (the back-ends' one-level layout)."""
        nv, n_eq, n_gen = self.nv, self.n_eq, self.n_gen
        if lv.gram_rows is None:
            lv.hessian(self.settings.regularization + self.damping)
        else:  # tasks whose A^T A is known (M, I) add it directly; the others through their rows
            lv.H.fill(0.0)
            for t, entry in lv.entries:
                G = t.gram(state)
                if G is not None:
                    lv.H += entry[1] * G
            for sl in lv.gram_rows:
                lv.H += lv.Abar[sl].T @ lv.Abar[sl]
            lv.H_diag += self.settings.regularization + self.damping
        np.dot(lv.Abar.T, lv.bbar, out=lv.g)
        np.negative(lv.g, out=lv.g)
        if n_eq and not lv.shares_rows:
            lv.G[:n_eq] = self.E
            lv.lo[nv:nv + n_eq] = self.e
            lv.hi[nv:nv + n_eq] = self.e
        if n_gen and not lv.shares_rows:
            lv.G[n_eq:n_eq + n_gen] = self.Cg
            lv.lo[nv + n_eq:nv + n_eq + n_gen] = self.lg
            lv.hi[nv + n_eq:nv + n_eq + n_gen] = self.ug
        if lv.backend is None:
            lv.backend = make_backend(self.settings.backend, nv, n_eq, lv.n_in, self.settings)

    def _solve_cascade(self, state, x, status):
        self._level_bounds(len(self.levels))
        s = self.settings
        tol = s.hierarchy_tolerance
        solved = []      # levels whose optimality the levels below keep
        failed = None
        aborted = determined = False
        statuses = []
        last = self.levels[-1]
        for lv in self.levels:
            st = LevelStatus(lv.index, lv.names, lv.m)
            statuses.append(st)
            if lv.m == 0 or determined or aborted:
                st.status = "not_solved" if aborted else ("determined" if lv.m else "skipped")
                st.ok = not aborted
                if not aborted:
                    np.copyto(lv.x, x)
                continue
            ta = time.perf_counter()
            self._assemble_level_qp(lv, state)
            # optimality bands of the levels above
            r, rb = lv.band.start, lv.band_b.start
            for up in solved:
                lv.G[r:r + up.m] = up.Abar
                np.subtract(up.c, tol, out=lv.lo[rb:rb + up.m])
                np.add(up.c, tol, out=lv.hi[rb:rb + up.m])
                r += up.m
                rb += up.m
            ts = time.perf_counter()
            status.t_assembly_qp += ts - ta
            res = self._solve_level(lv, x, st)
            st.time = time.perf_counter() - ts
            st.iterations, st.status, st.ok = res.iterations, res.status, res.ok
            if res.ok and lv is last:  # the result, clipped into its bounds (met to the solver's tolerance)
                _clip(res.x, lv.lb, lv.ub, out=x)
            elif res.ok:
                np.copyto(x, res.x)
            elif s.on_failure == "keep" and solved:
                # keep the solution of the levels above: feasible, and its band rows stay consistent below
                failed = failed or lv
            else:
                failed, aborted = lv, True
                continue
            lv.x[...] = x
            # x is verified against this level's bounds; the final check is needed only if a level below
            # changes nothing (determined, failed and kept) and has other bounds
            self._verified = lv is last and res.ok
            if self._verified:  # its residual is its final residual, computed with the result
                continue
            np.dot(lv.Abar, x, out=lv.c)
            np.subtract(lv.c, lv.bbar, out=lv.res)
            st.residual = _norm(lv.res)
            solved.append(lv)
            # a level with a full-rank task (posture, minimum effort) of positive weight fixes qdot: the
            # levels below could only move inside the optimality band, so they are not solved
            determined = any(entry[1] > 0.0 for entry in lv.full_rank_entries)
        if failed is not None:
            status.ok = False
            what = f"level {failed.index + 1} ({'+'.join(failed.names)}) failed: {statuses[failed.index].status}"
            if aborted or s.on_failure == "zero":
                if self._verified:  # the last level's residual at its own solve, before x is dropped
                    np.dot(last.Abar, x, out=last.res)
                    last.res -= last.bbar
                    statuses[-1].residual = _norm(last.res)
                    self._verified = False
                x[:] = 0.0
                status.zeroed = True
                status.message = what + "; qdot = 0"
            else:
                status.message = what + "; it kept the solution of the levels above"
        return statuses
