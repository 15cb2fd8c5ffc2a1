"""Benchmark: the whole robot graph (bridge + five impedance processes) in realtime mode.

Prints the real-time factor, CPU per process (from /proc, user+system over the window) and the latency from
/joint_states to each limb's command (both received in this process: publish->receive hop included twice,
so it is an upper bound of the bridge->limb->bridge loop minus one hop).

    .venv/bin/python bench/graph_realtime.py [--seconds 20] [--executor events|single]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from coman_bringup.cli import start_robot
from coman_bringup.env import apply_to_this_process
from coman_bringup.processes import Graph
from coman_description import LIMBS

CLK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument("--domain", type=int, default=97)
    args = ap.parse_args()
    os.environ["COMAN_EXECUTOR"] = args.executor
    run_dir = Path(tempfile.mkdtemp(prefix="coman-bench-"))
    apply_to_this_process(args.domain, run_dir / "ros_logs")

    import rclpy
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    from coman_ros.run import make_executor

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=args.domain)
    node = rclpy.create_node("bench_probe", context=ctx)
    arrivals: dict[int, float] = {}
    latencies = {limb: [] for limb in LIMBS}
    stamps = []
    measuring = threading.Event()

    def key(msg):
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_js(msg):
        now = time.perf_counter()
        if measuring.is_set():
            arrivals[key(msg)] = now
            stamps.append((now, key(msg) * 1e-9))

    def on_cmd(limb, msg):
        now = time.perf_counter()
        t0 = arrivals.get(key(msg))
        if t0 is not None and measuring.is_set():
            latencies[limb].append(now - t0)

    qos = QoSProfile(depth=10)
    node.create_subscription(JointState, "/joint_states", on_js, qos)
    for limb in LIMBS:
        node.create_subscription(JointState, f"/impedance/{limb}/command", lambda m, k=limb: on_cmd(k, m), qos)
    ex = make_executor(ctx)
    ex.add_node(node)
    spinning = threading.Event()
    spinning.set()

    def spin():  # spin_once loop: EventsExecutor.spin() does not dispatch in rclpy 7.1.6 (see coman_ros.run)
        while spinning.is_set():
            ex.spin_once(timeout_sec=0.1)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()

    with Graph(args.domain, run_dir) as graph:
        start_robot(graph, "realtime")
        # warm-up: the simulation starts when every limb has answered
        deadline = time.monotonic() + 60
        measuring.set()
        while not stamps or stamps[-1][1] < 2.0:
            if time.monotonic() > deadline:
                raise SystemExit(f"graph did not start; logs in {run_dir}")
            time.sleep(0.1)
        stamps.clear()
        arrivals.clear()
        for v in latencies.values():
            v.clear()
        cpu0 = {n: cpu_seconds(p.pid) for n, p in graph.nodes.items()}
        w0 = time.perf_counter()
        time.sleep(args.seconds)
        wall = time.perf_counter() - w0
        cpu1 = {n: cpu_seconds(p.pid) for n, p in graph.nodes.items()}
        measuring.clear()
        sim = stamps[-1][1] - stamps[0][1]
        wall_span = stamps[-1][0] - stamps[0][0]
    spinning.clear()
    spinner.join(timeout=2.0)
    ex.shutdown()
    rclpy.try_shutdown(context=ctx)

    print(f"COMAN graph, realtime mode, executor={args.executor}, {args.seconds:.0f} s window, "
          f"{os.cpu_count()} cores")
    print(f"  real-time factor       {sim / wall_span:.3f}   (sim {sim:.2f} s over wall {wall_span:.2f} s)")
    print(f"  joint_states received  {len(stamps) / wall_span:.0f} Hz")
    print("  CPU per process (% of one core):")
    for n in graph.nodes:
        print(f"    {n:24s} {100 * (cpu1[n] - cpu0[n]) / wall:6.1f}")
    print("  /joint_states -> /impedance/<limb>/command latency [ms] (median / p99):")
    for limb, v in latencies.items():
        if v:
            a = 1e3 * np.array(v)
            print(f"    {limb:10s} {np.median(a):6.3f} / {np.percentile(a, 99):6.3f}   (n={len(a)})")


if __name__ == "__main__":
    main()
