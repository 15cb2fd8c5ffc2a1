"""The simulation library at rest, without ROS: contacts, sensors and their conventions, clamping, watchdog."""
import mujoco
import numpy as np
import pytest

from coman_description import IMU_FRAME, LIMBS, load_description
from coman_sim_bridge.model import BASE_BODY
from coman_sim_bridge.simulation import Simulation
from coman_sim_bridge.watchdog import LimbWatchdog, damping_gains

G = 9.81
STAND_S = 2.0


def holding_torque(sim: Simulation) -> np.ndarray:
    """A joint PD to the homing posture plus MuJoCo's own bias forces: the simplest thing that stands."""
    desc = sim.description
    strong = desc.effort_limit > 10.0
    kp, kd = np.where(strong, 300.0, 10.0), np.where(strong, 5.0, 0.2)
    return kp * (desc.home - sim.q) - kd * sim.qdot + sim.bias_torques()


@pytest.fixture(scope="module")
def standing():
    """A Simulation after STAND_S seconds of standing under `holding_torque`, with its start pose."""
    sim = Simulation()
    start = {frame: sim.body_pose(frame)[0] for frame in ("l_sole", "r_sole")}
    start["base"] = sim.base_pose().copy()
    lowest_base_z = np.inf
    for _ in range(round(STAND_S / sim.dt)):
        sim.step(holding_torque(sim))
        lowest_base_z = min(lowest_base_z, sim.base_pose()[2])
    return sim, start, lowest_base_z


def test_reset_puts_the_soles_on_the_floor_without_penetration():
    sim = Simulation()
    d, m = sim.data, sim.model
    for geom in sim.layout.foot_geoms:
        rot = d.geom_xmat[geom].reshape(3, 3)
        assert d.geom_xpos[geom, 2] - np.abs(rot[2]) @ m.geom_size[geom] == pytest.approx(0.0, abs=1e-9)
    for frame in ("l_sole", "r_sole"):
        assert sim.body_pose(frame)[0][2] == pytest.approx(0.0, abs=1e-9)
    assert all(d.contact[i].dist >= -1e-9 for i in range(d.ncon))
    np.testing.assert_allclose(sim.q, sim.description.home)
    assert sim.time == 0.0 and not sim.qdot.any()


def test_stands_two_seconds_under_pd_and_bias_forces(standing):
    sim, start, lowest_base_z = standing
    assert sim.time == pytest.approx(STAND_S)
    # sinks by the PD's sag and a little contact penetration, no fall
    assert start["base"][2] - lowest_base_z < 0.015
    tilt = 2.0 * np.arccos(min(1.0, abs(sim.base_pose()[3])))
    assert tilt < 0.1
    for frame in ("l_sole", "r_sole"):  # the feet neither slide nor lift
        np.testing.assert_allclose(sim.body_pose(frame)[0], start[frame], atol=2e-3)
    assert np.abs(sim.qdot).max() < 0.2


def test_ankle_wrenches_carry_the_weight_above_the_sensors(standing):
    sim, _, _ = standing
    above = sim.model.body_subtreemass[sim.model.body(BASE_BODY).id] - sum(
        sim.layout.ft_distal_mass[s] for s in ("l_ankle", "r_ankle"))
    left, right = sim.wrench("l_ankle"), sim.wrench("r_ankle")
    assert left[2] > 0.3 * above * G and right[2] > 0.3 * above * G
    assert left[2] + right[2] == pytest.approx(above * G, rel=0.02)


def test_arm_wrenches_are_the_hands_weight_on_the_robot(standing):
    sim, _, _ = standing
    d = sim.data
    for name in ("l_arm", "r_arm"):
        site_rot = d.site_xmat[sim.model.site(f"ft_{name}").id].reshape(3, 3)
        force_world = site_rot @ sim.wrench(name)[0:3]
        np.testing.assert_allclose(force_world, [0.0, 0.0, -sim.layout.ft_distal_mass[name] * G], atol=0.3)


def test_imu_reads_orientation_gravity_and_no_rotation(standing):
    sim, _, _ = standing
    quat, gyro, acc = sim.imu()
    imu_body = sim.model.body(IMU_FRAME).id
    np.testing.assert_allclose(quat, sim.data.xquat[imu_body], atol=1e-9)
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    np.testing.assert_allclose(rot.reshape(3, 3) @ acc, [0.0, 0.0, G], atol=0.3)  # specific force: up
    assert np.linalg.norm(gyro) < 0.1


def test_torques_are_clamped_to_the_effort_limits():
    sim = Simulation()
    limit = sim.description.effort_limit
    request = np.where(np.arange(limit.size) % 2 == 0, 1e4, -1e4)
    request[0] = 0.5 * limit[0]
    sim.step(request)
    expected = np.clip(request, -limit, limit)
    np.testing.assert_array_equal(sim.tau, expected)
    np.testing.assert_allclose(sim.data.qfrc_actuator[sim.layout.dof_adr], expected)


def test_reset_rejects_a_wrong_posture():
    sim = Simulation()
    with pytest.raises(ValueError):
        sim.reset(np.zeros(3))
    with pytest.raises(ValueError):
        sim.reset(np.full(sim.description.n_joints, np.nan))


def make_watchdog(timeout_s=0.02):
    desc = load_description()
    damping = damping_gains(desc, 0.001)
    return desc, damping, LimbWatchdog({limb: desc.limb_index(limb) for limb in LIMBS}, damping, timeout_s)


def test_damping_gains_follow_the_limits_and_stay_stable():
    desc = load_description()
    damping = damping_gains(desc, 0.001)
    np.testing.assert_allclose(damping, desc.effort_limit / desc.velocity_limit)
    assert (damping * 0.001 / desc.armature < 1.0).all()
    with pytest.raises(ValueError, match="too stiff"):
        damping_gains(desc, 1.0)


def test_watchdog_liveness_and_transitions():
    _, _, watchdog = make_watchdog()
    assert watchdog.silent() == list(LIMBS)
    assert watchdog.update(0.0) == []  # never answered: not live, nothing changed
    for limb in LIMBS:
        watchdog.command(limb, 0.0)
    assert watchdog.silent() == []
    assert sorted(watchdog.update(0.0)) == sorted((limb, True) for limb in LIMBS)
    assert watchdog.update(0.001) == []  # transitions are reported once
    for limb in LIMBS[1:]:
        watchdog.command(limb, 0.019)
    assert watchdog.update(0.019) == []
    assert watchdog.update(0.07 - 0.051) == []  # 0.019 whatever the float rounding: still live
    assert watchdog.update(0.020) == [("waist", False)]  # a command expires when it is the timeout old
    assert watchdog.update(0.021) == []
    watchdog.command("waist", 0.021)
    assert watchdog.update(0.021) == [("waist", True)]


def test_watchdog_torques_damp_dead_limbs_only():
    desc, damping, watchdog = make_watchdog()
    for limb in LIMBS:
        if limb != "left_arm":
            watchdog.command(limb, 0.0)
    watchdog.update(0.0)
    commanded = np.arange(desc.n_joints, dtype=float)
    qdot = np.linspace(-1.0, 1.0, desc.n_joints)
    out = np.zeros(desc.n_joints)
    watchdog.torques(commanded, qdot, out)
    arm = desc.limb_index("left_arm")
    live = np.setdiff1d(np.arange(desc.n_joints), arm)
    np.testing.assert_array_equal(out[live], commanded[live])
    np.testing.assert_allclose(out[arm], -damping[arm] * qdot[arm])



def test_video_recorder_writes_one_frame_per_period_of_sim_time(tmp_path):
    import imageio.v2 as imageio

    from coman_sim_bridge.video import VideoRecorder

    sim = Simulation()
    path = tmp_path / "run.mp4"
    recorder = VideoRecorder(str(path), sim.model.nq, fps=30, width=160, height=120)
    recorder.offer(sim.time, sim.data.qpos)
    for _ in range(200):  # 0.2 s of sim time: frames at 0, 1/30, ..., 6/30
        sim.step(holding_torque(sim))
        recorder.offer(sim.time, sim.data.qpos)
    assert recorder.close() == (7, 0)
    reader = imageio.get_reader(str(path))
    assert reader.count_frames() == 7
    assert reader.get_data(0).shape == (120, 160, 3)
