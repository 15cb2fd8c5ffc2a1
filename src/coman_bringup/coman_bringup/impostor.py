"""A host that must not command the robot (docs/faults.md, allow-list): it publishes desired joints and a wrist
reference the robot would obey, marked so that a probe recognises them, and reports what it matched.

    python -m coman_bringup.impostor DURATION_S

/cartesian/solution: every joint 0.3 rad from home, header.frame_id "impostor"; /cartesian/r_wrist/reference:
a pose 1 m in front of the robot. 50 Hz each. On exit it prints the largest number of subscribers it matched.
"""
from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from coman_description import load_description

MARK = "impostor"
OFFSET_RAD = 0.3


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    duration = float(argv[0]) if argv else 5.0
    desc = load_description()
    rclpy.init()
    node = rclpy.create_node(MARK)
    solution_pub = node.create_publisher(JointState, "/cartesian/solution", 1)
    reference_pub = node.create_publisher(PoseStamped, "/cartesian/r_wrist/reference", 10)
    solution = JointState()
    solution.header.frame_id = MARK
    solution.name = list(desc.joint_names)
    solution.position = [float(v) + OFFSET_RAD for v in desc.home]
    reference = PoseStamped()
    reference.header.frame_id = "world"
    reference.pose.position.x, reference.pose.orientation.w = 1.0, 1.0
    matched, sent = 0, 0
    end = time.monotonic() + duration
    while time.monotonic() < end:
        solution_pub.publish(solution)
        reference_pub.publish(reference)
        sent += 1
        matched = max(matched, solution_pub.get_subscription_count() + reference_pub.get_subscription_count())
        rclpy.spin_once(node, timeout_sec=0.02)
    print(f"impostor: {sent} pairs sent, at most {matched} subscriber(s) matched", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
