"""Benchmark: CPU per tick of one node process, fed at 1 kHz by a stand-in for the rest of the graph.

A driver process plays the bridge (the 29-joint /joint_states, /imu/data, four /ft/*, /ground_truth/odom per
step, as serialized bytes) and, for `--node bridge`, the five limbs (a command answering each state). The node
under test is the real one (`impedance_node` of a limb, `impedance_limbs` of all five with `--node limbs`,
`wbc_node`, or `sim_bridge_node`), from this checkout or from a git commit (`--baseline REF`, a temporary
worktree), alternately in one run. Printed: the node's CPU (user+system, /proc) per second, per message it
answered and per state answered (the limbs' process answers each state with one /impedance/command; with five,
one per limb, before coman_ros.limb_command), and its answers per second.

    .venv/bin/python bench/node_tick.py --node left_leg --seconds 10 --baseline af825e9 --rounds 2
    .venv/bin/python bench/node_tick.py --node limbs --seconds 10
    .venv/bin/python bench/node_tick.py --node wbc --seconds 10

Not the whole graph (bench/graph_realtime.py): one node at a time, so the figures are its own, not the
machine's contention.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("coman_description", "coman_ros", "coman_sim_bridge", "coman_impedance", "coman_wbc", "coman_bringup")
CLK = os.sysconf("SC_CLK_TCK")
NS = 1_000_000_000


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK


def drive(seconds: float, answer_limbs: bool) -> None:
    """The stand-in: the bridge's messages every 1 ms (the homing posture, at rest); counts the answers."""
    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, JointState

    from coman_description import FT_SENSORS, IMU_FRAME, LIMBS, load_description
    from coman_ros.cdr import (ImuEncoder, JointStateDecoder, JointStateEncoder, OdometryEncoder,
                               WrenchStampedEncoder)

    desc = load_description()
    rclpy.init()
    node = rclpy.create_node("tick_driver")
    js = JointStateEncoder(desc.joint_names)
    np.copyto(js.position, desc.home)
    imu = ImuEncoder(IMU_FRAME)
    imu.orientation[3] = 1.0
    wrenches = {name: WrenchStampedEncoder(frame) for name, frame in FT_SENSORS.items()}
    for w in wrenches.values():
        w.force[2] = 150.0
    odom = OdometryEncoder("world", "Waist")
    js_pub = node.create_publisher(JointState, "/joint_states", 1)
    imu_pub = node.create_publisher(Imu, "/imu/data", 1)
    ft_pubs = {name: node.create_publisher(WrenchStamped, f"/ft/{name}", 1) for name in FT_SENSORS}
    odom_pub = node.create_publisher(Odometry, "/ground_truth/odom", 1)
    answers = {"n": 0}
    decoder = JointStateDecoder()

    def on_answer(data):
        answers["n"] += 1

    # The limbs' commands: one topic for all (coman_ros.limb_command, one message per process), or one per limb in
    # trees before it (this driver runs on the tree under test's packages; asked of the tree's files, because the
    # checkout's editable install would find the module for any tree)
    import coman_ros

    if (Path(coman_ros.__file__).parent / "limb_command.py").exists():
        commands = {"/impedance/command": desc.joint_names}
    else:
        commands = {f"/impedance/{limb}/command": desc.limbs[limb] for limb in LIMBS}
    if not answer_limbs:  # the node's answers: a limb's commands or the IK's solutions
        for topic in commands:
            node.create_subscription(JointState, topic, on_answer, 10, raw=True)
        node.create_subscription(JointState, "/cartesian/solution", on_answer, 10, raw=True)
    limb_pubs = {topic: node.create_publisher(JointState, topic, 1) for topic in commands} if answer_limbs else {}
    limb_commands = {topic: JointStateEncoder(commands[topic]) for topic in limb_pubs}
    from rclpy.experimental import EventsExecutor

    executor = EventsExecutor()
    executor.add_node(node)
    # taken by hand, on a node no executor spins (an executor would take the states first)
    taker = rclpy.create_node("tick_driver_states")
    states = taker.create_subscription(JointState, "/joint_states", lambda d: None, 1, raw=True) \
        if answer_limbs else None
    t_ns = 0
    end = time.monotonic() + seconds
    next_step = time.monotonic()
    print("driving", flush=True)
    while time.monotonic() < end:
        if answer_limbs:  # the node is the bridge: answer the states it publishes
            with states.handle:
                taken = states.handle.take_message(JointState, True)
            if taken is not None:  # the bridge's "answer": a state it published
                answers["n"] += 1
                stamp = decoder.decode(taken[0]).stamp_ns
                for topic, pub in limb_pubs.items():
                    limb_commands[topic].set_stamp(stamp)
                    pub.publish(limb_commands[topic].data())
        else:
            t_ns += NS // 1000
            for enc in (imu, *wrenches.values(), odom):
                enc.set_stamp(t_ns)
            imu_pub.publish(imu.data())
            for name, pub in ft_pubs.items():
                pub.publish(wrenches[name].data())
            odom_pub.publish(odom.data())
            js.set_stamp(t_ns)
            js_pub.publish(js.data())
        next_step += 0.001
        executor.spin_once(timeout_sec=max(0.0, next_step - time.monotonic()))
    print(f"answers {answers['n']} {len(commands)}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def node_argv(tree: Path, node: str) -> list[str]:
    config = tree / "config"
    if node == "wbc":
        return [sys.executable, "-m", "coman_wbc.wbc_node", "--ros-args", "-r", "__node:=wbc", "--params-file",
                str(config / "wbc.yaml"), "-p", "seed_timeout_s:=0.5"]
    if node == "bridge":
        return [sys.executable, "-m", "coman_sim_bridge.sim_bridge_node", "--ros-args", "-r", "__node:=sim_bridge",
                "--params-file", str(config / "sim_bridge.yaml"), "-p", "mode:=realtime"]
    if node == "limbs":  # the five limbs' nodes in one process (coman_impedance.host)
        return [sys.executable, "-m", "coman_impedance.host", "--ros-args", "-r", "__ns:=/impedance",
                "--params-file", str(config / "impedance.yaml")]
    return [sys.executable, "-m", "coman_impedance.impedance_node", "--ros-args", "-r", "__ns:=/impedance", "-r",
            f"__node:={node}", "--params-file", str(config / "impedance.yaml"), "-p", f"limb:={node}"]


def run_once(label: str, tree: Path, args, env: dict) -> dict:
    env = dict(env)
    env["PYTHONPATH"] = os.pathsep.join(str(tree / "src" / p) for p in PACKAGES)
    proc = subprocess.Popen(node_argv(tree, args.node), env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(args.startup)  # imports and construction, not measured
    me = [sys.executable, os.path.abspath(__file__), "--role", "drive", "--seconds", str(args.seconds + 2.0),
          "--node", args.node]
    driver = subprocess.Popen(me, env=env, stdout=subprocess.PIPE, text=True)
    assert driver.stdout.readline().strip() == "driving"
    time.sleep(2.0)  # matching, the node's start-up ramp
    cpu0, w0 = cpu_seconds(proc.pid), time.perf_counter()
    time.sleep(args.seconds)
    cpu, wall = cpu_seconds(proc.pid) - cpu0, time.perf_counter() - w0
    answers, command_topics = (int(word) for word in driver.stdout.read().split()[-2:])
    driver.wait()
    proc.terminate()
    proc.wait()
    per_s = answers / (args.seconds + 2.0)
    ticks_per_s = per_s / (command_topics if args.node == "limbs" else 1)  # (before the one command topic, the
    # limbs' process answered a state with five messages)
    return {"label": label, "cpu_pct": 100 * cpu / wall, "answers_per_s": per_s,
            "us_per_answer": 1e6 * cpu / wall / per_s if per_s else float("nan"),
            "us_per_tick": 1e6 * cpu / wall / ticks_per_s if ticks_per_s else float("nan")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--node", default="left_leg", help="a limb, limbs (all five in one process), wbc or bridge")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--startup", type=float, default=6.0, help="wall time given to the node's start-up [s]")
    ap.add_argument("--baseline", default=None, metavar="REF")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--domain", type=int, default=94)
    ap.add_argument("--role", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "drive":
        return drive(args.seconds, args.node == "bridge")
    from coman_bringup.env import graph_env

    env = graph_env(args.domain, tempfile.mkdtemp(prefix="coman-tick-"))
    trees = {"this checkout": ROOT}
    worktree = None
    if args.baseline:
        worktree = Path(tempfile.mkdtemp(prefix="coman-baseline-")) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(worktree), args.baseline],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        trees[f"baseline {args.baseline}"] = worktree
    print(f"{args.node}: fed at 1 kHz; load before {os.getloadavg()[0]:.2f}")
    try:
        for _ in range(args.rounds):
            for label, tree in trees.items():
                r = run_once(label, tree, args, env)
                print(f"  [{label:24s}] CPU {r['cpu_pct']:5.1f} % of a core, {r['answers_per_s']:6.0f} answers/s, "
                      f"{r['us_per_answer']:6.0f} us of CPU per answer, {r['us_per_tick']:6.0f} per state answered",
                      flush=True)
    finally:
        if worktree is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(worktree)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


if __name__ == "__main__":
    main()
