"""Regulating the impedance without DDS: gain ramps, limb-wide scale, gain profiles, and a Cartesian stiffness
realised by diagonal joint stiffnesses (congruence transformation + the compliance-space approximation)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from coman_description import LIMBS, load_description
from coman_impedance.cartesian_stiffness import (FRAMES, CartesianStiffness, achieved_stiffness, best_diagonal,
                                                 compliance_error, stiffness_matrix)
from coman_impedance.controller import LimbImpedance
from coman_impedance.gains import GainRamp, check_gain_set, scaled_gains
from coman_impedance.gravity import ContactConsistentGravity
from coman_impedance.profiles import NOMINAL, load_profiles

DESC = load_description()
CONFIG = Path(__file__).resolve().parents[1] / "config"
PARAMS = yaml.safe_load((CONFIG / "impedance.yaml").read_text())["/**"]["ros__parameters"]


# ---- ramp ---------------------------------------------------------------------------------------------------
def test_gain_ramp_is_linear_in_robot_time_and_restarts_from_where_it_is():
    k, d = np.array([100.0, 200.0]), np.array([1.0, 2.0])
    ramp = GainRamp(k, d, 0.1)
    ramp.set_targets(stiffness=[300.0, 200.0])
    ramp.update(5.0)  # the ramp starts at the first update: no change yet
    np.testing.assert_allclose(k, [100.0, 200.0])
    ramp.update(5.05)
    np.testing.assert_allclose(k, [200.0, 200.0])
    np.testing.assert_allclose(d, [1.0, 2.0])
    ramp.set_targets(damping=[3.0, 2.0])  # mid-ramp: a new ramp from the present gains
    ramp.update(5.05)
    ramp.update(5.10)
    np.testing.assert_allclose(k, [250.0, 200.0])
    np.testing.assert_allclose(d, [2.0, 2.0])
    ramp.update(5.2)
    np.testing.assert_allclose(k, [300.0, 200.0])
    np.testing.assert_allclose(d, [3.0, 2.0])
    assert not ramp.active
    ramp.set_targets(stiffness=[0.0, 0.0])
    ramp.update(9.0)
    ramp.update(1.0)  # the robot's clock went back (a new simulation): straight to the targets
    np.testing.assert_array_equal(k, 0.0)


def test_a_gain_change_never_jumps_the_torque_by_more_than_the_ramp_bound():
    """Right arm held 0.05 rad off its setpoint, moving: stiffness x4 and damping x2 ramped over 0.5 s. Every
    1 ms step changes the torque by at most |dK| |e| h / T + |dD| |qdot| h / T (+ gravity, which is constant)."""
    stiffness, damping = PARAMS["stiffness"], PARAMS["damping"]
    controller = LimbImpedance("right_arm", stiffness, damping, gravity=ContactConsistentGravity(), gain_ramp_s=0.5)
    index = DESC.limb_index("right_arm")
    q, qdot = DESC.home.copy(), np.zeros(DESC.n_joints)
    controller.step(q, qdot, 1.0)  # holds this posture
    q_off = q.copy()
    q_off[index] -= 0.05
    qdot[index] = 0.2  # a constant velocity error (the state is frozen so the error stays what the bound uses)
    k0 = np.array([stiffness[j] for j in DESC.limbs["right_arm"]])
    d0 = np.array([damping[j] for j in DESC.limbs["right_arm"]])
    taus = [controller.step(q_off, qdot, 1.001).copy()]
    controller.set_gains(4.0 * k0, 2.0 * d0)
    for k in range(2, 700):
        taus.append(controller.step(q_off, qdot, 1.0 + 0.001 * k).copy())
    taus = np.array(taus)
    jumps = np.abs(np.diff(taus, axis=0))
    bound = (3.0 * k0 * 0.05 + 1.0 * d0 * 0.2) * 0.001 / 0.5
    assert (jumps <= bound * (1 + 1e-9) + 1e-12).all()
    assert jumps.max() > 0.5 * bound.max()  # it does move, at the bounded rate
    # after the ramp: the new gains exactly (the step right after the change would have been the full jump)
    tau_gravity = controller.tau_gravity
    np.testing.assert_allclose(taus[-1], np.clip(4 * k0 * 0.05 - 2 * d0 * 0.2 + tau_gravity,
                                                 -DESC.effort_limit[index], DESC.effort_limit[index]), atol=1e-9)
    assert (np.abs(taus[-1] - taus[0]) > 10 * bound).any()


def test_scaled_gains_keep_the_damping_ratio_and_out_of_range_sets_are_named():
    k, d = scaled_gains([500.0, 15.0], [5.0, 0.3], 4.0)
    np.testing.assert_allclose(k, [2000.0, 60.0])
    np.testing.assert_allclose(d, [10.0, 0.6])
    armature = [0.02, 0.005]
    assert check_gain_set(["RKneeSag", "RWrj1"], k, d, armature) is None
    reason = check_gain_set(["RKneeSag", "RWrj1"], [2500.0, 15.0], [10.0, 0.3], armature)
    assert "RKneeSag" in reason and "outside" in reason
    assert "unstable" in check_gain_set(["RKneeSag"], [500.0], [0.0], [0.02])
    assert check_gain_set(["RKneeSag"], [float("nan")], [5.0], [0.02]) is not None


# ---- profiles -----------------------------------------------------------------------------------------------
def test_every_profile_gives_every_limb_stable_gains_within_range():
    profiles = load_profiles(CONFIG / "impedance_profiles.yaml")
    assert {NOMINAL, "stiff", "soft"} <= set(profiles)
    assert all(f == (1.0, 1.0) for f in profiles[NOMINAL].values())
    for name, limbs in profiles.items():
        for limb in LIMBS:
            joints = DESC.limbs[limb]
            ks, kd = limbs[limb]
            k = [ks * PARAMS["stiffness"][j] for j in joints]
            d = [kd * PARAMS["damping"][j] for j in joints]
            assert check_gain_set(joints, k, d, DESC.armature[DESC.limb_index(limb)]) is None, (name, limb)
    stiff, soft = profiles["stiff"], profiles["soft"]
    assert all(stiff[limb][0] > 1.0 > soft[limb][0] for limb in LIMBS)


def test_a_broken_profiles_file_is_refused_with_the_reason(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("profiles: {nominal: {waist: {stiffness: 1, damping: 1}}}")
    with pytest.raises(ValueError, match="exactly the limbs"):
        load_profiles(path)
    limbs = {limb: {"stiffness": 1.0, "damping": 1.0} for limb in LIMBS}
    limbs["waist"] = {"stiffness": -1.0, "damping": 1.0}
    path.write_text(yaml.safe_dump({"profiles": {"nominal": limbs}}))
    with pytest.raises(ValueError, match="finite and >= 0"):
        load_profiles(path)


# ---- Cartesian stiffness ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cartesian():
    return CartesianStiffness()


def random_configuration(rng) -> np.ndarray:
    """Joint positions inside the limits, kept away from them (random, not singular in general)."""
    span = DESC.upper - DESC.lower
    return DESC.lower + span * rng.uniform(0.15, 0.85, DESC.n_joints)


def random_spd(rng, m: int, low: float, high: float) -> np.ndarray:
    basis, _ = np.linalg.qr(rng.normal(size=(m, m)))
    return (basis * rng.uniform(low, high, m)) @ basis.T


def test_requests_are_parsed_and_bad_ones_refused():
    np.testing.assert_array_equal(stiffness_matrix([1, 2, 3]), np.diag([1.0, 2.0, 3.0]))
    assert stiffness_matrix(np.eye(6).ravel()).shape == (6, 6)
    for bad, reason in (([1, 2], "3, 6"), ([1, float("nan"), 1], "NaN"), ([1, 2, 0, 1, 1, 1, 1, 1, 1], "symmetric"),
                        ([1, 0, 0, 0, -1, 0, 0, 0, 1], "positive definite")):
        with pytest.raises(ValueError, match=reason):
            stiffness_matrix(bad)


def test_the_jacobian_is_the_limbs_columns_in_the_reference_axes(cartesian):
    """Finite differences of the frame's position, in the Waist's and in the frame's own axes."""
    import pinocchio as pin

    rng = np.random.default_rng(3)
    q = random_configuration(rng)
    j, _ = cartesian.jacobian(q, "l_wrist", "Waist")
    index = DESC.limb_index("left_arm")
    model, data = cartesian.model, cartesian.data

    def position(qj):
        full = pin.neutral(model)
        full[cartesian.idx_q] = qj
        pin.framesForwardKinematics(model, data, full)
        return data.oMf[model.getFrameId("l_wrist")].translation.copy()

    numeric = np.column_stack([(position(q + 1e-6 * np.eye(29)[i]) - position(q - 1e-6 * np.eye(29)[i])) / 2e-6
                               for i in index])
    np.testing.assert_allclose(j[:3], numeric, atol=1e-7)
    local, r = cartesian.jacobian(q, "l_wrist", "l_wrist")
    np.testing.assert_allclose(local[:3], r.T @ numeric, atol=1e-7)
    with pytest.raises(ValueError, match="not one of"):
        cartesian.jacobian(q, "head", "Waist")
    with pytest.raises(ValueError, match="not a frame"):
        cartesian.jacobian(q, "l_wrist", "nowhere")


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_the_diagonal_approximation_is_never_worse_than_the_diagonal_of_the_congruence(cartesian, frame):
    rng = np.random.default_rng(sum(map(ord, frame)))
    limb = FRAMES[frame]
    index = DESC.limb_index(limb)
    k_max = cartesian.k_max[index]
    k_min = 0.01 * k_max
    for trial in range(25):
        q = random_configuration(rng)
        j6, _ = cartesian.jacobian(q, frame)
        m = 3 if trial % 2 else 6
        j = j6[:m]
        requested = random_spd(rng, m, 200.0, 5000.0) if m == 3 else np.diag(
            np.concatenate((rng.uniform(200, 5000, 3), rng.uniform(5, 200, 3))))
        k = best_diagonal(j, requested, k_min, k_max)
        assert ((k >= k_min * (1 - 1e-9)) & (k <= k_max * (1 + 1e-9))).all()
        naive = np.clip(np.diag(j.T @ requested @ j), k_min, k_max)
        error, naive_error = compliance_error(j, 1 / k, requested), compliance_error(j, 1 / naive, requested)
        assert error**2 <= naive_error**2 + 1e-5, (trial, error, naive_error)


@pytest.mark.parametrize("frame", ["l_sole", "r_sole"])
def test_the_approximation_is_exact_when_the_congruence_is_diagonal(cartesian, frame):
    """A leg has 6 joints: its sole Jacobian is square. K_x = J^-T diag(k) J^-1 gives J^T K_x J = diag(k)
    and the solution must find k, with zero error, and achieve K_x."""
    rng = np.random.default_rng(7)
    index = DESC.limb_index(FRAMES[frame])
    for _ in range(10):
        q = random_configuration(rng)
        j, _ = cartesian.jacobian(q, frame)
        k_true = rng.uniform(0.05, 0.9, 6) * cartesian.k_max[index]
        j_inv = np.linalg.inv(j)
        requested = j_inv.T @ np.diag(k_true) @ j_inv
        requested = 0.5 * (requested + requested.T)
        np.testing.assert_allclose(j.T @ requested @ j, np.diag(k_true), rtol=1e-8, atol=1e-6 * k_true.max())
        solution = cartesian.solve(q, frame, requested, preferred=cartesian.k_max[index])
        np.testing.assert_allclose(solution.stiffness, k_true, rtol=1e-5)
        assert solution.error < 1e-5
        assert solution.relative_stiffness_error < 1e-5


def test_solution_reports_achieved_stiffness_damping_rule_and_geometric_term(cartesian):
    q = DESC.home.copy()
    index = DESC.limb_index("right_arm")
    nominal = np.array([PARAMS["stiffness"][j] for j in DESC.limbs["right_arm"]])
    s = cartesian.solve(q, "r_wrist", [300.0, 3000.0, 3000.0], damping_ratio=0.7, preferred=nominal)
    assert s.limb == "right_arm" and s.joints == DESC.limbs["right_arm"]
    np.testing.assert_allclose(s.achieved, achieved_stiffness(s.jacobian, s.stiffness))
    compliance = np.linalg.inv(s.achieved)
    assert compliance[0, 0] > 2 * max(compliance[1, 1], compliance[2, 2])  # soft along x, stiff along y and z
    assert s.error < s.naive_error
    inertia = cartesian.joint_inertia_diagonal(q, "right_arm")
    expected = np.minimum(1.4 * np.sqrt(s.stiffness * inertia), cartesian.d_max[index])
    np.testing.assert_allclose(s.damping, expected)
    assert check_gain_set(s.joints, s.stiffness, s.damping, DESC.armature[index]) is None
    np.testing.assert_array_equal(s.geometric, 0.0)
    # a load: G = d(J^T F)/dq is symmetric for a pure force (the Hessian of F . x(q)) and shifts the diagonal
    loaded = cartesian.solve(q, "r_wrist", [300.0, 3000.0, 3000.0], wrench=[0, 0, -20.0, 0, 0, 0],
                             preferred=nominal)
    g = loaded.geometric
    assert np.abs(g).max() > 0.1
    np.testing.assert_allclose(g, g.T, atol=1e-4)
    np.testing.assert_allclose(loaded.stiffness, np.clip(s.stiffness + np.diag(g), 0, None), rtol=1e-6)
    np.testing.assert_allclose(loaded.congruence, s.congruence + g)
