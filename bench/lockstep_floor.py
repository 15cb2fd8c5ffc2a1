"""Benchmark: the floor of the graph's loop on this machine, without any model, next to the real graph.

The floor: one "bridge" process publishes the bridge's seven messages per step (a 29-joint JointState, an Imu,
four WrenchStamped, an Odometry) with the project's wire layer (coman_ros.cdr encoders, raw publish) and N
"limb" processes wait on /joint_states with coman_ros.loop, take it raw, decode it, take their three sampled
inputs and answer with their own JointState command; no physics, no impedance law. In lockstep each step waits
for every limb's answer (the round trip through the processes); paced at 1 kHz it shows the CPU per process.

    .venv/bin/python bench/lockstep_floor.py --limbs 5 --seconds 10 [--lockstep]
    .venv/bin/python bench/lockstep_floor.py --limbs 5 --seconds 10 --lockstep --graph   # and the real graph

`--graph` runs the real graph (bridge + five impedance nodes, lockstep) after the floor, for the ratio.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CLK = os.sysconf("SC_CLK_TCK")
NS = 1_000_000_000


def _cpu_s() -> float:
    fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK


def bridge(n_limbs: int, seconds: float, lockstep: bool) -> None:
    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, JointState

    from coman_ros.cdr import (ImuEncoder, JointStateDecoder, JointStateEncoder, OdometryEncoder,
                               WrenchStampedEncoder)
    from coman_ros.loop import WaitLoop
    from coman_ros.run import make_executor
    from coman_ros.sampled import InputSampler

    rclpy.init()
    node = rclpy.create_node("floor_bridge")
    executor = make_executor()
    executor.add_node(node)
    names = [f"Joint{i:02d}" for i in range(29)]
    js = JointStateEncoder(names)
    others = [(node.create_publisher(Imu, "/floor/imu", 1), ImuEncoder("imu_link"))]
    others += [(node.create_publisher(WrenchStamped, f"/floor/ft{k}", 1), WrenchStampedEncoder("ft")) for k in range(4)]
    others += [(node.create_publisher(Odometry, "/floor/odom", 1), OdometryEncoder("world", "Waist"))]
    js_pub = node.create_publisher(JointState, "/floor/js", 1)
    sampler = InputSampler(node)
    commands = [sampler.subscribe(JointState, f"/floor/cmd{k}", 1, raw=True) for k in range(n_limbs)]
    decoders = [JointStateDecoder() for _ in commands]
    loop = WaitLoop(node, executor, commands)
    while any(s.handle.get_publisher_count() == 0 for s in commands) or js_pub.get_subscription_count() < n_limbs:
        loop.sleep(0.05)
    time.sleep(1.0)
    latest = [-1] * n_limbs
    t_ns = steps = 0
    wall0, cpu0 = time.perf_counter(), _cpu_s()
    next_step = wall0
    while time.perf_counter() - wall0 < seconds:
        t_ns += NS // 1000
        steps += 1
        for pub, enc in others:
            enc.set_stamp(t_ns)
            pub.publish(enc.data())
        js.set_stamp(t_ns)
        np.copyto(js.position, 0.001 * steps)
        js_pub.publish(js.data())
        if lockstep:
            deadline = time.perf_counter() + 0.05
            while min(latest) < t_ns and time.perf_counter() < deadline:
                for k, ready in enumerate(loop.wait(deadline - time.perf_counter())):
                    if ready:
                        data = commands[k].take()
                        if data is not None:
                            latest[k] = decoders[k].decode(data).stamp_ns
        else:
            next_step += 0.001
            loop.sleep(max(0.0, next_step - time.perf_counter()))
            for k, sampled in enumerate(commands):
                data = sampled.take()
                if data is not None:
                    latest[k] = decoders[k].decode(data).stamp_ns
    wall, cpu = time.perf_counter() - wall0, _cpu_s() - cpu0
    print(f"floor bridge: {steps / wall:.0f} steps/s ({'lockstep' if lockstep else 'paced at 1 kHz'}), "
          f"CPU {100 * cpu / wall:.0f} % of a core")
    node.destroy_node()
    rclpy.try_shutdown()


def limb(index: int, seconds: float) -> None:
    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import Imu, JointState

    from coman_ros.cdr import JointStateDecoder, JointStateEncoder, decode_imu, decode_wrench_stamped
    from coman_ros.loop import WaitLoop
    from coman_ros.run import make_executor
    from coman_ros.sampled import InputSampler

    rclpy.init()
    node = rclpy.create_node(f"floor_limb{index}")
    executor = make_executor()
    executor.add_node(node)
    sampler = InputSampler(node)
    js = sampler.subscribe(JointState, "/floor/js", 1, raw=True)
    imu = sampler.subscribe(Imu, "/floor/imu", 2, raw=True)
    feet = [sampler.subscribe(WrenchStamped, f"/floor/ft{k}", 2, raw=True) for k in range(2)]
    solution = sampler.subscribe(JointState, "/floor/solution", 1, raw=True)
    pub = node.create_publisher(JointState, f"/floor/cmd{index}", 1)
    command = JointStateEncoder([f"Joint{i:02d}" for i in range(6)])
    decoder = JointStateDecoder()
    loop = WaitLoop(node, executor, [js])
    answers = 0
    wall0, cpu0 = time.perf_counter(), None
    while time.perf_counter() - wall0 < seconds:
        if not loop.wait(0.05)[0]:
            continue
        data = js.take()
        if data is None:
            continue
        if cpu0 is None:
            wall0, cpu0 = time.perf_counter(), _cpu_s()
        msg = decoder.decode(data)
        solution.take()
        for sampled in [imu] + feet:
            sample = sampled.take()
            if sample is not None:
                (decode_imu if sampled is imu else decode_wrench_stamped)(sample)
        np.multiply(msg.position[:6], -100.0, out=command.effort)
        command.set_stamp(msg.stamp_ns)
        pub.publish(command.data())
        answers += 1
    wall = time.perf_counter() - wall0
    print(f"floor limb{index}: {answers} answers, CPU {100 * (_cpu_s() - (cpu0 or 0.0)) / wall:.0f} % of a core")
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--limbs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--lockstep", action="store_true")
    ap.add_argument("--graph", action="store_true", help="then the real graph in lockstep (bench/graph_realtime.py)")
    ap.add_argument("--role", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "bridge":
        return bridge(args.limbs, args.seconds, args.lockstep)
    if args.role and args.role.startswith("limb"):
        return limb(int(args.role[4:]), args.seconds + 8.0)
    from coman_bringup.env import graph_env

    env = graph_env(domain_id=95, log_dir=tempfile.mkdtemp(prefix="coman-floor-"))
    me = [sys.executable, os.path.abspath(__file__), "--limbs", str(args.limbs), "--seconds", str(args.seconds)]
    me += ["--lockstep"] if args.lockstep else []
    limbs = [subprocess.Popen(me + ["--role", f"limb{k}"], env=env) for k in range(args.limbs)]
    subprocess.run(me + ["--role", "bridge"], env=env, check=True)
    for proc in limbs:
        proc.wait()
    if args.graph:
        here = Path(__file__).resolve().parent
        subprocess.run([sys.executable, str(here / "graph_realtime.py"), "--mode", "lockstep", "--seconds",
                        str(args.seconds), "--latency-seconds", "0"], check=True)


if __name__ == "__main__":
    main()
