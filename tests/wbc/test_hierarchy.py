"""The cascade: strict priorities, feasibility of rank-deficient and conflicting levels, bounds (floating base
included) never violated even for targets far out of reach, velocity allocation, failure handling."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from coman_wbc import (Cartesian, CoM, Contact, HierarchicalSolver, JointLimits, LinearConstraint, MinimumEffort,
                       Postural, RobotModel, SolverSettings, Stack, VelocityLimits)
from conftest import near_home

DT = 1e-3


def _pool(rng):
    """Fresh tasks (a stack binds its tasks to one model)."""
    return [
        Cartesian("r_wrist", "r_wrist", gain=rng.uniform(0.01, 1.0)),
        Cartesian("l_wrist", "l_wrist", gain=rng.uniform(0.01, 1.0), orientation_gain=rng.uniform(0.1, 2)),
        Cartesian("r_foot", "r_sole", gain=rng.uniform(0.01, 1.0)),
        Cartesian("r_wrist_torso", "r_wrist", base="torso", gain=rng.uniform(0.01, 1.0))["x", "y", "z"],
        Cartesian("torso", "torso", gain=rng.uniform(0.01, 1.0))["rx", "ry", "rz"],
        CoM(gain=rng.uniform(0.01, 1.0)),
        CoM(name="com_xy", gain=rng.uniform(0.01, 1.0))["x", "y"],
        Postural(weighting="mass", gain=rng.uniform(0.01, 1.0)),
        Postural(name="postural_id", weighting="identity", gain=rng.uniform(0.01, 1.0)),
        MinimumEffort(gain=rng.uniform(0.01, 1.0)),
    ]


def _random_stack(rng, model, alpha=None, far=False):
    tasks = list(rng.permutation(_pool(rng)))[: rng.integers(2, 8)]
    n_levels = int(rng.integers(1, min(4, len(tasks)) + 1))
    cuts = np.sort(rng.choice(np.arange(1, len(tasks)), n_levels - 1, replace=False)) if n_levels > 1 else []
    groups = np.split(np.arange(len(tasks)), cuts)
    levels = []
    for g in groups:
        lv = None
        for i in g:
            term = float(rng.uniform(0.1, 2.0)) * tasks[i]
            lv = term if lv is None else lv + term
        levels.append(lv)
    stack = Stack(levels)
    contacts = [["l_sole", "r_sole"], ["l_sole"], ["r_sole"]][rng.integers(3)]
    if "r_foot" in stack.tasks and "r_sole" in contacts and rng.uniform() < 0.5:
        contacts = ["l_sole"]
    vl = VelocityLimits(alpha=rng.uniform(0.2, 1.0) if alpha is None else alpha,
                        base_linear=rng.uniform(0.2, 2.0), base_angular=rng.uniform(0.5, 3.0))
    stack = stack << Contact(contacts, gain=0.0) << JointLimits() << vl  # unrelated states: no drift anchor
    stack.bind(model)
    state = model.update(near_home(model, rng, 0.3))
    for t in stack.tasks.values():
        base = t.parent if hasattr(t, "parent") else t
        if isinstance(base, Cartesian):
            T = base.pose(state)
            d = rng.normal(0, 2.0 if far else 0.05, 3)
            base.set_reference(pin.SE3(pin.exp3(rng.normal(0, 1.5 if far else 0.2, 3)) @ T.rotation,
                                       T.translation + d))
        elif isinstance(base, CoM):
            base.set_reference(state.com + rng.normal(0, 1.0 if far else 0.03, 3))
        elif isinstance(base, Postural):
            lo, hi = model.lower, model.upper
            base.reference[:] = rng.uniform(lo, hi) if far else np.clip(
                base.reference + rng.normal(0, 0.3, model.n_joints), lo, hi)
    return stack


def _expected_bounds(model, stack, q, dt):
    vl = next(c for c in stack.constraints if isinstance(c, VelocityLimits))
    lb = -vl.vmax.copy()
    ub = vl.vmax.copy()
    lb[6:] = np.maximum(lb[6:], np.minimum((model.lower - q[7:]) / dt, 0))
    ub[6:] = np.minimum(ub[6:], np.maximum((model.upper - q[7:]) / dt, 0))
    return lb, ub


def _band(solver):
    """The half-width of the optimality band used in the last cycle (wider if a level needed the relaxed
    retry, which the status says)."""
    s = solver.settings
    relaxed = any("relaxed" in lv.status for lv in solver.status.levels)
    return s.hierarchy_tolerance * (s.relaxed_band_factor if relaxed else 1.0)


@pytest.mark.parametrize("backend,hierarchy", [("daqp", "cascade"), ("proxsuite", "cascade"), ("daqp", "daqp")])
def test_lower_levels_never_degrade_higher_levels(backend, hierarchy):
    rng = np.random.default_rng(10)
    checked = 0
    for trial in range(25):
        model = RobotModel()
        # (the daqp hierarchy needs the same bounds at every level: alpha 1, else the cascade solves)
        stack = _random_stack(rng, model, alpha=1.0 if hierarchy == "daqp" else None)
        solver = HierarchicalSolver(stack, model, SolverSettings(backend=backend, hierarchy=hierarchy))
        for _ in range(3):
            state = model.update(near_home(model, rng, 0.3))
            solver.solve(state, DT)
            st = solver.status
            assert st.ok, st.message
            for lv in st.levels:
                # the level's own optimum vs what is left after all the levels below
                slack = _band(solver) * np.sqrt(max(lv.rows, 1)) * len(st.levels) + 1e-7 * lv.residual
                assert lv.final_residual <= lv.residual + slack, (trial, lv)
                checked += 1
    assert checked > 50


def test_adding_a_level_keeps_the_residuals_of_a_truncated_stack():
    """Without velocity allocation (alpha = 1, same bounds at every level) the first k levels of a stack give
    the same residuals for those levels whatever is stacked below."""
    rng = np.random.default_rng(11)
    for trial in range(15):
        model = RobotModel()
        full = _random_stack(rng, model, alpha=1.0)
        q = near_home(model, rng, 0.3)
        s_full = HierarchicalSolver(full, model)
        s_full.solve(model.update(q), DT)
        assert s_full.status.ok, s_full.status.message
        for k in range(1, len(full.levels)):
            part = Stack(full.levels[:k], full.constraints)
            s_part = HierarchicalSolver(part, model)
            s_part.solve(model.update(q), DT)
            assert s_part.status.ok, s_part.status.message
            for a, b in zip(s_part.status.levels, s_full.status.levels[:k]):
                slack = _band(s_full) * np.sqrt(a.rows) * len(full.levels) + 1e-7 * a.final_residual
                assert b.final_residual <= a.final_residual + slack, (trial, k, a, b)


@pytest.mark.parametrize("backend,hierarchy", [("daqp", "cascade"), ("proxsuite", "cascade"), ("daqp", "daqp")])
def test_bounds_hold_even_for_targets_far_out_of_reach(backend, hierarchy):
    """The trap where an unconstrained IK commands 134 rad/s against a 5 rad/s limit: never here."""
    rng = np.random.default_rng(12)
    worst = 0.0
    for trial in range(20):
        model = RobotModel()
        stack = _random_stack(rng, model, far=True, alpha=1.0 if hierarchy == "daqp" else None)
        solver = HierarchicalSolver(stack, model, SolverSettings(backend=backend, hierarchy=hierarchy))
        q = near_home(model, rng, 0.3)
        if trial % 4 == 0:  # some joints exactly at or slightly beyond a limit (a measured seed)
            j = rng.choice(model.n_joints, 5, replace=False)
            q[7 + j] = np.where(rng.uniform(size=5) < 0.5, model.lower[j] - 1e-3, model.upper[j] + 1e-3)
        for step in range(30):
            state = model.update(q)
            lb, ub = _expected_bounds(model, stack, q, DT)
            qdot = solver.solve(state, DT)
            assert solver.status.ok, solver.status.message
            worst = max(worst, float(np.max(lb - qdot)), float(np.max(qdot - ub)))
            assert np.all(qdot >= lb - 1e-9) and np.all(qdot <= ub + 1e-9), trial
            qn = pin.integrate(model.model, q, qdot * DT)
            inside = (q[7:] >= model.lower) & (q[7:] <= model.upper)
            assert np.all(qn[7:][inside] >= model.lower[inside] - 1e-9)
            assert np.all(qn[7:][inside] <= model.upper[inside] + 1e-9)
            # outside its range a joint never goes further out
            assert np.all(qn[7:] >= np.minimum(q[7:], model.lower) - 1e-12)
            assert np.all(qn[7:] <= np.maximum(q[7:], model.upper) + 1e-12)
            q = qn
    assert worst <= 1e-9


def test_daqp_hierarchy_matches_the_cascade_level_by_level():
    """DAQP's one-call hierarchy and the cascade of QPs reach the same residual at every level (random stacks
    without velocity allocation), and the one call solved them (no fallback)."""
    rng = np.random.default_rng(14)
    compared = 0
    for trial in range(20):
        model = RobotModel()
        stack = _random_stack(rng, model, alpha=1.0)
        if len(stack.levels) < 2:
            continue  # one level is always one QP (the cascade's)
        one = HierarchicalSolver(stack, model, SolverSettings(hierarchy="daqp"))
        cascade = HierarchicalSolver(stack, model, SolverSettings(hierarchy="cascade"))
        for _ in range(2):
            q = near_home(model, rng, 0.3)
            one.solve(model.update(q), DT)
            cascade.solve(model.update(q), DT)
            assert one.status.ok and cascade.status.ok, (one.status.message, cascade.status.message)
            assert all(lv.status.startswith("hierarchy:") for lv in one.status.levels), one.status.message
            for a, b in zip(one.status.levels, cascade.status.levels):
                tol = _band(cascade) * np.sqrt(max(a.rows, 1)) * len(stack.levels) + 1e-6 * b.final_residual
                # the one call is never worse; the cascade's band and regularisation may cost it a little
                assert a.final_residual <= b.final_residual + tol, (trial, a, b)
                assert b.final_residual <= a.final_residual * (1 + 1e-3) + tol, (trial, a, b)
                compared += 1
                if abs(a.final_residual - b.final_residual) > 1e-8 * (1.0 + b.final_residual):
                    # the cascade's band let this level give up a little for the levels below (or the
                    # lexicographic solve met it more exactly): the levels below may differ legitimately
                    break
    assert compared > 20


def test_daqp_hierarchy_leaves_velocity_allocation_to_the_cascade(model):
    m = RobotModel(model.model)
    fwd, up = Cartesian("fwd", "r_wrist", gain=1.0), Cartesian("up", "r_wrist", gain=1.0)
    solver = HierarchicalSolver(_two_levels(m, fwd["x"], up["z"], alpha=0.5), m, SolverSettings(hierarchy="daqp"))
    solver.solve(m.update(m.home_configuration()), DT)
    assert solver.status.ok and "velocity allocation" in solver.status.message
    assert not any(lv.status.startswith("hierarchy:") for lv in solver.status.levels)


def _two_levels(model, first, second, alpha, contacts=("l_sole", "r_sole")):
    stack = Stack([first, second]) << Contact(contacts) << JointLimits() << VelocityLimits(alpha=alpha)
    return stack.bind(model)


def test_velocity_allocation_leaves_the_lower_level_its_share(model):
    """Level 1 (the wrist forward, far away) saturates at alpha_1 qdot_max; level 2 (the wrist up) still moves
    within the (1 - alpha_1) qdot_max left to it, and more than without allocation."""
    achieved = {}
    for alpha in (1.0, 0.5):
        m = RobotModel(model.model)
        fwd = Cartesian("fwd", "r_wrist", gain=1.0)
        up = Cartesian("up", "r_wrist", gain=1.0)
        stack = _two_levels(m, fwd["x"], up["z"], alpha)
        q = m.home_configuration()
        state = m.update(q)
        T = fwd.pose(state)
        fwd.set_reference(T.translation + [2.0, 0, 0])
        up.set_reference(T.translation + [0, 0, 2.0])
        solver = HierarchicalSolver(stack, m)
        qdot = solver.solve(m.update(q), DT)
        st = solver.status
        assert st.ok
        x1 = solver.levels[0].x
        vmax = stack.constraint("velocity_limits").vmax
        assert np.all(np.abs(x1) <= alpha * vmax + 1e-9)
        assert np.isclose(np.max(np.abs(x1[6:]) / vmax[6:]), alpha)  # level 1 saturated
        assert np.all(np.abs(qdot) <= vmax + 1e-9)
        A_x = fwd.A[0]
        assert abs(A_x @ qdot - A_x @ x1) <= 1.01 * solver.settings.hierarchy_tolerance  # level 1 kept
        achieved[alpha] = (A_x @ x1, up.A[2] @ qdot)
    assert achieved[0.5][1] > 0.05  # m/s upwards with alpha_1 = 0.5
    assert achieved[0.5][1] > 1.5 * achieved[1.0][1]
    assert achieved[0.5][0] < achieved[1.0][0]  # the price: level 1 is slower


@pytest.mark.parametrize("backend,hierarchy", [("daqp", "cascade"), ("proxsuite", "cascade"), ("daqp", "daqp")])
def test_rank_deficient_and_conflicting_levels_do_not_fail(model, backend, hierarchy):
    m = RobotModel(model.model)
    a = Cartesian("a", "r_wrist", gain=1.0)
    a_again = Cartesian("a_again", "r_wrist", gain=1.0)      # the same rows in the next level
    conflict = Cartesian("conflict", "r_wrist", gain=1.0)    # same frame, another target, same level
    foot = Cartesian("foot", "r_sole", gain=1.0)             # a task on a foot in contact
    com, com_xy = CoM(), CoM(name="com2")["x", "y"]
    post = Postural(weighting="mass")
    stack = (Stack([a + conflict + foot, a_again + com, com_xy, post])
             << Contact(["l_sole", "r_sole"]) << Contact(["r_sole"], name="r_again")  # repeated contact rows
             << JointLimits() << VelocityLimits(alpha=0.5)).bind(m)
    q = m.home_configuration()
    state = m.update(q)
    T = a.pose(state)
    a.set_reference(T.translation + [0.3, 0, 0])
    a_again.set_reference(T.translation + [0, 0.3, 0])
    conflict.set_reference(T.translation - [0.3, 0, 0])
    foot.set_reference(foot.pose(state).translation + [0, 0, 0.1])  # conflicts with the contact
    com.set_reference(state.com + [0.2, 0, 0])
    solver = HierarchicalSolver(stack, m, SolverSettings(backend=backend, hierarchy=hierarchy))
    for _ in range(50):
        qdot = solver.solve(m.update(q), DT)
        assert solver.status.ok, solver.status.message
        assert all(lv.ok for lv in solver.status.levels)
        q = pin.integrate(m.model, q, qdot * DT)
    # the conflicting pair of level 1 settles at the compromise (wrist x at the midpoint)
    assert abs(a.pose(m.update(q)).translation[0] - T.translation[0]) < 0.05


def test_infeasible_cycle_returns_zero_and_says_so(model):
    """A generic constraint that excludes qdot = 0 and conflicts with the bounds: level 1 cannot be solved."""
    m = RobotModel(model.model)
    w = Cartesian("w", "r_wrist")
    stack = (w / Postural() << Contact(["l_sole", "r_sole"]) << JointLimits() << VelocityLimits()).bind(m)
    bad = LinearConstraint("bad", np.eye(m.nv)[[10]], lower=[100.0], upper=[200.0])  # 100 rad/s: infeasible
    stack = stack << bad
    solver = HierarchicalSolver(stack, m)
    q = m.home_configuration()
    qdot = solver.solve(m.update(q), DT)
    assert not solver.status.ok and solver.status.zeroed
    assert "level 1" in solver.status.message and np.all(qdot == 0)
    assert solver.status.levels[0].retried


def test_failure_of_a_lower_level_can_keep_the_higher_solution(model):
    m = RobotModel(model.model)
    w = Cartesian("w", "r_wrist")
    stack = (w / Postural() << Contact(["l_sole", "r_sole"]) << JointLimits() << VelocityLimits()).bind(m)
    solver = HierarchicalSolver(stack, m, SolverSettings(on_failure="keep", fallback=None, hierarchy="cascade"))
    q = m.home_configuration()
    state = m.update(q)
    w.set_reference(w.pose(state).translation + [0.05, 0, 0])
    solver.solve(m.update(q), DT)
    from coman_wbc.backends import QPResult
    solver.levels[1].backend.solve = lambda *a: QPResult(np.zeros(m.nv), False, 0, "broken")
    solver.levels[1].backend.solve_from = lambda *a: QPResult(np.zeros(m.nv), False, 0, "broken")
    qdot = solver.solve(m.update(q), DT)
    assert not solver.status.ok and not solver.status.zeroed
    np.testing.assert_allclose(qdot, solver.levels[0].x)
    assert np.linalg.norm(qdot) > 0


def test_unbounded_floating_base_is_refused(model):
    m = RobotModel(model.model)
    stack = (Stack([Cartesian("w", "r_wrist")]) << JointLimits()).bind(m)
    solver = HierarchicalSolver(stack, m)
    with pytest.raises(ValueError, match="unbounded"):
        solver.solve(m.update(m.home_configuration()), DT)


@pytest.mark.parametrize("backend", ["proxsuite", "qpsolvers:daqp", "qpsolvers:proxqp"])
def test_backends_agree(model, backend):
    from coman_wbc import WholeBodyIK
    rng = np.random.default_rng(13)
    ref = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    other = WholeBodyIK.from_yaml(model=RobotModel(model.model), backend=backend)
    ref.set_posture_beta(0.5)
    other.set_posture_beta(0.5)
    for ik in (ref, other):
        T = ik.pose("r_wrist")
        ik.set_reference("r_wrist", T.translation + [0.002, -0.001, 0.001])
        ik.set_reference("com", ik.model.state.com + [0.0005, 0, 0])
    for _ in range(5):
        q = near_home(ref.model, rng, 0.05)
        a = ref.tick(q, DT, integrate=False)
        b = other.tick(q, DT, integrate=False)
        assert ref.status.ok and other.status.ok, other.status.message
        np.testing.assert_allclose(b, a, atol=2e-4 * max(1.0, np.abs(a).max()))
