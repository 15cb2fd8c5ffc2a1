"""The impedance library without DDS: law, setpoint hold, stance, contact-consistent gravity, gain stability,
and COMAN standing in the MuJoCo simulation under the library's torques with one step of delay."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from coman_description import LIMBS, load_description
from coman_description.quaternion import quat_multiply
from coman_impedance.controller import LimbImpedance
from coman_impedance.gains import check_gains, gain_ranges, spectral_radius
from coman_impedance.gravity import FEET, ContactConsistentGravity
from coman_impedance.law import ImpedanceLaw
from coman_impedance.setpoint import STAMP_TOLERANCE_S, SetpointHold
from coman_impedance.stance import FOOT_FT_SENSORS, StanceDetector

DESC = load_description()
CONFIG = Path(__file__).resolve().parents[1] / "config" / "impedance.yaml"
LEFT, RIGHT = FEET.index("left"), FEET.index("right")


def config_gains():
    params = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    return params["stiffness"], params["damping"]


@pytest.fixture(scope="module")
def gravity():
    return ContactConsistentGravity()


# ---- the law ------------------------------------------------------------------------------------------------
def test_law_is_stiffness_damping_and_gravity_saturated_without_allocating():
    law = ImpedanceLaw([100.0, 200.0, 50.0], [1.0, 2.0, 0.5], [50.0, 50.0, 5.0])
    q, qdot = np.array([0.1, -0.2, 0.0]), np.array([1.0, 0.0, -2.0])
    q_desired, qdot_desired = np.array([0.2, -0.2, 1.0]), np.zeros(3)
    tau_gravity = np.array([3.0, -4.0, 0.0])
    tau = law.compute(q, qdot, q_desired, qdot_desired, tau_gravity)
    expected = [100 * 0.1 - 1.0 * 1.0 + 3.0, 0.0 - 0.0 - 4.0, min(50 * 1.0 + 0.5 * 2.0, 5.0)]
    np.testing.assert_allclose(tau, expected)
    assert tau[2] == 5.0  # saturated to the forearm's effort limit
    again = law.compute(q, qdot, q_desired, np.array([0.0, 1.0, 0.0]), -1e3 * np.ones(3))
    assert again is tau  # the same preallocated array
    np.testing.assert_allclose(again, [-50.0, -50.0, -5.0])


# ---- setpoint hold ------------------------------------------------------------------------------------------
def limb_solution(offset=0.0):
    """A /cartesian/solution-like (names, position, velocity) for all 29 joints."""
    return list(DESC.joint_names), list(DESC.home + offset), [0.5] * DESC.n_joints


def make_setpoint(limb="left_leg", timeout_s=0.1):
    return SetpointHold(DESC.limbs[limb], DESC.joint_names, timeout_s)


def test_bumpless_start_holds_the_first_measured_posture():
    setpoint = make_setpoint()
    first = DESC.home[DESC.limb_index("left_leg")] + 0.01
    setpoint.start_from_measured(first)
    setpoint.start_from_measured(first + 1.0)  # later measurements do not move the setpoint
    np.testing.assert_array_equal(setpoint.q_desired, first)
    np.testing.assert_array_equal(setpoint.qdot_desired, 0.0)
    assert setpoint.state == SetpointHold.MEASURED


def test_follows_solutions_then_holds_without_drift_when_they_stop():
    setpoint = make_setpoint(timeout_s=0.1)
    setpoint.start_from_measured(np.zeros(6))
    names, position, velocity = limb_solution(0.05)
    assert setpoint.offer(names, position, velocity, now=1.0) is None
    held = np.array(position)[DESC.limb_index("left_leg")]
    np.testing.assert_array_equal(setpoint.q_desired, held)
    np.testing.assert_array_equal(setpoint.qdot_desired, 0.5)
    setpoint.update_time(1.09)
    assert setpoint.state == SetpointHold.FOLLOWING  # within the timeout the IK's velocity stays
    for now in np.arange(1.101, 100.0, 0.5):  # the IK is dead for good
        setpoint.update_time(float(now))
    assert setpoint.state == SetpointHold.HOLDING
    np.testing.assert_array_equal(setpoint.q_desired, held)
    np.testing.assert_array_equal(setpoint.qdot_desired, 0.0)
    # a restarted IK is followed again
    assert setpoint.offer(*limb_solution(0.0), now=100.0) is None
    assert setpoint.state == SetpointHold.FOLLOWING


def test_solution_without_velocities_means_zero_velocity():
    setpoint = make_setpoint()
    names, position, _ = limb_solution(0.0)
    assert setpoint.offer(names, position, [], now=0.0) is None
    np.testing.assert_array_equal(setpoint.qdot_desired, 0.0)


@pytest.mark.parametrize("corrupt, reason", [
    (lambda n, p, v: (n, p[:-1], v), "position has 28 values for 29 names"),
    (lambda n, p, v: (n, p, v[:3]), "velocity has 3 values"),
    (lambda n, p, v: (n, [float("nan")] + p[1:], v), "NaN"),
    (lambda n, p, v: (n, p, v[:-1] + [float("inf")]), "NaN or inf"),
    (lambda n, p, v: (n[:-1] + ["Tail"], p, v), "unknown joint 'Tail'"),
    (lambda n, p, v: (n[:-1] + [n[0]], p, v), "appears twice"),
    (lambda n, p, v: (n[:9] + n[10:], p[:9] + p[10:], v[:9] + v[10:]), "missing joints: LHipSag"),
])
def test_malformed_solutions_are_rejected_and_the_last_good_setpoint_kept(corrupt, reason):
    setpoint = make_setpoint("left_leg")
    assert setpoint.offer(*limb_solution(0.05), now=0.0) is None
    good_q, good_qdot = setpoint.q_desired.copy(), setpoint.qdot_desired.copy()
    names, position, velocity = limb_solution(0.3)
    got = setpoint.offer(*corrupt(names, position, velocity), now=0.01)
    assert got is not None and reason in got
    np.testing.assert_array_equal(setpoint.q_desired, good_q)
    np.testing.assert_array_equal(setpoint.qdot_desired, good_qdot)



def test_an_earlier_time_neither_restarts_the_timeout_nor_moves_the_blend_until_restart():
    """A stray time before the latest (an old stamp) reads as the latest: the timeout still counts from the last
    solution (fires after 0.1 s of robot time, not before, not later) and a blend goes on where it was."""
    setpoint = make_setpoint(timeout_s=0.1)
    setpoint.start_from_measured(np.zeros(6))
    assert setpoint.offer(*limb_solution(0.05), now=5.0) is None
    setpoint.update_time(5.05)
    setpoint.update_time(0.5)  # old: before, the timeout counted from 0.5 and fired at once on the next tick
    setpoint.update_time(5.099)
    assert setpoint.state == SetpointHold.FOLLOWING
    setpoint.update_time(1.0)  # old again: before, this reset the timeout to count from 1.0
    setpoint.update_time(5.101)
    assert setpoint.state == SetpointHold.HOLDING
    # a solution offered at an earlier time is taken at the latest one: its timeout counts from 5.101
    assert setpoint.offer(*limb_solution(0.0), now=2.0) is None
    setpoint.update_time(5.2)
    assert setpoint.state == SetpointHold.FOLLOWING
    setpoint.update_time(5.202)
    assert setpoint.state == SetpointHold.HOLDING
    # blend: an earlier time does not move q_desired back towards the held posture
    blended = SetpointHold(DESC.limbs["left_leg"], DESC.joint_names, 0.1, blend_s=0.5)
    blended.start_from_measured(np.zeros(6))
    assert blended.offer(*limb_solution(0.05), now=5.0) is None
    blended.update_time(5.25)
    halfway = blended.q_desired.copy()
    blended.update_time(5.0)
    np.testing.assert_array_equal(blended.q_desired, halfway)
    # only a declared restart lets the clock start again from an earlier time
    setpoint.restart()
    setpoint.start_from_measured(np.zeros(6))
    assert setpoint.offer(*limb_solution(0.0), now=0.01) is None
    setpoint.update_time(0.1)
    assert setpoint.state == SetpointHold.FOLLOWING
    setpoint.update_time(0.111)
    assert setpoint.state == SetpointHold.HOLDING

# ---- stance -------------------------------------------------------------------------------------------------
def test_stance_has_threshold_and_hysteresis_and_starts_on_both_feet():
    stance = StanceDetector(threshold=40.0, hysteresis=20.0)
    assert stance.stance_feet == (True, True)  # no F/T data yet
    assert stance.update(LEFT, 25.0) is None
    assert stance.stance_feet == (True, True)  # above threshold - hysteresis: still in stance
    stance.update(LEFT, 19.0)
    assert stance.stance_feet == (False, True)
    stance.update(LEFT, 39.0)
    assert stance.stance_feet == (False, True)  # below the threshold: still swinging
    stance.update(LEFT, 41.0)
    assert stance.stance_feet == (True, True)
    assert "nan" in stance.update(RIGHT, float("nan"))
    assert stance.stance_feet == (True, True)


# ---- gravity ------------------------------------------------------------------------------------------------
def pin_index(gravity):
    from coman_description.robot import model_joint_index

    return model_joint_index(gravity.model)


def static_residual(gravity, q_joints, tau_joints):
    """Acceleration of the whole robot at rest under joint torques tau and the contact wrenches (0 = balanced)."""
    model, data = gravity.model, gravity.data
    idx_q, idx_v = pin_index(gravity)
    q = pin.neutral(model)
    q[3:7] = gravity.waist_orientation
    q[idx_q] = q_joints
    generalized = np.zeros(model.nv)
    generalized[idx_v] = tau_joints
    pin.computeJointJacobians(model, data, q)
    for k, foot in enumerate(FEET):
        frame = model.getFrameId(f"{'l' if foot == 'left' else 'r'}_sole_centre")
        jacobian = pin.getFrameJacobian(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        generalized += jacobian.T @ gravity.contact_wrenches[k]
    return pin.aba(model, data, q, np.zeros(model.nv), generalized)


def test_double_support_at_home_the_legs_carry_the_weight(gravity):
    tau = gravity.compute(DESC.home, (True, True)).copy()
    wrenches = gravity.contact_wrenches
    assert wrenches[:, 2].sum() == pytest.approx(gravity.total_weight, rel=1e-9)
    assert gravity.total_weight == pytest.approx(31.464 * 9.81, rel=1e-3)
    np.testing.assert_allclose(wrenches[:, :2].sum(axis=0), 0.0, atol=1e-9)  # no net horizontal force
    assert wrenches[LEFT, 2] == pytest.approx(wrenches[RIGHT, 2], rel=0.01)  # nearly symmetric posture
    # the centre of pressure of each foot stays inside its 0.2 x 0.1 m sole
    cop_x, cop_y = -wrenches[:, 4] / wrenches[:, 2], wrenches[:, 3] / wrenches[:, 2]
    assert (np.abs(cop_x) < 0.1).all() and (np.abs(cop_y) < 0.05).all()
    # sign check independent of the construction: these torques and these ground forces leave the robot at rest
    np.testing.assert_allclose(static_residual(gravity, DESC.home, tau), 0.0, atol=1e-9)
    # the knees bend under the load: their torque is far from the hanging leg's own gravity
    plain = gravity.compute(DESC.home, (False, False)).copy()
    knees = DESC.index(["RKneeSag", "LKneeSag"])
    assert (np.abs(tau[knees] - plain[knees]) > 5.0).all()


@pytest.mark.parametrize("stance_foot", FEET)
def test_single_support_the_stance_foot_carries_all_and_the_swing_leg_its_own_weight(gravity, stance_foot):
    stance = tuple(foot == stance_foot for foot in FEET)
    swing_leg = "right_leg" if stance_foot == "left" else "left_leg"
    q = DESC.home.copy()
    q[DESC.index([f"{swing_leg[0].upper()}HipSag", f"{swing_leg[0].upper()}KneeSag"])] = [-0.8, 1.2]  # lifted
    tau = gravity.compute(q, stance).copy()
    wrenches = gravity.contact_wrenches.copy()
    k = FEET.index(stance_foot)
    assert wrenches[k, 2] == pytest.approx(gravity.total_weight, rel=1e-9)
    np.testing.assert_array_equal(wrenches[1 - k], 0.0)
    np.testing.assert_allclose(static_residual(gravity, q, tau), 0.0, atol=1e-9)
    plain = gravity.compute(q, (False, False)).copy()
    swing = DESC.limb_index(swing_leg)
    np.testing.assert_allclose(tau[swing], plain[swing], atol=1e-12)
    for limb in ("waist", "right_arm", "left_arm"):  # no contact force reaches them
        np.testing.assert_allclose(tau[DESC.limb_index(limb)], plain[DESC.limb_index(limb)], atol=1e-12)


def test_contact_distribution_is_the_least_weighted_norm_solution(gravity):
    """The closed form equals the generic f = W^-1 Jb (Jb^T W^-1 Jb)^-1 g_base on a tilted, bent robot."""
    rng = np.random.default_rng(3)
    model, data = gravity.model, gravity.data
    idx_q, _ = pin_index(gravity)
    frames = [model.getFrameId(name) for name in ("l_sole_centre", "r_sole_centre")]
    for _ in range(3):
        q_joints = DESC.home + rng.normal(0.0, 0.1, DESC.n_joints)
        tilt = pin.Quaternion(pin.exp3(rng.normal(0.0, 0.15, 3)))
        gravity.set_base_orientation(quat_multiply((tilt.x, tilt.y, tilt.z, tilt.w), gravity.imu_in_waist))
        for stance in ((True, True), (True, False), (False, True)):
            gravity.compute(q_joints, stance)
            q = pin.neutral(model)
            q[3:7] = gravity.waist_orientation
            q[idx_q] = q_joints
            g = pin.computeGeneralizedGravity(model, data, q)
            pin.computeJointJacobians(model, data, q)
            feet = [k for k in range(2) if stance[k]]
            jb = np.vstack([pin.getFrameJacobian(model, data, frames[k], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                            for k in feet])[:, :6]
            w_inv = np.tile([1.0, 1.0, 1.0, 0.05**2, 0.05**2, 0.05**2], len(feet))
            generic = (w_inv[:, None] * jb) @ np.linalg.solve(jb.T @ (w_inv[:, None] * jb), g[:6])
            np.testing.assert_allclose(gravity.contact_wrenches[feet].reshape(-1), generic, atol=1e-9)
    gravity.set_base_orientation(quat_multiply((0.0, 0.0, 0.0, 1.0), gravity.imu_in_waist))


def test_imu_orientation_gives_the_waist_orientation_and_unusable_samples_are_rejected(gravity):
    tilt = pin.Quaternion(pin.exp3(np.array([0.2, -0.1, 0.4])))
    waist = np.array([tilt.x, tilt.y, tilt.z, tilt.w])
    assert gravity.set_base_orientation(quat_multiply(waist, gravity.imu_in_waist)) is None
    np.testing.assert_allclose(np.abs(gravity.waist_orientation @ waist), 1.0, atol=1e-12)
    assert "unit quaternion" in gravity.set_base_orientation((0.0, 0.0, 0.0, 0.0))
    assert "unit quaternion" in gravity.set_base_orientation((float("nan"), 0.0, 0.0, 1.0))
    np.testing.assert_allclose(np.abs(gravity.waist_orientation @ waist), 1.0, atol=1e-12)  # kept
    gravity.set_base_orientation(quat_multiply((0.0, 0.0, 0.0, 1.0), gravity.imu_in_waist))


def test_gravity_and_imu_conventions_match_the_simulation(gravity):
    """MuJoCo (built from the same URDF) agrees: gravity torques of the hanging robot and the IMU -> Waist map."""
    from coman_sim_bridge import simulation  # the project's own module: a failure to import is a failure
    import mujoco

    sim = simulation.Simulation()
    tilt = pin.Quaternion(pin.exp3(np.array([0.1, 0.25, -0.3])))
    base = sim.layout.base_qpos_adr
    sim.data.qpos[base + 3:base + 7] = (tilt.w, tilt.x, tilt.y, tilt.z)
    sim.data.qvel[:] = 0.0
    mujoco.mj_forward(sim.model, sim.data)
    w, x, y, z = sim.imu()[0]
    assert gravity.set_base_orientation((x, y, z, w)) is None
    np.testing.assert_allclose(np.abs(gravity.waist_orientation @ [tilt.x, tilt.y, tilt.z, tilt.w]), 1.0, atol=1e-9)
    np.testing.assert_allclose(gravity.compute(DESC.home, (False, False)), sim.bias_torques(), atol=1e-6)
    gravity.set_base_orientation(quat_multiply((0.0, 0.0, 0.0, 1.0), gravity.imu_in_waist))


# ---- gains --------------------------------------------------------------------------------------------------
def test_configured_gains_are_in_range_and_stable_with_one_step_of_delay():
    stiffness, damping = config_gains()
    assert set(stiffness) == set(DESC.joint_names) == set(damping)
    for joint, armature in zip(DESC.joint_names, DESC.armature):
        (k_low, k_high), (d_low, d_high) = gain_ranges(armature)
        assert k_low <= stiffness[joint] <= k_high and d_low <= damping[joint] <= d_high
        assert check_gains(joint, stiffness[joint], damping[joint], armature) is None
        assert spectral_radius(stiffness[joint], damping[joint], armature) < 0.99  # a margin, not marginal


def test_stability_check_rejects_what_a_delayed_explicit_loop_cannot_take():
    assert check_gains("RKneeSag", 500.0, 0.0, 0.02) is not None  # the delay eats ~K h of damping
    assert check_gains("RKneeSag", 500.0, 5.0, 0.02) is None
    assert check_gains("RKneeSag", 300.0, 30.0, 0.02) is not None  # IIT's Gazebo impedance: D h / I = 1.5
    assert spectral_radius(300.0, 30.0, 0.02, delay_steps=0) < 1.0  # ... which only works without delay
    assert check_gains("RWrj1", 15.0, 5.0, 0.005) is not None


# ---- the limb controller ------------------------------------------------------------------------------------
def test_limb_controller_starts_bumpless_with_gravity_only(gravity):
    stiffness, damping = config_gains()
    controller = LimbImpedance("right_leg", stiffness, damping, gravity=gravity)
    q = DESC.home + 0.02
    tau = controller.step(q, np.zeros(DESC.n_joints), now=0.0)
    index = DESC.limb_index("right_leg")
    np.testing.assert_array_equal(controller.setpoint.q_desired, q[index])
    np.testing.assert_allclose(tau, gravity.compute(q, (True, True))[index], atol=1e-12)
    controller.gravity_compensation = False
    np.testing.assert_array_equal(controller.step(q, np.zeros(DESC.n_joints), now=0.001), 0.0)


def test_limb_controller_restarted_on_a_running_robot_ramps_its_torque_in(gravity):
    """Started at t > 0 (a restart while the watchdog damps the limb): the torque starts at what the joints
    get and reaches the law within startup_ramp_s, with small steps; a start at t = 0 does not ramp."""
    stiffness, damping = config_gains()
    index = DESC.limb_index("right_arm")
    q, qdot = DESC.home.copy(), np.zeros(DESC.n_joints)
    applied = np.zeros(DESC.n_joints)
    applied[index] = 0.3  # what the watchdog's damping gives
    controller = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.2)
    law_torque = gravity.compute(q, (False, False))[index]
    assert np.abs(law_torque).max() > 1.0  # the step a restart without ramp would make
    taus = [controller.step(q, qdot, 5.0 + 0.001 * k, applied).copy() for k in range(300)]
    np.testing.assert_allclose(taus[0], 0.3, atol=1e-12)
    np.testing.assert_allclose(taus[-1], law_torque, atol=1e-9)
    steps = np.abs(np.diff(np.array(taus), axis=0)).max()
    assert steps < 2 * np.abs(law_torque - 0.3).max() * 0.001 / 0.2
    fresh = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.2)
    np.testing.assert_allclose(fresh.step(q, qdot, 0.0, applied), law_torque, atol=1e-9)


def test_a_limb_restarted_under_a_running_ik_blends_its_solution_in(gravity):
    """The arm sagged 0.03 rad on the watchdog's damping; the restarted node holds that, then the IK's q_d (the
    pre-sag posture) arrives: q_desired moves there over solution_blend_s, so the torque has no step."""
    stiffness, damping = config_gains()
    index = DESC.limb_index("right_arm")
    q_ik = DESC.home.copy()
    q_sagged = q_ik.copy()
    q_sagged[index] -= 0.03
    qdot = np.zeros(DESC.n_joints)
    names = list(DESC.joint_names)
    zero_velocity = [0.0] * DESC.n_joints
    for blend_s, bound in ((0.5, 0.2), (0.0, None)):
        controller = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.0,
                                   solution_blend_s=blend_s)
        taus = []
        for k in range(800):
            now = 5.0 + 0.001 * k
            if k >= 10 and k % 4 == 0:  # the IK at 250 Hz from the 10th step on
                assert controller.offer_solution(names, list(q_ik), zero_velocity) is None
            taus.append(controller.step(q_sagged, qdot, now).copy())
        step = np.abs(np.diff(np.array(taus), axis=0)).max()
        jump = max(stiffness[j] for j in DESC.limbs["right_arm"]) * 0.03  # Kq x sag at once
        np.testing.assert_allclose(controller.setpoint.q_desired, q_ik[index], atol=1e-12)
        if bound is None:
            assert step > 0.9 * jump  # without the blend: the step the fault test measured
        else:
            assert step < bound * jump * 0.004 / blend_s * 5  # one 4 ms solution period of the 0.5 s blend (x5)
            assert step < 0.1 * jump



class FakeWall:
    """A wall clock the test moves by hand."""

    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.mark.parametrize("applied_value", [40.0, -1e9, float("inf"), float("-inf"), float("nan")])
def test_the_start_up_ramp_never_commands_beyond_the_effort_limits(gravity, applied_value):
    """The torque the joints get (/joint_states effort) blended in at a restart is clipped like the law's
    output: whatever the effort reads, every command of the ramp is within each joint's own limit."""
    stiffness, damping = config_gains()
    index = DESC.limb_index("right_arm")
    limit = DESC.effort_limit[index]
    applied = np.zeros(DESC.n_joints)
    applied[index] = applied_value
    assert not (np.abs(applied[index]) <= limit).all()  # beyond every limit of the arm (or not a number)
    controller = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.2)
    q, qdot = DESC.home.copy(), np.zeros(DESC.n_joints)
    taus = np.array([controller.step(q, qdot, 5.0 + 0.001 * k, applied).copy() for k in range(250)])
    assert np.isfinite(taus).all()
    assert (np.abs(taus) <= limit).all(), np.abs(taus).max(axis=0) - limit
    start = np.clip(np.nan_to_num(applied[index], nan=0.0), -limit, limit)
    np.testing.assert_allclose(taus[0], start, atol=1e-12)  # it starts from the clipped torque (NaN: 0)
    np.testing.assert_allclose(taus[-1], gravity.compute(q, (False, False))[index], atol=1e-9)  # the law


def _stepped(controller, times, q, qdot, applied):
    return np.array([controller.step(q, qdot, t, applied).copy() for t in times])


def test_an_old_joint_state_stamp_changes_neither_the_start_up_ramp_nor_the_timeout(gravity):
    """A joint state stamped before the latest (a stray or replayed message) moves no clock: the ramp goes on
    where it was (it used to be cancelled: a torque step) and the solution timeout still counts from the last
    solution; `clock_rejection` says why. Only restart() lets the clock start again from an earlier stamp."""
    stiffness, damping = config_gains()
    index = DESC.limb_index("right_arm")
    q, qdot = DESC.home.copy(), np.zeros(DESC.n_joints)
    applied = np.zeros(DESC.n_joints)
    applied[index] = 0.3
    wall = FakeWall()
    controller = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.2,
                               solution_blend_s=0.0, wall_clock=wall)
    reference = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.2,
                              solution_blend_s=0.0, wall_clock=FakeWall())
    before = [5.0 + 0.001 * k for k in range(50)]
    after = [5.05 + 0.001 * k for k in range(100)]
    np.testing.assert_array_equal(_stepped(controller, before, q, qdot, applied),
                                  _stepped(reference, before, q, qdot, applied))
    in_ramp = reference.step(q, qdot, before[-1], applied).copy()  # the torque at the limb's latest time
    for old in (4.0, 0.0, before[-1] - 1e-6):
        np.testing.assert_array_equal(controller.step(q, qdot, old, applied), in_ramp)
        assert controller.now == before[-1] and "before the robot's time" in controller.clock_rejection
    got = _stepped(controller, after, q, qdot, applied)
    assert controller.clock_rejection is None
    np.testing.assert_array_equal(got, _stepped(reference, after, q, qdot, applied))  # the ramp went on
    law = gravity.compute(q, (False, False))[index]
    assert np.abs(np.diff(got, axis=0)).max() < 2 * np.abs(law - 0.3).max() * 0.001 / 0.2  # no step
    # the solution timeout: 0.1 s of robot time after the last solution, whatever older stamps came between
    names, position, velocity = list(DESC.joint_names), list(DESC.home), [0.01] * DESC.n_joints
    assert controller.offer_solution(names, position, velocity, stamp=controller.now) is None
    t_solution = controller.now
    controller.step(q, qdot, t_solution + 0.05, applied)
    controller.step(q, qdot, 1.0, applied)  # old
    controller.step(q, qdot, t_solution + 0.099, applied)
    assert controller.setpoint.state == SetpointHold.FOLLOWING
    np.testing.assert_array_equal(controller.setpoint.qdot_desired, 0.01)
    controller.step(q, qdot, t_solution + 0.101, applied)
    assert controller.setpoint.state == SetpointHold.HOLDING
    # a declared robot restart: the earlier clock is taken, the ramp re-armed, the measured posture held
    controller.restart()
    controller.step(q + 0.01, qdot, 2.0, applied)
    assert controller.now == 2.0 and controller.clock_rejection is None
    np.testing.assert_allclose(controller.step(q + 0.01, qdot, 2.0, applied), 0.3, atol=1e-12)
    np.testing.assert_array_equal(controller.setpoint.q_desired, (q + 0.01)[index])


def test_a_stamp_further_ahead_than_the_robots_clock_can_run_moves_no_clock(gravity):
    """A stamp far in the future (another clock, a forged message) would otherwise become the limb's time, and
    every real stamp after it would read as old. It is taken only once the wall time since the last stamp makes
    it possible (MAX_CLOCK_RATE), as a real jump after a stall of the limb is."""
    from coman_impedance.controller import MAX_CLOCK_RATE

    stiffness, damping = config_gains()
    q, qdot = DESC.home.copy(), np.zeros(DESC.n_joints)
    wall = FakeWall()
    controller = LimbImpedance("right_arm", stiffness, damping, gravity=gravity, startup_ramp_s=0.0, wall_clock=wall)
    controller.step(q, qdot, 5.0)
    names, position, velocity = list(DESC.joint_names), list(DESC.home), [0.01] * DESC.n_joints
    assert controller.offer_solution(names, position, velocity, stamp=5.0) is None
    for future in (1e4, 5.0 + STAMP_TOLERANCE_S + 1e-3, float("nan"), float("inf")):
        controller.step(q, qdot, future)
        assert controller.now == 5.0 and controller.clock_rejection, future
    assert controller.setpoint.state == SetpointHold.FOLLOWING  # the future stamp did not time the solution out
    controller.step(q, qdot, 5.0 + STAMP_TOLERANCE_S)  # within the slack: taken
    assert controller.now == 5.5 and controller.clock_rejection is None
    wall.t += 10.0  # the limb stalled 10 s of wall time: the robot may have run up to 50 s meanwhile
    controller.step(q, qdot, 5.5 + 10.0 * MAX_CLOCK_RATE + STAMP_TOLERANCE_S + 1e-3)
    assert controller.now == 5.5 and controller.clock_rejection
    controller.step(q, qdot, 30.0)
    assert controller.now == 30.0 and controller.clock_rejection is None

# ---- closed loop in MuJoCo ----------------------------------------------------------------------------------
@pytest.mark.parametrize("damped_arm", [None, "right_arm"])
def test_coman_stands_10_s_in_simulation_with_one_step_of_delay(damped_arm):
    """All five limbs run the library on the simulated sensors; the torque computed from the state at t_k is
    applied in the step after next (one step of delay). Optionally one arm gets the bridge's watchdog damping
    only (its controller is dead) and falls: the rest must keep standing."""
    from coman_sim_bridge import simulation  # the project's own module: a failure to import is a failure
    from coman_sim_bridge.watchdog import damping_gains

    sim = simulation.Simulation()
    stiffness, damping = config_gains()
    shared_gravity = {limb: ContactConsistentGravity() for limb in ("legs", "others")}
    controllers = {limb: LimbImpedance(limb, stiffness, damping,
                                       gravity=shared_gravity["legs" if "leg" in limb else "others"])
                   for limb in LIMBS if limb != damped_arm}
    index = {limb: DESC.limb_index(limb) for limb in LIMBS}
    watchdog_damping = damping_gains(DESC, sim.dt)
    pelvis_start = sim.base_pose()[:3].copy()
    feet_start = {body: sim.body_pose(body)[0] for body in ("LFoot", "RFoot")}
    tau_applied, tau_next = np.zeros(DESC.n_joints), np.zeros(DESC.n_joints)
    pelvis_lowest = pelvis_start[2]
    for _ in range(int(round(10.0 / sim.dt))):
        w, x, y, z = sim.imu()[0]
        forces = [float(sim.wrench(FOOT_FT_SENSORS[foot])[2]) for foot in FEET]
        for limb, controller in controllers.items():
            controller.set_base_orientation((x, y, z, w))
            for k, force in enumerate(forces):
                controller.set_foot_force(k, force)
            tau_next[index[limb]] = controller.step(sim.q, sim.qdot, sim.time)
        if damped_arm:
            tau_next[index[damped_arm]] = -watchdog_damping[index[damped_arm]] * sim.qdot[index[damped_arm]]
        sim.step(tau_applied)
        tau_applied[:] = tau_next
        pelvis_lowest = min(pelvis_lowest, float(sim.base_pose()[2]))
    assert np.isfinite(sim.q).all()
    drop = pelvis_start[2] - pelvis_lowest
    slips = {body: float(np.linalg.norm(sim.body_pose(body)[0][:2] - start[:2])) for body, start in feet_start.items()}
    print(f"damped arm {damped_arm}: pelvis drop {drop * 1e3:.2f} mm, foot slip "
          + ", ".join(f"{b} {s * 1e3:.3f} mm" for b, s in slips.items()))
    assert drop < 0.01
    assert max(slips.values()) < 0.002
    assert controllers["left_leg"].stance.stance_feet == (True, True)
    legs = np.concatenate([index["right_leg"], index["left_leg"]])
    assert np.abs(sim.q[legs] - DESC.home[legs]).max() < 0.01
