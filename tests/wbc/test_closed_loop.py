"""Kinematic closed loops: q_d integrated open loop with the feet as contact constraints."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from coman_wbc import RobotModel, WholeBodyIK

DT = 1e-3


def _limits_ok(ik):
    m = ik.model
    return np.all(ik.q[7:] >= m.lower - 1e-12) and np.all(ik.q[7:] <= m.upper + 1e-12)


def test_right_wrist_reaches_10cm_with_feet_fixed_and_limits_respected(model):
    """Table I (gains 1.0, alpha_1 = 0.5) in double support: the right wrist 10 cm forward."""
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    ik.set_contacts(["l_sole", "r_sole"])
    ik.set_active("swing_foot", False)
    ik.reset()
    m = ik.model
    feet0 = [m.frame_placement(ik.q, f) for f in ("l_sole", "r_sole")]
    target = ik.pose("r_wrist").translation + [0.10, 0.0, 0.0]
    ik.set_reference("r_wrist", target)
    vmax = ik.stack.constraint("velocity_limits").vmax
    for k in range(600):
        qdot = ik.tick(None, DT)
        assert ik.status.ok, ik.status.message
        assert np.all(np.abs(qdot) <= vmax + 1e-9)
        assert _limits_ok(ik)
    err = np.linalg.norm(m.frame_placement(ik.q, "r_wrist").translation - target)
    assert err < 2e-3
    for f, T0 in zip(("l_sole", "r_sole"), feet0):
        assert np.linalg.norm(pin.log6(T0.actInv(m.frame_placement(ik.q, f))).vector) < 1e-4
    # the rest of level 1 held as well
    assert np.linalg.norm(ik.task("l_wrist").error) < 1e-4 and np.linalg.norm(ik.task("com").error) < 1e-4


def test_reach_with_a_low_gain_converges_smoothly(model):
    """lambda = 0.01 per tick (10 1/s at 1 kHz): no saturation, the error decays monotonically."""
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    ik.set_contacts(["l_sole", "r_sole"])
    ik.set_active("swing_foot", False)
    for name in ("l_wrist", "r_wrist", "com", "postural", "min_effort"):
        ik.set_gain(name, 0.01)
    ik.reset()
    target = ik.pose("r_wrist").translation + [0.10, 0.0, 0.0]
    ik.set_reference("r_wrist", target)
    errs = []
    for k in range(700):
        ik.tick(None, DT)
        assert ik.status.ok and _limits_ok(ik)
        errs.append(np.linalg.norm(ik.task("r_wrist").error))
    assert errs[-1] < 2e-3
    assert np.all(np.diff(errs[::20]) < 0)


def test_posture_beta_switch_lowers_the_gravity_torques(model):
    """The paper's switch of the last level from pure posture (beta = 1) to a mix with the minimum effort:
    the joint gravity torques go down while level 1 (wrists, CoM, swing foot) keeps holding."""
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))  # Table I as is (left foot anchored)
    m = ik.model

    def tau_g():
        return float(np.linalg.norm(m.gravity(ik.q)[6:]))

    for k in range(300):
        ik.tick(None, DT)
        assert ik.status.ok
    tau_posture, effort_posture = tau_g(), ik.task("min_effort").effort
    ik.set_posture_beta(0.5)
    for k in range(1000):
        ik.tick(None, DT)
        assert ik.status.ok and _limits_ok(ik)
    assert tau_g() < 0.93 * tau_posture  # measured 6.60 -> 5.85 N m
    assert ik.task("min_effort").effort < 0.85 * effort_posture  # measured -19 %
    for name in ("l_wrist", "r_wrist", "com", "swing_foot"):
        assert np.linalg.norm(ik.task(name).error) < 1e-4, name
