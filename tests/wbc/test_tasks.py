"""Every task's A against finite differences of the model; b and errors with the paper's sign."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from coman_wbc import Cartesian, CoM, Contact, MinimumEffort, Postural, RobotModel
from conftest import random_configuration

EPS = 1e-6


def _bound(model, *tasks):
    """Tasks bound to a fresh RobotModel sharing the pinocchio model (so requirements do not leak)."""
    m = RobotModel(model.model)
    for t in tasks:
        t.bind(m)
    return m


def _fd_pose(m, frame, base, q, dv):
    """Central differences of (position, orientation) of `frame` (relative to `base`) along dv."""
    def pose(qq):
        data = m.model.createData()
        pin.framesForwardKinematics(m.model, data, qq)
        oMa = data.oMf[m.frame_id(frame)]
        if base is None:
            return oMa.copy()
        return data.oMf[m.frame_id(base)].actInv(oMa)
    qp = pin.integrate(m.model, q, EPS * dv)
    qm = pin.integrate(m.model, q, -EPS * dv)
    Tp, Tm = pose(qp), pose(qm)
    lin = (Tp.translation - Tm.translation) / (2 * EPS)
    ang = pin.log3(Tp.rotation @ Tm.rotation.T) / (2 * EPS)
    return np.r_[lin, ang]


@pytest.mark.parametrize("frame,base", [("r_wrist", None), ("l_sole", None), ("r_wrist", "torso"),
                                        ("l_wrist", "r_sole")])
def test_cartesian_jacobian_matches_finite_differences(model, frame, base):
    rng = np.random.default_rng(1)
    task = Cartesian("t", frame, base=base)
    m = _bound(model, task)
    for _ in range(5):
        q = random_configuration(m, rng)
        state = m.update(q)
        task.update(state, 1e-3)
        for _ in range(3):
            dv = rng.standard_normal(m.nv)
            np.testing.assert_allclose(task.A @ dv, _fd_pose(m, frame, base, q, dv), atol=1e-6, rtol=1e-6)


def test_cartesian_error_and_b_sign(model):
    task = Cartesian("t", "r_wrist", gain=0.5, orientation_gain=2.0)
    m = _bound(model, task)
    q = m.home_configuration()
    state = m.update(q)
    T = state.placement(task.fid).copy()
    ref = pin.SE3(pin.exp3(np.array([0.0, 0.0, 0.1])) @ T.rotation, T.translation + [0.02, 0, 0])
    task.set_reference(ref, velocity=np.r_[0.1, 0, 0, 0, 0, 0])
    dt = 0.01
    task.update(state, dt)
    # e = x - x_ref: position -0.02 in x, orientation log3(R R_ref^T) = -0.1 about z
    np.testing.assert_allclose(task.error, [-0.02, 0, 0, 0, 0, -0.1], atol=1e-12)
    np.testing.assert_allclose(task.b, [0.1 + 0.5 * 0.02 / dt, 0, 0, 0, 0, 2.0 * 0.5 * 0.1 / dt], atol=1e-9)


def test_com_jacobian_matches_finite_differences(model):
    rng = np.random.default_rng(2)
    task = CoM()
    m = _bound(model, task)
    for _ in range(5):
        q = random_configuration(m, rng)
        state = m.update(q)
        task.update(state, 1e-3)
        np.testing.assert_allclose(state.com, pin.centerOfMass(m.model, m.model.createData(), q), atol=1e-12)
        dv = rng.standard_normal(m.nv)
        cp = pin.centerOfMass(m.model, m.model.createData(), pin.integrate(m.model, q, EPS * dv))
        cm = pin.centerOfMass(m.model, m.model.createData(), pin.integrate(m.model, q, -EPS * dv))
        np.testing.assert_allclose(task.A @ dv, (cp - cm) / (2 * EPS), atol=1e-7)


def test_subtask_selects_rows(model):
    com = CoM(gain=0.3)
    xy = com["x", "y"]
    m = _bound(model, xy)
    q = m.home_configuration()
    state = m.update(q)
    com.set_reference(state.com + [0.01, -0.02, 0.03])
    xy.update(state, 1e-3)
    assert xy.name == "com[x,y]" and xy.dim == 2
    np.testing.assert_array_equal(xy.A, state.J_com[:2])
    np.testing.assert_allclose(xy.error, [-0.01, 0.02])
    assert com[:2].dim == 2 and com[[2]].dim == 1
    with pytest.raises(KeyError):
        com["rx"]


def test_position_rows_of_a_cartesian_task_skip_nothing_they_need(model):
    """A SubTask of the position rows lets its parent skip the rotation error: its A, b and error are still
    the full task's first three rows."""
    full = Cartesian("full", "r_wrist", gain=0.4, orientation_gain=0.5)
    part = Cartesian("part", "r_wrist", gain=0.4, orientation_gain=0.5)
    position, position_of_full = part["x", "y", "z"], full["x", "y", "z"]
    m = _bound(model, full, position, position_of_full)
    state = m.update(random_configuration(m, np.random.default_rng(5)))
    target = pin.SE3(pin.exp3(np.array([0.1, -0.2, 0.3])), np.array([0.3, -0.2, 0.6]))
    full.set_reference(target, velocity=np.arange(6.0))
    part.set_reference(target, velocity=np.arange(6.0))
    full.update(state, 1e-3)
    position.update(state, 1e-3)
    np.testing.assert_array_equal(position.A, full.A[:3])
    np.testing.assert_array_equal(position.b, full.b[:3])
    np.testing.assert_array_equal(position.error, full.error[:3])
    # a task stacked whole and through its position rows too: the rows update leaves its orientation rows
    b, error = full.b.copy(), full.error.copy()
    position_of_full.update(state, 1e-3)
    np.testing.assert_array_equal(full.b, b)
    np.testing.assert_array_equal(full.error, error)


def test_unregistered_frames_are_refused(model):
    m = RobotModel(model.model)
    state = m.update(m.home_configuration())
    with pytest.raises(KeyError, match="not registered"):
        state.placement(m.frame_id("r_wrist"))
    with pytest.raises(KeyError, match="not registered"):
        state.jacobian(m.frame_id("r_wrist"))


def test_contact_correction_is_capped_per_tick(model):
    """The drift correction of every foot is capped per 3-vector at max_step / dt; below the caps it is
    -(gain/dt) [p - p_c; log3(R R_c^T)]."""
    m = RobotModel(model.model)
    contact = Contact(["l_sole", "r_sole"]).bind(m)
    q = m.home_configuration()
    m.update(q)
    E, e = np.zeros((12, m.nv)), np.zeros(12)
    contact.update(m.state, 1e-2, E, e)  # anchors the feet where they are
    np.testing.assert_array_equal(e, 0.0)
    for shift, capped in ((1e-4, False), (5e-3, True)):
        q1 = q.copy()
        q1[0] += shift  # the base (and both feet) moved along x
        state = m.update(q1)
        contact.update(state, 1e-2, E, e)
        lin = e.reshape(4, 3)[0::2]
        expected = np.linalg.norm(lin, axis=1) if not capped else contact.max_linear_step / 1e-2
        np.testing.assert_allclose(np.linalg.norm(lin, axis=1), expected)
        np.testing.assert_allclose(lin[:, 0], -min(shift, contact.max_linear_step) / 1e-2, rtol=1e-9)
        np.testing.assert_allclose(E[:6], state.jacobian(m.frame_id("l_sole")))


def test_postural_mass_weighting_is_kinetic_energy(model):
    rng = np.random.default_rng(3)
    task = Postural(weighting="mass", gain=0.2)
    m = _bound(model, task)
    q = random_configuration(m, rng)
    state = m.update(q)
    dt = 0.002
    task.update(state, dt)
    M = pin.crba(m.model, m.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(task.A.T @ task.A, M, atol=1e-10)   # A = L^T with M = L L^T
    np.testing.assert_allclose(state.M, M, atol=1e-12)
    v = np.zeros(m.nv)
    v[6:] = -(0.2 / dt) * (q[7:] - m.home_joints)
    x = rng.standard_normal(m.nv)
    np.testing.assert_allclose(np.sum((task.A @ x - task.b) ** 2), (x - v) @ M @ (x - v), rtol=1e-9)
    # joints are selectable by name
    sub = task["RElbj", "LElbj"]
    sub.bind(m)
    assert sub.dim == 2


def test_postural_identity_and_reference_in_project_order(model):
    task = Postural(weighting="identity", gain=1.0)
    m = _bound(model, task)
    ref = np.array(m.description.home)
    ref[m.description.index(["RElbj"])[0]] = -1.0
    task.set_reference(ref)
    q = m.home_configuration()
    state = m.update(q)
    task.update(state, 1.0)
    i = 6 + m.pin_joint_names.index("RElbj")
    np.testing.assert_allclose(task.error[i], m.description.home[m.description.index(["RElbj"])[0]] + 1.0)
    np.testing.assert_array_equal(task.A, np.eye(m.nv))
    assert np.count_nonzero(task.b) == 1


@pytest.mark.parametrize("weights", ["effort_limits", "identity"])
def test_min_effort_analytic_gradient_equals_two_point_estimate(model, weights):
    rng = np.random.default_rng(4)
    analytic = MinimumEffort(weights=weights, gradient="analytic")
    numerical = MinimumEffort(name="num", weights=weights, gradient="numerical", step=1e-6)
    m = _bound(model, analytic, numerical)
    for _ in range(3):
        q = random_configuration(m, rng)
        state = m.update(q)
        analytic.update(state, 1e-3)
        numerical.update(state, 1e-3)
        scale = np.abs(analytic.error).max()
        np.testing.assert_allclose(numerical.error, analytic.error, atol=1e-6 * scale + 1e-9)
        np.testing.assert_allclose(analytic.b, -analytic.error / 1e-3)
        g = pin.computeGeneralizedGravity(m.model, m.model.createData(), q)
        assert analytic.effort == pytest.approx(g[6:] @ (analytic.W[6:] * g[6:]))
        assert np.all(analytic.W[:6] == 0) and np.all(analytic.error[:3] == 0)


def test_min_effort_step_descends_the_effort(model):
    rng = np.random.default_rng(5)
    task = MinimumEffort()
    m = _bound(model, task)
    q = random_configuration(m, rng)
    state = m.update(q)
    task.update(state, 1.0)
    f0 = task.effort
    q1 = pin.integrate(m.model, q, 1e-3 * task.b / np.linalg.norm(task.b))
    g1 = pin.computeGeneralizedGravity(m.model, m.model.createData(), q1)
    assert task.effort_of(g1) < f0


def test_anchored_posture_velocity_keeps_the_feet(model):
    """With anchors, the posture's desired velocity v is contact-consistent: J_foot v = 0."""
    rng = np.random.default_rng(6)
    for frames in (["l_sole"], ["l_sole", "r_sole"]):
        task = Postural(weighting="mass", gain=0.1, anchors=frames)
        m = _bound(model, task)
        m.require(frames=frames)
        q = random_configuration(m, rng)
        state = m.update(q)
        task.reference[:] = rng.uniform(m.lower, m.upper)
        task.update(state, 1e-3)
        v = task._v
        J = np.vstack([state.jacobian(m.frame_id(f)) for f in frames])
        if len(frames) == 1:
            np.testing.assert_allclose(J @ v, 0, atol=1e-8 * np.abs(v).max())
        else:  # least squares: the base velocity is the best compromise, J_b^T (J v) = 0
            np.testing.assert_allclose(J[:, :6].T @ (J @ v), 0, atol=1e-8 * np.abs(v).max())
        np.testing.assert_allclose(task.A.T @ task.A, state.M, atol=1e-10)
