"""Record what a user of the graph can see (topics), in the coman process, for summaries and plots.

Runs an rclpy node on its own executor thread. Only reads topics: like any user, it never reaches into a node.
"""
from __future__ import annotations

import threading

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from coman_description import LIMBS, load_description


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class Recorder:
    """Subscribes to the graph's state topics and keeps time series as lists (converted on demand)."""

    def __init__(self, domain_id: int, name: str = "coman_recorder"):
        self.desc = load_description()
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self._lock = threading.Lock()
        self.series: dict[str, list] = {}
        qos = QoSProfile(depth=10)
        self.node.create_subscription(JointState, "/joint_states", self._on_joint_states, qos)
        self.node.create_subscription(Odometry, "/ground_truth/odom", self._on_odom, qos)
        for ft in ("l_ankle", "r_ankle"):
            self.node.create_subscription(WrenchStamped, f"/ft/{ft}", lambda m, k=ft: self._on_ft(k, m), qos)
        for limb in LIMBS:
            self.node.create_subscription(JointState, f"/impedance/{limb}/command",
                                          lambda m, k=limb: self._on_limb(k, m), qos)
        from coman_ros.run import make_executor

        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self.latest_joint_stamp = -1.0

    def _spin(self):
        # spin_once in a loop, not executor.spin(): see coman_ros.run (EventsExecutor.spin() in rclpy 7.1.6)
        try:
            while self._running and rclpy.ok(context=self.context):
                self.executor.spin_once(timeout_sec=0.1)
        except rclpy.executors.ExternalShutdownException:
            pass

    def _append(self, key, row):
        with self._lock:
            self.series.setdefault(key, []).append(row)

    def _on_joint_states(self, msg: JointState):
        t = stamp_s(msg)
        self.latest_joint_stamp = t
        if len(msg.position) == self.desc.n_joints:
            self._append("joint_states", np.concatenate(([t], msg.position, msg.velocity, msg.effort)))

    def _on_odom(self, msg: Odometry):
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        self._append("odom", np.array([stamp_s(msg), p.x, p.y, p.z, o.x, o.y, o.z, o.w]))

    def _on_ft(self, key, msg: WrenchStamped):
        f, tq = msg.wrench.force, msg.wrench.torque
        self._append(f"ft_{key}", np.array([stamp_s(msg), f.x, f.y, f.z, tq.x, tq.y, tq.z]))

    def _on_limb(self, limb, msg: JointState):
        self._append(f"limb_{limb}", np.concatenate(([stamp_s(msg)], msg.position, msg.effort)))

    def array(self, key) -> np.ndarray:
        with self._lock:
            rows = list(self.series.get(key, ()))
        return np.array(rows) if rows else np.zeros((0, 1))

    def wait_for(self, predicate, timeout_s: float, poll_s: float = 0.02) -> bool:
        import time

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(poll_s)
        return predicate()

    def close(self):
        self._running = False
        self._thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
