"""`coman demo`: the headless scenario. The full graph (bridge, five impedance processes, the IK) in lockstep:

  0 s      stand in double support, the IK holding its initial targets (the present poses)
  2 s      right wrist reference 10 cm forward (PoseStamped on /cartesian/r_wrist/reference)
  5 s      and back
  to the end: stand
Summary (printed and out/<run>/summary.json) and PNG plots of the run.
"""
from __future__ import annotations

import random
import threading
import time
from pathlib import Path

import numpy as np

WRIST_OUT_S, WRIST_BACK_S, WRIST_DX = 2.0, 5.0, 0.10


class _ReferenceClient:
    """Reads /cartesian/r_wrist/current_reference and sends references, as a user's program would."""

    def __init__(self, recorder):
        from geometry_msgs.msg import PoseStamped
        from rclpy.qos import QoSProfile

        self._PoseStamped = PoseStamped
        self.current = None
        node = recorder.node
        node.create_subscription(PoseStamped, "/cartesian/r_wrist/current_reference", self._on_current,
                                 QoSProfile(depth=1))
        self.publisher = node.create_publisher(PoseStamped, "/cartesian/r_wrist/reference", QoSProfile(depth=10))
        self._lock = threading.Lock()

    def _on_current(self, msg):
        with self._lock:
            self.current = msg

    def send_offset(self, origin, dx: float) -> None:
        msg = self._PoseStamped()
        msg.header.frame_id = "world"
        msg.pose = origin.pose
        msg.pose.position.x = origin.pose.position.x + dx
        self.publisher.publish(msg)


def run_demo(args) -> int:
    from copy import deepcopy

    from coman_bringup.cli import _run_dir, _stop_on_signals, start_robot
    from coman_bringup.env import apply_to_this_process
    from coman_bringup.processes import Graph
    from coman_bringup.recorder import Recorder
    from coman_bringup.report import frame_positions, plot_stand, stand_summary, write_summary

    domain = args.domain if args.domain is not None else random.randint(30, 90)
    run_dir = _run_dir(args.out, "demo")
    apply_to_this_process(domain, run_dir / "ros_logs")
    stop = _stop_on_signals()
    use_ik = not args.no_ik
    print(f"coman demo: headless, lockstep, {args.duration:.1f} s; IK {'on' if use_ik else 'off'}; "
          f"domain {domain}; output {run_dir}")
    events = []
    with Graph(domain, run_dir) as graph:
        rec = Recorder(domain)
        client = _ReferenceClient(rec) if use_ik else None
        try:
            start_robot(graph, "lockstep", ik=use_ik)
            if not rec.wait_for(lambda: rec.latest_joint_stamp > 0.0, timeout_s=60.0):
                print(f"coman demo: the simulation did not start; see the logs in {run_dir / 'logs'}")
                return 1
            if use_ik and not rec.wait_for(lambda: client.current is not None, timeout_s=30.0):
                print(f"coman demo: the IK did not come up; see {run_dir / 'logs' / 'wbc.log'}")
                return 1
            origin = deepcopy(client.current) if use_ik else None
            plan = [(WRIST_OUT_S, WRIST_DX, "r_wrist +10 cm"), (WRIST_BACK_S, 0.0, "r_wrist back")] if use_ik else []
            wall_start = time.monotonic()
            next_report = 1.0
            while rec.latest_joint_stamp < args.duration and not stop["flag"]:
                now = rec.latest_joint_stamp
                dead = [n for n, ok in graph.status().items() if not ok]
                if dead:
                    print(f"coman demo: process(es) died: {', '.join(dead)}; see {run_dir / 'logs'}")
                    break
                while plan and now >= plan[0][0]:
                    _, dx, label = plan.pop(0)
                    client.send_offset(origin, dx)
                    events.append((now, label))
                    print(f"  t = {now:5.2f} s: {label}", flush=True)
                if now >= next_report:
                    print(f"  t = {now:5.1f} s sim, {time.monotonic() - wall_start:5.1f} s wall", flush=True)
                    next_report += 1.0
                time.sleep(0.02)
            wall = time.monotonic() - wall_start
        finally:
            graph.stop_all()
            rec.close()
    extra = {"run_dir": str(run_dir), "domain_id": domain, "ik": use_ik}
    if use_ik and len(events) == 2:
        extra["r_wrist_reach_error_mm"] = _reach_error_mm(rec, events[0][0], events[1][0], frame_positions)
    summary = stand_summary(rec, wall, extra)
    write_summary(run_dir, summary)
    plots = plot_stand(rec, run_dir, events)
    print("coman demo: summary")
    for k, v in summary.items():
        print(f"  {k:24s} {v}")
    print("  plots: " + ", ".join(str(Path(p).name) for p in plots))
    return 0 if summary.get("fell") is False else 1


def _reach_error_mm(rec, t_out: float, t_back: float, frame_positions) -> float:
    """|simulated wrist displacement - 10 cm forward| just before the wrist is sent back."""
    js, odom = rec.array("joint_states"), rec.array("odom")
    picks = odom[[int(np.searchsorted(odom[:, 0], t_out)), int(np.searchsorted(odom[:, 0], t_back)) - 1]]
    wrist = frame_positions(js, picks, frames=("r_wrist",))["r_wrist"]
    return round(1e3 * float(np.linalg.norm(wrist[1] - wrist[0] - [WRIST_DX, 0.0, 0.0])), 3)
