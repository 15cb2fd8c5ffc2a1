"""Quaternion arithmetic shared by the packages above this one (x y z w order, as in ROS messages and
pinocchio's XYZQUAT): the one Hamilton product of the project."""
from __future__ import annotations


def quat_multiply(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of quaternions given as (x, y, z, w); a plain tuple (no numpy: it runs per
    IMU sample in the impedance nodes)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)
