"""COMAN's MuJoCo model, built at start-up from the URDF (the single source of truth) with MjSpec.

What the URDF cannot say is added here: the floating base (a freejoint on Waist), each joint's armature
(reflected rotor inertia, from `load_description()`), a floor, torque motors, the IMU and the F/T sensors,
contact filtering and the solver options measured to stand stably (see the module constants).

`ModelLayout` holds the index arrays that map the project's joint order and the sensors into MuJoCo's
arrays, computed once so the simulation loop only does fancy-indexed copies into preallocated buffers.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from coman_description import FT_SENSORS, IMU_FRAME, load_description

BASE_BODY = "Waist"
FLOOR_NAME = "floor"
IMU_SITE = "imu"
TIMESTEP = 0.001
SOLVER_ITERATIONS = 50
LINE_SEARCH_ITERATIONS = 20
FOOT_FRICTION = 1.0

# Contact filtering: a pair collides if (contype_a & conaffinity_b) or (contype_b & conaffinity_a).
# Robot geoms have affinity 0, so they never collide with each other (no self-collision), only with the floor.
_FLOOR_BITS = (1, 1)  # contype, conaffinity
_ROBOT_BITS = (1, 0)
# URDF collision geoms go to group 3 (hidden by default) so viewer and video show the visual boxes only.
_COLLISION_GROUP = 3


def ft_site(name: str) -> str:
    return f"ft_{name}"


def _robot_collision_geoms(spec: mujoco.MjSpec):
    """The URDF's <collision> geoms (the importer gives them contype 1, the <visual> ones contype 0)."""
    return [g for g in spec.geoms if g.name != FLOOR_NAME and (g.contype or g.conaffinity)]


def _add_floor(spec: mujoco.MjSpec) -> None:
    spec.add_texture(name="checker", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.55, 0.58, 0.62], rgb2=[0.35, 0.38, 0.42], width=256, height=256)
    material = spec.add_material(name="floor", texrepeat=[8, 8], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
    spec.worldbody.add_geom(name=FLOOR_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            material="floor", contype=_FLOOR_BITS[0], conaffinity=_FLOOR_BITS[1],
                            friction=[FOOT_FRICTION, 0.005, 0.0001])
    spec.worldbody.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                             castshadow=False, diffuse=[0.7, 0.7, 0.7])


def _set_options(spec: mujoco.MjSpec) -> None:
    opt = spec.option
    opt.timestep = TIMESTEP
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.iterations = SOLVER_ITERATIONS
    opt.ls_iterations = LINE_SEARCH_ITERATIONS


def _relative_pose(model: mujoco.MjModel, body: str) -> tuple[int, np.ndarray, np.ndarray]:
    """(moving body id, pos, quat) of `body`'s frame in the nearest ancestor that has a joint.

    Sensor frames are jointless URDF links (kept as bodies by fusestatic=false). A force sensor on such a
    massless body would read the zero force between it and its parent, so it goes on the moving body.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    frame = model.body(body).id
    parent = int(model.body_weldid[frame])
    rot_parent = data.xmat[parent].reshape(3, 3)
    pos = rot_parent.T @ (data.xpos[frame] - data.xpos[parent])
    quat_parent_inv = np.empty(4)
    mujoco.mju_negQuat(quat_parent_inv, data.xquat[parent])
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, quat_parent_inv, data.xquat[frame])
    return parent, pos, quat


def build_spec(description=None) -> mujoco.MjSpec:
    """The complete MjSpec (compile it with `.compile()`, or `.to_xml()` to inspect it as MJCF)."""
    desc = description or load_description()
    spec = mujoco.MjSpec.from_file(str(desc.urdf))  # the URDF's <mujoco><compiler/> keeps frames and visuals
    spec.modelname = "coman"
    _set_options(spec)
    spec.body(BASE_BODY).add_freejoint(name="base")
    for name, armature in zip(desc.joint_names, desc.armature, strict=True):
        spec.joint(name).armature = float(armature)
    for geom in _robot_collision_geoms(spec):
        geom.contype, geom.conaffinity = _ROBOT_BITS
        geom.friction = [FOOT_FRICTION, 0.005, 0.0001]
        geom.group = _COLLISION_GROUP
    _add_floor(spec)

    # Actuators in the project's joint order, so data.ctrl is indexed like every JointState.
    for name, effort in zip(desc.joint_names, desc.effort_limit, strict=True):
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0],
                          ctrllimited=True, ctrlrange=[-effort, effort])

    spec.body(IMU_FRAME).add_site(name=IMU_SITE)
    site = mujoco.mjtObj.mjOBJ_SITE
    for sensor_type, suffix in ((mujoco.mjtSensor.mjSENS_FRAMEQUAT, "quat"), (mujoco.mjtSensor.mjSENS_GYRO, "gyro"),
                                (mujoco.mjtSensor.mjSENS_ACCELEROMETER, "acc")):
        spec.add_sensor(name=f"imu_{suffix}", type=sensor_type, objtype=site, objname=IMU_SITE)

    frames_model = spec.compile()
    for name, frame in FT_SENSORS.items():
        body_id, pos, quat = _relative_pose(frames_model, frame)
        spec.body(frames_model.body(body_id).name).add_site(name=ft_site(name), pos=pos, quat=quat)
        for sensor_type, suffix in ((mujoco.mjtSensor.mjSENS_FORCE, "force"),
                                    (mujoco.mjtSensor.mjSENS_TORQUE, "torque")):
            spec.add_sensor(name=f"{ft_site(name)}_{suffix}", type=sensor_type, objtype=site, objname=ft_site(name))
    return spec


def build_model(description=None) -> mujoco.MjModel:
    return build_spec(description).compile()


@dataclass(frozen=True)
class ModelLayout:
    """Where the project's quantities live in MuJoCo's arrays (all index arrays in the project's joint order)."""

    qpos_adr: np.ndarray  # joint positions in data.qpos
    dof_adr: np.ndarray  # joint velocities in data.qvel
    actuator_id: np.ndarray  # torque motors in data.ctrl (arange: actuators follow the project's order)
    base_body: int
    base_qpos_adr: int  # freejoint: [x y z qw qx qy qz] in data.qpos
    base_dof_adr: int  # freejoint: [v (world) w (local)] in data.qvel
    imu_site: int
    imu_quat_adr: int  # framequat (w x y z) of the imu site in world
    imu_gyro_adr: int  # angular velocity in the imu frame
    imu_acc_adr: int  # specific force in the imu frame
    ft_adr: dict  # F/T name -> (force adr, torque adr) in data.sensordata
    ft_distal_mass: dict  # F/T name -> mass of the subtree below the sensor (the part it does not weigh)
    foot_geoms: np.ndarray  # the collision boxes of the two feet
    robot_collision_geoms: np.ndarray


def _sensor_adr(model, name: str) -> int:
    return int(model.sensor_adr[model.sensor(name).id])


def model_layout(model: mujoco.MjModel, description=None) -> ModelLayout:
    desc = description or load_description()
    joint_ids = [model.joint(n).id for n in desc.joint_names]
    actuator_ids = np.array([model.actuator(n).id for n in desc.joint_names], dtype=np.intp)
    base = model.body(BASE_BODY).id
    base_joint = int(model.body_jntadr[base])
    ft_adr, ft_mass = {}, {}
    for name in FT_SENSORS:
        ft_adr[name] = (_sensor_adr(model, f"{ft_site(name)}_force"), _sensor_adr(model, f"{ft_site(name)}_torque"))
        body = int(model.site_bodyid[model.site(ft_site(name)).id])
        ft_mass[name] = float(model.body_subtreemass[body])
    collision = np.array([g for g in range(model.ngeom)
                          if model.geom_conaffinity[g] == _ROBOT_BITS[1] and model.geom_contype[g] == _ROBOT_BITS[0]
                          and model.geom_bodyid[g] != 0], dtype=np.intp)
    feet = {model.body(FT_SENSORS[n]).id for n in ("l_ankle", "r_ankle")}
    foot_bodies = {int(model.body_weldid[b]) for b in feet}
    foot_geoms = np.array([g for g in collision if int(model.geom_bodyid[g]) in foot_bodies], dtype=np.intp)
    return ModelLayout(
        qpos_adr=np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp),
        dof_adr=np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=np.intp),
        actuator_id=actuator_ids,
        base_body=base,
        base_qpos_adr=int(model.jnt_qposadr[base_joint]),
        base_dof_adr=int(model.jnt_dofadr[base_joint]),
        imu_site=model.site(IMU_SITE).id,
        imu_quat_adr=_sensor_adr(model, "imu_quat"),
        imu_gyro_adr=_sensor_adr(model, "imu_gyro"),
        imu_acc_adr=_sensor_adr(model, "imu_acc"),
        ft_adr=ft_adr,
        ft_distal_mass=ft_mass,
        foot_geoms=foot_geoms,
        robot_collision_geoms=collision,
    )
