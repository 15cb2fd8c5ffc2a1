"""The QoS of the graph's sensor streams (/imu/data, /ft/*): best effort, as ROS sensor drivers publish
(rclpy's qos_profile_sensor_data). A sample lost on the way is replaced by the next one a
millisecond later, and a reliable writer costs the bridge twice as much per publish with a matched reader
(docs/benchmarks.md); its publishes were half of its CPU. A subscriber must be best effort as well (a reliable
reader does not match a best-effort writer; `ros2 topic echo` and rosbag2 adapt to the writer by themselves).
/joint_states, the limbs' commands and the IK's solutions stay reliable: the lockstep protocol matches on them.
So does /ground_truth/odom, which is for evaluation: a bag of the demo must hold every sample (best effort, a
fresh clone's bag missed two in its first 20 ms, and the /tf built from it had a hole).
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def sensor_qos(depth: int = 1) -> QoSProfile:
    """Best effort, volatile, keep last `depth`."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
