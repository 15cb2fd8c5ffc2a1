"""COMAN's description: the one place that says which joints, limbs, frames and limits the robot has.

Everything is read from the package's URDF (kinematics, dynamics, limits, armature) and SRDF (limbs, homing).
Joint order everywhere in the project is `RobotDescription.joint_names`: the SRDF limbs in their declared order
(waist, right_leg, left_leg, right_arm, left_arm), each limb root to tip.
"""
from coman_description.robot import (
    FT_SENSORS,
    IMU_FRAME,
    LIMBS,
    RobotDescription,
    build_pinocchio_model,
    load_description,
    model_joint_index,
    srdf_path,
    urdf_path,
)

__all__ = [
    "FT_SENSORS",
    "IMU_FRAME",
    "LIMBS",
    "RobotDescription",
    "build_pinocchio_model",
    "load_description",
    "model_joint_index",
    "srdf_path",
    "urdf_path",
]
