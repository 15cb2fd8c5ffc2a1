"""Kinematic closed loops: q_d integrated open loop with the feet as contact constraints."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from coman_wbc import RobotModel, WholeBodyIK
from coman_wbc.ramp import LinearRamp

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


def _beta_switch(model, ramp_s: float, dt: float, seconds: float = 1.6):
    """posture_beta 1 -> 0.5 as wbc_node applies it (coman_wbc.ramp over ramp_s; 0: a step), at ticks of dt:
    the largest level-1 position error [m], the largest joint step [rad] and the final ||tau_g|| [N m]."""
    ik = WholeBodyIK.from_yaml(model=RobotModel(model.model))
    for k in range(300):
        ik.tick(None, 0.004)
    beta = LinearRamp(1.0)
    beta.set_target(0.5, 0.0, ramp_s)
    worst_error = worst_step = 0.0
    for k in range(round(seconds / dt)):
        ik.set_posture_beta(beta.at(k * dt))
        q_before = ik.q[7:].copy()
        ik.tick(None, dt)
        assert ik.status.ok and _limits_ok(ik)
        worst_step = max(worst_step, float(np.abs(ik.q[7:] - q_before).max()))
        worst_error = max(worst_error, max(float(np.linalg.norm(ik.task(n).error[:3]))
                                           for n in ("l_wrist", "r_wrist", "com")))
    return worst_error, worst_step, float(np.linalg.norm(ik.model.gravity(ik.q)[6:]))


def test_a_ramped_beta_switch_holds_level_1_a_hundred_times_closer_than_a_step(model):
    """wbc_node's posture_beta_ramp_s (docs/wbc.md): a step of the last level's weights runs the joints at their
    velocity limit, and the first-order IK leaves a second-order error in the tasks above (measured 0.021 mm at
    4 ms ticks, 0.037 mm at 8 ms); over 0.5 s the joints move ~10x slower and level 1 holds within 0.0006 mm,
    for the same gravity torques at the end."""
    step_error, step_step, step_tau = _beta_switch(model, 0.0, 0.004)
    for dt in (0.004, 0.008):  # the IK's period, and a late tick's span
        error, step, tau = _beta_switch(model, 0.5, dt)
        assert error < 2e-6 and step < 0.25 * step_step, (dt, error, step, step_step)
        assert abs(tau - step_tau) < 0.01 * step_tau, (tau, step_tau)
    assert step_error > 1e-5  # (what the ramp is for: the step's error is real, not the test's resolution)


def test_linear_ramp_moves_from_where_it_is_and_a_zero_span_steps():
    ramp = LinearRamp(1.0)
    assert not ramp.moving and ramp.at(5.0) == 1.0
    ramp.set_target(0.5, 2.0, 0.5)
    assert ramp.moving and ramp.at(2.0) == 1.0 and ramp.at(2.25) == 0.75
    ramp.set_target(1.0, 2.25, 1.0)  # a new target mid-ramp: from 0.75, not from the old start
    assert ramp.at(2.75) == 0.875 and ramp.at(10.0) == 1.0 and not ramp.moving
    ramp.set_target(0.2, 10.0, 0.0)
    assert ramp.value == 0.2 and not ramp.moving
    # a standby mirrors the changes without ticking: a change mid-ramp starts from the ramp's value at its time
    mirror = LinearRamp(1.0)
    mirror.set_target(0.8, 0.0, 0.5)
    mirror.set_target(1.0, 0.25, 0.5)  # (no `at` between)
    assert mirror.at(0.25) == 0.9 and mirror.at(0.5) == 0.95 and mirror.at(0.75) == 1.0
