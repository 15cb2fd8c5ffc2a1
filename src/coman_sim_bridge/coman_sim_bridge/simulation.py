"""COMAN in MuJoCo, in the project's terms: joint order, sensor frames and sign conventions of docs/interfaces.md.

Stepping is split (mj_step2 then mj_step1) so that after `step()` the state and the position/velocity
sensors (IMU orientation, gyro) are those of the new time t_k, while the acceleration-stage sensors
(accelerometer, F/T) describe the step that just ended, under the torque `tau` that was applied in it.
That is the same interval the published effort refers to: one message is one consistent sample.

Quaternions are (w, x, y, z) as in MuJoCo; the node reorders them for ROS.
All output arrays are preallocated and overwritten in place: copy them if you keep them across steps.
"""
from __future__ import annotations

import mujoco
import numpy as np

from coman_description import FT_SENSORS, load_description
from coman_sim_bridge.model import build_model, model_layout


class Simulation:
    def __init__(self, model: mujoco.MjModel | None = None, description=None):
        self.description = description or load_description()
        self.model = model if model is not None else build_model(self.description)
        self.data = mujoco.MjData(self.model)
        self.layout = model_layout(self.model, self.description)
        self.dt = float(self.model.opt.timestep)
        self.effort_limit = np.array(self.description.effort_limit)
        n = self.description.n_joints
        self.q = np.zeros(n)
        self.qdot = np.zeros(n)
        self.tau = np.zeros(n)  # torque applied in the last step, after clamping
        self.steps = 0
        self._ctrl_view = self.data.ctrl  # actuators are in the project's order (see model.py)
        self._imu = np.zeros(10)  # quat (4) gyro (3) acc (3)
        self._ft = {name: np.zeros(6) for name in FT_SENSORS}
        self._base_pose = np.zeros(7)  # x y z qw qx qy qz
        self._base_twist = np.zeros(6)  # v and w of the Waist, both in the Waist frame
        self._rot = np.zeros(9)
        self._external: dict[int, np.ndarray] = {}  # body id -> [force, torque] in world, at the body's origin
        self._lever = np.zeros(3)
        self._moment = np.zeros(3)
        self.reset()

    @property
    def time(self) -> float:
        return self.steps * self.dt

    @property
    def time_ns(self) -> int:
        """Simulation time as integer nanoseconds (exact, for stamps)."""
        return self.steps * round(self.dt * 1e9)

    # ---- state changes -------------------------------------------------------------------------------------
    def reset(self, joint_positions=None) -> None:
        """Time 0, at rest, in `joint_positions` (default: the homing posture), standing on flat ground.

        The base keeps the identity orientation at x = y = 0 and is raised so that the lowest robot geom
        (a sole, for any standing posture) just touches z = 0: no initial penetration, no drop.
        """
        m, d, lay = self.model, self.data, self.layout
        mujoco.mj_resetData(m, d)
        q = self.description.home if joint_positions is None else np.asarray(joint_positions, dtype=float)
        if q.shape != self.q.shape or not np.isfinite(q).all():
            raise ValueError(f"reset needs {self.q.size} finite joint positions")
        d.qpos[lay.base_qpos_adr:lay.base_qpos_adr + 7] = (0, 0, 0, 1, 0, 0, 0)
        d.qpos[lay.qpos_adr] = q
        mujoco.mj_kinematics(m, d)
        d.qpos[lay.base_qpos_adr + 2] = -self._lowest_point()
        mujoco.mj_forward(m, d)
        self.steps = 0
        self.tau[:] = 0.0
        self._external.clear()
        self._read_joints()

    def _lowest_point(self) -> float:
        """Lowest z over the robot's collision boxes (after mj_kinematics)."""
        m, d = self.model, self.data
        lowest = np.inf
        for g in self.layout.robot_collision_geoms:
            rot = d.geom_xmat[g].reshape(3, 3)
            lowest = min(lowest, d.geom_xpos[g, 2] - float(np.abs(rot[2]) @ m.geom_size[g]))
        return lowest

    def step(self, tau) -> None:
        """Apply `tau` (project's joint order, clamped to the effort limits) for one timestep."""
        np.clip(tau, -self.effort_limit, self.effort_limit, out=self.tau)
        self._ctrl_view[:] = self.tau
        if self._external:
            self._apply_external()
        mujoco.mj_step2(self.model, self.data)
        mujoco.mj_step1(self.model, self.data)
        self.steps += 1
        self._read_joints()

    def set_external_wrench(self, body: str, wrench) -> None:
        """Push the robot: [force (N), torque (N m)] in world axes, applied at the origin of `body` (a link of
        the URDF) in every step from now on, until replaced; an all-zero wrench removes it. ValueError for an
        unknown body, the world, or a wrench that is not 6 finite numbers."""
        try:
            b = self.model.body(body).id
        except KeyError:
            raise ValueError(f"unknown body {body!r}") from None
        if b == 0:
            raise ValueError("the world cannot be pushed")
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,) or not np.isfinite(w).all():
            raise ValueError("a wrench is 6 finite numbers: force, torque")
        if not w.any():
            self._external.pop(b, None)
            self.data.xfrc_applied[b] = 0.0
        else:
            self._external[b] = w.copy()

    def _apply_external(self) -> None:
        """MuJoCo applies xfrc_applied's force at the body's centre of mass: add the moment that moves it to the
        body's origin (the present kinematics: mj_step1 of the last step computed them)."""
        d = self.data
        for b, w in self._external.items():
            xfrc = d.xfrc_applied[b]
            xfrc[:3] = w[:3]
            np.subtract(d.xpos[b], d.xipos[b], out=self._lever)
            mujoco.mju_cross(self._moment, self._lever, w[:3])
            np.add(w[3:], self._moment, out=xfrc[3:])

    def _read_joints(self) -> None:
        np.take(self.data.qpos, self.layout.qpos_adr, out=self.q)
        np.take(self.data.qvel, self.layout.dof_adr, out=self.qdot)

    # ---- readings (preallocated, overwritten on the next call) ----------------------------------------------
    def imu(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(orientation of imu_link in world (w x y z), angular velocity, specific force), both in imu_link."""
        lay, sd = self.layout, self.data.sensordata
        self._imu[0:4] = sd[lay.imu_quat_adr:lay.imu_quat_adr + 4]
        self._imu[4:7] = sd[lay.imu_gyro_adr:lay.imu_gyro_adr + 3]
        self._imu[7:10] = sd[lay.imu_acc_adr:lay.imu_acc_adr + 3]
        return self._imu[0:4], self._imu[4:7], self._imu[7:10]

    def wrench(self, name: str) -> np.ndarray:
        """[force, torque] that the distal side (foot or hand and what touches it) exerts on the robot through
        sensor `name`, in the sensor frame. MuJoCo reports the proximal side's action on the distal subtree,
        so this is its negative (Newton's third law); standing, the ankles' F_z are positive."""
        force_adr, torque_adr = self.layout.ft_adr[name]
        sd, out = self.data.sensordata, self._ft[name]
        np.negative(sd[force_adr:force_adr + 3], out=out[0:3])
        np.negative(sd[torque_adr:torque_adr + 3], out=out[3:6])
        return out

    def base_pose(self) -> np.ndarray:
        """Ground truth [x y z qw qx qy qz] of the Waist in world."""
        a = self.layout.base_qpos_adr
        self._base_pose[:] = self.data.qpos[a:a + 7]
        return self._base_pose

    def base_twist(self) -> np.ndarray:
        """Ground truth [v, w] of the Waist, both expressed in the Waist frame (REP 105 odometry twist)."""
        a = self.layout.base_dof_adr
        qvel = self.data.qvel
        mujoco.mju_quat2Mat(self._rot, self.data.qpos[self.layout.base_qpos_adr + 3:self.layout.base_qpos_adr + 7])
        # freejoint qvel: linear velocity in world, angular velocity already in the body frame
        mujoco.mju_mulMatTVec3(self._base_twist[0:3], self._rot, qvel[a:a + 3])
        self._base_twist[3:6] = qvel[a + 3:a + 6]
        return self._base_twist

    def bias_torques(self) -> np.ndarray:
        """MuJoCo's bias forces (gravity, Coriolis) at the joints, project's order (allocates: for tests/tools)."""
        return self.data.qfrc_bias[self.layout.dof_adr].copy()

    def body_pose(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation matrix) of a URDF link in world (copies: for tests/tools)."""
        b = self.model.body(body).id
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()
