"""Quaternion and pose arithmetic shared by the packages above this one (x y z w order, as in ROS messages and
pinocchio's XYZQUAT): the one Hamilton product of the project, roll-pitch-yaw, pose offsets, rotation angles."""
from __future__ import annotations

import math

import numpy as np


def quat_multiply(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of quaternions given as (x, y, z, w); a plain tuple (no numpy: it runs per
    IMU sample in the impedance nodes)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """x y z w of R = Rz(yaw) Ry(pitch) Rx(roll) (rotations about the fixed world axes: x, then y, then z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def offset_pose(position, quat_xyzw, offset) -> tuple[np.ndarray, np.ndarray]:
    """(position + d, q_delta * q) for offset = [dx, dy, dz, droll, dpitch, dyaw] in world axes."""
    p = np.asarray(position, dtype=float) + np.asarray(offset[:3], dtype=float)
    q = np.array(quat_multiply(quat_from_rpy(*offset[3:]), np.asarray(quat_xyzw, dtype=float)))
    return p, q / np.linalg.norm(q)


def rotation_angle(q1, q2) -> float:
    """Angle [rad] of the rotation between two unit quaternions."""
    d = abs(float(np.dot(q1, q2)))
    return 2.0 * math.acos(min(1.0, d))
