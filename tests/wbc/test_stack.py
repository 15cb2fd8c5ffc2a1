"""The stack syntax, the YAML stack (Table I), the model's joint-order mapping, the integrator, no ROS."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import coman_wbc
from coman_wbc import (Cartesian, CoM, Contact, HierarchicalSolver, JointLimits, MinimumEffort, Postural,
                       RobotModel, Stack, SubTask, VelocityLimits, WholeBodyIK, integrate, load_stack)
from conftest import near_home

PKG = Path(coman_wbc.__file__).resolve().parent


def paper_stack(beta: float = 1.0) -> Stack:
    """Table I in the paper's notation."""
    l_wrist = Cartesian("l_wrist", "l_wrist", gain=1.0, orientation_gain=1.0)
    r_wrist = Cartesian("r_wrist", "r_wrist", gain=1.0, orientation_gain=1.0)
    com = CoM("com", gain=1.0)
    swing_foot = Cartesian("swing_foot", "r_sole", gain=1.0, orientation_gain=1.0)
    postural = Postural("postural", gain=1.0, weighting="mass")
    min_effort = MinimumEffort("min_effort", gain=1.0, weights="effort_limits", gradient="analytic")
    contacts = Contact(["l_sole"], gain=1.0)
    joint_limits = JointLimits(gain=1.0)
    velocity_limits = VelocityLimits(alpha=0.5, base_linear=1.0, base_angular=2.0)
    return ((l_wrist + r_wrist + com + swing_foot) / (beta * postural + (1 - beta) * min_effort)
            << contacts << joint_limits << velocity_limits)


def test_paper_syntax_builds_two_levels_with_the_weights():
    stack = paper_stack(beta=0.7)
    assert [[t.name for t in lv.tasks] for lv in stack.levels] == [
        ["l_wrist", "r_wrist", "com", "swing_foot"], ["postural", "min_effort"]]
    assert stack.weight("postural") == pytest.approx(0.7)
    assert stack.weight("min_effort") == pytest.approx(0.3)
    assert stack.weight("com") == 1.0
    assert [c.name for c in stack.constraints] == ["contacts", "joint_limits", "velocity_limits"]
    stack.set_weight("com", 2.0)
    assert stack.weight("com") == 2.0
    a, b = CoM("a"), CoM("b")
    assert (0.5 * a + b).entries[0][1] == 0.5 and (a * 2).entries[0][1] == 2.0
    assert repr(paper_stack()).startswith("(l_wrist + r_wrist + com + swing_foot) / (postural + 0*min_effort)")


def test_syntax_errors_are_explained():
    a, b, c = CoM("a"), CoM("b"), CoM("c")
    with pytest.raises(TypeError, match="parentheses"):
        a + b / c
    with pytest.raises(ValueError, match="twice"):
        (a + b) / a
    with pytest.raises(TypeError, match="constraints"):
        (a / b) << c


def test_yaml_stack_equals_the_python_syntax_stack(model):
    yaml_stack, settings = load_stack()  # config/wbc_stack.yaml
    py_stack = paper_stack(beta=1.0)
    m1, m2 = RobotModel(model.model), RobotModel(model.model)
    yaml_stack.bind(m1)
    py_stack.bind(m2)
    assert yaml_stack.describe() == py_stack.describe()
    assert settings.backend == "daqp"
    # and they compute the same qdot
    rng = np.random.default_rng(20)
    s1, s2 = HierarchicalSolver(yaml_stack, m1, settings), HierarchicalSolver(py_stack, m2, settings)
    for _ in range(3):
        q = near_home(m1, rng, 0.2)
        for stack, m in ((yaml_stack, m1), (py_stack, m2)):
            state = m.update(q)
            stack.task("r_wrist").set_reference(stack.task("r_wrist").pose(state).translation + [0.01, 0, 0])
            stack.task("com").set_reference(state.com)
        np.testing.assert_allclose(s1.solve(m1.update(q), 1e-3), s2.solve(m2.update(q), 1e-3), atol=1e-10)


def test_yaml_posture_beta_and_subtasks():
    stack, _ = load_stack({
        "tasks": {"com": {"type": "com"}, "com_xy": {"type": "subtask", "of": "com", "rows": ["x", "y"]},
                  "post": {"type": "postural", "weighting": "identity"},
                  "arms": {"type": "subtask", "of": "post", "rows": ["RElbj", "LElbj"]},
                  "eff": {"type": "min_effort"}},
        "stack": [["com_xy", {"arms": 0.5}], {"posture_beta": 0.25, "tasks": ["post", "eff"]}],
        "constraints": [{"type": "joint_limits"}, {"type": "velocity_limits", "alpha": [0.4, 1.0]}],
    })
    assert stack.weight("arms") == 0.5 and stack.weight("post") == 0.25 and stack.weight("eff") == 0.75
    stack.bind(RobotModel())
    assert stack.task("arms").dim == 2 and stack.task("com_xy").dim == 2


def test_joint_order_mapping_round_trips(model):
    rng = np.random.default_rng(21)
    joints = rng.uniform(model.description.lower, model.description.upper)
    base = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    q = model.q_from_joints(joints, base=base)
    np.testing.assert_allclose(model.joints_from_q(q), joints)
    assert model.base_pose(q).isApprox(base)
    v = np.zeros(model.nv)
    j = model.description.index(["RElbj"])[0]
    v[model.idx_v[j]] = 1.0
    assert model.joint_velocities(v)[j] == 1.0 and model.joint_velocities(v).sum() == 1.0
    assert model.pin_joint_names[model.idx_v[j] - 6] == "RElbj"
    q2 = model.q_from_joints({"RElbj": -0.5}, out=q)
    assert model.joints_from_q(q2)[j] == -0.5


def test_home_configuration_stands_on_the_floor(model):
    q = model.home_configuration()
    for f in ("l_sole", "r_sole"):
        assert abs(model.frame_placement(q, f).translation[2]) < 1e-9
    np.testing.assert_allclose(model.joints_from_q(q), model.description.home)


def test_integrator_clips_joints_and_moves_the_base_on_se3(model):
    q = model.home_configuration()
    qdot = np.zeros(model.nv)
    qdot[3:6] = [0.0, 0.0, 1.0]   # base yaw rate
    qdot[6:] = 100.0              # far beyond every upper limit in one step
    qn = integrate(model, q, qdot, 0.1)
    np.testing.assert_allclose(qn[7:], model.upper)
    assert np.linalg.norm(qn[3:7]) == pytest.approx(1.0)
    assert pin.log3(model.base_pose(qn).rotation)[2] == pytest.approx(0.1)


def test_the_library_does_not_import_ros():
    sources = [p for p in PKG.rglob("*.py") if p.name != "wbc_node.py"]
    assert sources
    for p in sources:
        text = p.read_text()
        assert "import rclpy" not in text and "from rclpy" not in text, p
    out = subprocess.run([sys.executable, "-c", "import sys, coman_wbc, coman_wbc.solver, coman_wbc.ik;"
                          "print('rclpy' in sys.modules)"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_front_end_api(model):
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model), backend="daqp")
    assert ik.settings.backend == "daqp"
    q0 = ik.q.copy()
    qdot = ik.tick(None, 1e-3)
    assert ik.status.ok and np.allclose(qdot, 0, atol=1e-9) and np.allclose(ik.q, q0, atol=1e-9)
    assert set(ik.errors()) == {"l_wrist", "r_wrist", "com", "swing_foot", "postural", "min_effort"}
    assert ik.joint_positions().shape == (29,) and ik.joint_velocities().shape == (29,)
    ik.set_posture_beta(0.5)
    assert ik.weight("min_effort") == 0.5
    ik.set_contacts(["l_sole", "r_sole"])
    ik.set_active("swing_foot", False)
    ik.tick(None, 1e-3)
    assert ik.status.ok and "swing_foot" not in ik.errors()
    assert [lv.rows for lv in ik.status.levels] == [15, 70]
    with pytest.raises(KeyError):
        ik.set_reference("nope", np.zeros(3))
    with pytest.raises(TypeError):
        WholeBodyIK.from_yaml(model=RobotModel(model.model), no_such_setting=1)


def test_hessian_from_known_gram_matrices_equals_the_rows_product(model):
    """The M-weighted posture and the minimum effort add w M and w I to H directly: same H as Abar^T Abar."""
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    ik.set_posture_beta(0.3)
    ik.tick(near_home(ik.model, np.random.default_rng(22), 0.2), 1e-3, integrate=False)
    lv = ik.solver.levels[1]
    assert lv.gram_rows == []
    mu = ik.settings.regularization
    np.testing.assert_allclose(lv.H - mu * np.eye(ik.model.nv), lv.Abar.T @ lv.Abar, atol=1e-10)


def test_hessian_keeps_the_part_of_constant_tasks_until_a_weight_changes(model):
    """The identity posture's rows (A = I) and their part of H are written once and again only when their
    weight or mu changes: H stays Abar^T Abar + mu I through set_weight and a new regularisation."""
    r_wrist = SubTask(Cartesian("r_wrist", "r_wrist", gain=0.1), ["x", "y", "z"], name="r_wrist")
    post = SubTask(Postural(gain=0.01, weighting="identity"), np.arange(6, model.nv), name="postural")
    stack = Stack([r_wrist + 1e-4 * post]) << Contact(["l_sole", "r_sole"]) << JointLimits() << VelocityLimits()
    ik = WholeBodyIK(stack, RobotModel(model.model))
    ik.set_reference("r_wrist", ik.pose("r_wrist").translation + [0.05, 0.0, 0.02])
    for change in (None, lambda: ik.set_weight(post.name, 0.3), lambda: setattr(ik.settings, "regularization",
                                                                                 1e-3)):
        if change is not None:
            change()
        ik.tick(None, 1e-2)
        assert ik.status.ok
        lv = ik.solver.levels[0]
        mu = ik.settings.regularization
        np.testing.assert_allclose(lv.H, lv.Abar.T @ lv.Abar + mu * np.eye(ik.model.nv), rtol=0, atol=1e-12)
        w = ik.weight(post.name)
        np.testing.assert_allclose(lv.Abar[3:], np.sqrt(w) * np.eye(ik.model.nv)[6:])


def test_swing_foot_changes_side(model):
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    ik.set_contacts(["r_sole"])
    ik.task("swing_foot").set_frame("l_sole")
    ik.reset()
    lift = ik.pose("swing_foot").translation + [0, 0, 0.02]
    ik.set_reference("swing_foot", lift)
    for _ in range(200):
        ik.tick(None, 1e-3)
        assert ik.status.ok
    assert np.linalg.norm(ik.model.frame_placement(ik.q, "l_sole").translation - lift) < 1e-4
    assert ik.model.frame_placement(ik.q, "r_sole").translation[2] < 1e-5
