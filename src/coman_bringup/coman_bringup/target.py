"""`coman target <task> --dx 0.05 ...`: one pose reference for a task of the IK, relative to where it is now.

Waits for /cartesian/<task>/current_reference (the reference the IK tracks), adds the offset (a translation
in world axes; a rotation roll-pitch-yaw about the world axes through the task's point), publishes the result
as a PoseStamped in `world` on /cartesian/<task>/reference, waits until the IK has acknowledged it, and exits
(with --wait: once the tracked reference has arrived at the target).
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

from coman_bringup.teleop import TASKS
from coman_description.quaternion import offset_pose, rotation_angle


# ---------------------------------------------------------------------------------------------- the command
def run(task: str, offset, domain: int | None = None, timeout_s: float = 10.0, wait: bool = False,
        tolerance_m: float = 1e-3, tolerance_rad: float = 0.01, out=print) -> int:
    """Send the relative target; 0 on success, 1 if no IK answered within `timeout_s`, 2 on bad input."""
    if task not in TASKS:
        out(f"coman target: unknown task {task!r} (one of {', '.join(TASKS)})")
        return 2
    offset = [float(v) for v in offset]
    if not all(math.isfinite(v) for v in offset):
        out("coman target: offsets must be finite numbers")
        return 2
    if task == "com" and any(offset[3:]):
        out("coman target: the com has a position only; --droll/--dpitch/--dyaw do not apply")
        return 2

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile

    from coman_bringup.env import apply_to_this_process
    from coman_ros.run import make_executor

    domain = int(domain if domain is not None else os.environ.get("ROS_DOMAIN_ID", 0))
    apply_to_this_process(domain)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("coman_target", context=context)
    executor = make_executor(context)
    executor.add_node(node)
    latest = {}
    node.create_subscription(PoseStamped, f"/cartesian/{task}/current_reference",
                             lambda m: latest.__setitem__("msg", m), QoSProfile(depth=1))
    pub = node.create_publisher(PoseStamped, f"/cartesian/{task}/reference", QoSProfile(depth=10))

    def spin_until(predicate, seconds) -> bool:
        deadline = time.monotonic() + seconds
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    try:
        if not spin_until(lambda: "msg" in latest, timeout_s):
            hint = f" (a sole has one only while it is /wbc's swing_foot: swing_foot:={task})" \
                if task in ("l_sole", "r_sole") else ""
            out(f"coman target: no /cartesian/{task}/current_reference within {timeout_s:g} s on domain {domain}: "
                f"is the IK running (coman up)?{hint}")
            return 1
        if not spin_until(lambda: pub.get_subscription_count() > 0, timeout_s):
            out(f"coman target: nobody subscribes /cartesian/{task}/reference (the IK stopped?)")
            return 1
        cur = latest["msg"]
        p0 = np.array([cur.pose.position.x, cur.pose.position.y, cur.pose.position.z])
        o = cur.pose.orientation
        q0 = np.array([o.x, o.y, o.z, o.w])
        p, q = offset_pose(p0, q0, offset)
        msg = PoseStamped()
        msg.header.stamp = cur.header.stamp
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        pub.publish(msg)
        acked = pub.wait_for_all_acked(rclpy.duration.Duration(seconds=timeout_s))
        out(f"coman target: {task} from ({p0[0]:.4f}, {p0[1]:.4f}, {p0[2]:.4f}) to "
            f"({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) [world]" + ("" if acked else "; delivery not acknowledged"))
        if not acked:
            return 1
        if wait:
            def arrived():
                m = latest["msg"]
                pos = np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])
                mo = m.pose.orientation
                ok_rot = task == "com" or rotation_angle([mo.x, mo.y, mo.z, mo.w], q) <= tolerance_rad
                return np.linalg.norm(pos - p) <= tolerance_m and ok_rot

            if not spin_until(arrived, timeout_s):
                out(f"coman target: the reference of {task} did not arrive within {timeout_s:g} s")
                return 1
            out(f"coman target: {task} reference arrived")
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
