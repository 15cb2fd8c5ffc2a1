"""The floating base for the IK, from the stance-foot kinematics and the IMU (never from ground truth).

Orientation: the IMU's (imu_link in world, through the fixed imu_link placement on the Waist).
Position: the IK's world frame is the floor frame at the midpoint of the soles in contact, so the base
position is what puts that midpoint at the origin at z = 0. In double support the feet do not move, so an IK
restarted later finds the same world frame.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from coman_description import IMU_FRAME, model_joint_index



class BaseEstimator:
    def __init__(self, model):
        self.model = model
        self.data = model.createData()
        self.idx_q, _ = model_joint_index(model)
        self._imu = model.getFrameId(IMU_FRAME)
        self._q = pin.neutral(model)

    def base_from_waist_orientation(self, joints: np.ndarray, R_world_waist: np.ndarray,
                                    stance_soles=("l_sole", "r_sole")) -> np.ndarray:
        """Full configuration (free-flyer + joints) for joint positions `joints` (project order)."""
        q = self._q
        q[:7] = (0, 0, 0, 0, 0, 0, 1)
        q[self.idx_q] = joints
        pin.framesForwardKinematics(self.model, self.data, q)
        # soles in the Waist frame (base at identity), then rotated into the world
        sole_ids = [self.model.getFrameId(s) for s in stance_soles]
        mid = np.mean([self.data.oMf[f].translation for f in sole_ids], axis=0)
        position = -R_world_waist @ mid
        out = q.copy()
        out[:3] = position
        out[3:7] = pin.Quaternion(R_world_waist).coeffs()
        return out

    def waist_orientation_from_imu(self, joints: np.ndarray, imu_quat_xyzw) -> np.ndarray:
        """R_world_waist from the IMU orientation (imu_link is rigidly mounted on the Waist)."""
        q = self._q
        q[:7] = (0, 0, 0, 0, 0, 0, 1)
        q[self.idx_q] = joints
        pin.framesForwardKinematics(self.model, self.data, q)
        R_waist_imu = self.data.oMf[self._imu].rotation
        x, y, z, w = imu_quat_xyzw
        R_world_imu = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        return R_world_imu @ R_waist_imu.T

    def estimate(self, joints, imu_quat_xyzw, stance_soles=("l_sole", "r_sole")) -> np.ndarray:
        R = self.waist_orientation_from_imu(joints, imu_quat_xyzw)
        return self.base_from_waist_orientation(joints, R, stance_soles)
