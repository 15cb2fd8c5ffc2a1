"""The MuJoCo model built from the URDF and pinocchio's model of the same URDF describe the same robot."""
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from coman_description import build_pinocchio_model, load_description, model_joint_index
from coman_sim_bridge.model import BASE_BODY, build_model, model_layout

FRAMES = ("l_sole", "r_sole", "l_wrist", "r_wrist")
COMAN_MASS_KG = 31.46


@pytest.fixture(scope="module")
def models():
    mj_model = build_model()
    pin_model = build_pinocchio_model()
    return mj_model, mujoco.MjData(mj_model), model_layout(mj_model), pin_model, pin_model.createData()


def random_configurations(count: int, seed: int = 7):
    desc = load_description()
    rng = np.random.default_rng(seed)
    for _ in range(count):
        position = rng.uniform([-1.0, -1.0, 0.2], [1.0, 1.0, 1.2])
        quat_xyzw = rng.normal(size=4)
        quat_xyzw /= np.linalg.norm(quat_xyzw)
        yield position, quat_xyzw, rng.uniform(desc.lower, desc.upper)


def pose_both(models, position, quat_xyzw, joints):
    """Forward kinematics in both models; returns (mj_data, pin_data)."""
    mj_model, mj_data, layout, pin_model, pin_data = models
    a = layout.base_qpos_adr
    mj_data.qpos[a:a + 3] = position
    mj_data.qpos[a + 3:a + 7] = np.roll(quat_xyzw, 1)  # MuJoCo: w x y z
    mj_data.qpos[layout.qpos_adr] = joints
    mujoco.mj_kinematics(mj_model, mj_data)
    mujoco.mj_comPos(mj_model, mj_data)
    idx_q, _ = model_joint_index(pin_model)
    q = np.zeros(pin_model.nq)
    q[0:3], q[3:7] = position, quat_xyzw  # pinocchio free-flyer: x y z qx qy qz qw
    q[idx_q] = joints
    pin.forwardKinematics(pin_model, pin_data, q)
    pin.updateFramePlacements(pin_model, pin_data)
    pin.centerOfMass(pin_model, pin_data, q)
    return mj_data, pin_data


def test_total_mass(models):
    mj_model, _, _, pin_model, _ = models
    mj_mass = mj_model.body_subtreemass[mj_model.body(BASE_BODY).id]
    assert mj_mass == pytest.approx(COMAN_MASS_KG, rel=1e-3)
    assert pin.computeTotalMass(pin_model) == pytest.approx(mj_mass, rel=1e-3)


def test_com_and_frames_at_random_configurations(models):
    mj_model, _, _, pin_model, _ = models
    base = mj_model.body(BASE_BODY).id
    for position, quat_xyzw, joints in random_configurations(25):
        mj_data, pin_data = pose_both(models, position, quat_xyzw, joints)
        np.testing.assert_allclose(mj_data.subtree_com[base], pin_data.com[0], atol=1e-4)
        for frame in FRAMES:
            placement = pin_data.oMf[pin_model.getFrameId(frame)]
            body = mj_model.body(frame).id
            np.testing.assert_allclose(mj_data.xpos[body], placement.translation, atol=1e-4, err_msg=frame)
            rotation_error = pin.log3(mj_data.xmat[body].reshape(3, 3).T @ placement.rotation)
            assert np.linalg.norm(rotation_error) < 1e-6, frame


def test_armature_and_damping_reach_mujoco(models):
    mj_model, _, layout, _, _ = models
    desc = load_description()
    np.testing.assert_allclose(mj_model.dof_armature[layout.dof_adr], desc.armature)
    np.testing.assert_allclose(mj_model.dof_damping[layout.dof_adr], desc.damping)
