"""Benchmark: how far 2 s of /cmd_vel at 0.02 m/s (wall time, 50 Hz, like a joystick) move the right wrist
through teleop_node, the IK and the robot, in the graph of `coman up` (paced by default, `--mode`).

The IK integrates the velocity reference over robot time, so the distance is 4 cm only when robot time keeps
up with the wall clock: the figure is the real-time factor seen by an operator. Printed per trial: the wrist's
displacement in the IK's reference (/cartesian/r_wrist/current_reference) and in the measured robot (forward
kinematics of /joint_states on the base of /ground_truth/odom, world frame), 1 s of robot time after the
twist stopped, and the real-time factor over the twist.

    .venv/bin/python bench/teleop_distance.py [--mode paced|realtime|lockstep] [--trials 3]
"""
from __future__ import annotations

import argparse
import random
import tempfile
import time
from pathlib import Path

import numpy as np

SPEED_M_S = 0.02
DURATION_S = 2.0
RATE_HZ = 50.0


def wrist_position(joints: np.ndarray, base: np.ndarray) -> np.ndarray:
    """World position of the r_wrist frame for joint positions (project order) on base [x y z qx qy qz qw]."""
    import pinocchio as pin

    from coman_description import build_pinocchio_model, model_joint_index

    model = wrist_position.model = getattr(wrist_position, "model", None) or build_pinocchio_model()
    data = model.createData()
    idx_q, _ = model_joint_index(model)
    q = pin.neutral(model)
    q[idx_q] = joints
    q[:7] = base
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId("r_wrist")].translation.copy()


class Probe:
    """What the figure needs and no more (a full recorder of the 1 kHz topics would take CPU from the graph and
    slow it down): the IK's current r_wrist reference (50 Hz) and, when asked, the newest joint state and
    odometry (sampled, depth 1)."""

    def __init__(self, domain: int):
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState

        from coman_bringup.background import BackgroundNode
        from coman_ros.cdr import JointStateDecoder
        from coman_ros.qos import sensor_qos
        from coman_ros.sampled import InputSampler

        self.bg = BackgroundNode(domain, "teleop_distance")
        self.refs: list = []
        self.bg.node.create_subscription(PoseStamped, "/cartesian/r_wrist/current_reference", self._on_ref, 10)
        sampler = InputSampler(self.bg.node)
        self._js = sampler.subscribe(JointState, "/joint_states", 1, raw=True)
        self._odom = sampler.subscribe(Odometry, "/ground_truth/odom", sensor_qos(), raw=True)
        self._decoder = JointStateDecoder()
        self.bg.start_spinning()

    def _on_ref(self, msg) -> None:
        p = msg.pose.position
        self.refs.append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, p.x, p.y, p.z))

    def robot(self):
        """(robot time, measured r_wrist position) of the newest joint state, or None."""
        from coman_ros.cdr import decode_odometry

        js, odom = self._js.take(), self._odom.take()
        if js is None or odom is None:
            return None
        state, base = self._decoder.decode(js), decode_odometry(odom)
        return state.stamp_ns * 1e-9, wrist_position(state.position, np.r_[base.position, base.orientation])

    def wait_robot(self, timeout_s: float = 30.0):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            got = self.robot()
            if got is not None:
                return got
            time.sleep(0.002)
        raise SystemExit("no /joint_states")


def main() -> None:
    from geometry_msgs.msg import Twist
    from rclpy.qos import QoSProfile

    from coman_bringup.env import apply_to_this_process
    from coman_bringup.graph_start import start_robot
    from coman_bringup.processes import Graph

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", default="paced", choices=("paced", "realtime", "lockstep"))
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--domain", type=int, default=None)
    args = parser.parse_args()
    domain = args.domain if args.domain is not None else random.randint(120, 200)
    run_dir = Path(tempfile.mkdtemp(prefix="coman-teleop-"))
    apply_to_this_process(domain, run_dir / "ros_logs")
    probe = Probe(domain)
    cmd = probe.bg.node.create_publisher(Twist, "/cmd_vel", QoSProfile(depth=10))
    rows = []
    with Graph(domain, run_dir) as graph:
        start_robot(graph, args.mode, ik=True)
        graph.add("teleop", "teleop_node", (), {"task": "r_wrist"})
        if not probe.bg.wait_for(lambda: len(probe.refs) > 10 and cmd.get_subscription_count() > 0, 180.0):
            raise SystemExit(f"the IK or teleop_node did not start; logs in {run_dir}")
        for trial in range(args.trials):
            time.sleep(1.0)
            t0, wrist0 = probe.wait_robot()
            ref0 = np.array(probe.refs[-1][1:])
            wall0 = time.monotonic()
            msg = Twist()
            msg.linear.x = SPEED_M_S * (1.0 if trial % 2 == 0 else -1.0)
            while time.monotonic() - wall0 < DURATION_S:
                cmd.publish(msg)
                time.sleep(1.0 / RATE_HZ)
            cmd.publish(Twist())  # released
            t1, _ = probe.wait_robot()
            while True:  # 1 s of robot time to settle
                t, wrist1 = probe.wait_robot()
                if t >= t1 + 1.0:
                    break
                time.sleep(0.01)
            ref1 = np.array(probe.refs[-1][1:])
            row = float(np.linalg.norm(ref1 - ref0)), float(np.linalg.norm(wrist1 - wrist0)), (t1 - t0) / DURATION_S
            rows.append(row)
            print(f"trial {trial + 1}: r_wrist moved {100 * row[0]:.2f} cm (IK reference), {100 * row[1]:.2f} cm "
                  f"(measured robot); real-time factor over the twist {row[2]:.2f}", flush=True)
    probe.bg.close()
    ref, robot, rtf = (np.median([r[k] for r in rows]) for k in range(3))
    print(f"{args.mode}: median of {len(rows)}: {100 * ref:.2f} cm (reference), {100 * robot:.2f} cm (robot) for the "
          f"{100 * SPEED_M_S * DURATION_S:.0f} cm asked (target +-25 %: 3-5 cm); RTF {rtf:.2f}")


if __name__ == "__main__":
    main()
