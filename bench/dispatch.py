"""Benchmark: the wake-up and dispatch path of a 1 kHz control input, per message, in a subscriber process.

One process publishes a 29-joint sensor_msgs/JointState as serialized bytes at 1 kHz; a second one receives it
through one of these paths and the CPU it uses per message is printed (user+system, /proc, over the window):

- `events-typed`: EventsExecutor callback with a typed subscription (what the nodes did before the wire layer);
- `events-raw`: EventsExecutor callback with `raw=True` (the callback gets the bytes);
- `waitset`: a loop of our own on rclpy's WaitSet, taking the bytes (coman_ros.loop's path), with the
  node's executor polled for services every 10 ms;
- `waitset-spin`: the same, the executor polled once per message (`spin_once(0)` each tick).

    .venv/bin/python bench/dispatch.py [--seconds 10] [--paths events-typed,events-raw,waitset,waitset-spin]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PATHS = ("events-typed", "events-raw", "waitset", "waitset-spin")
CLK = os.sysconf("SC_CLK_TCK")


def _cpu_s() -> float:
    fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK


def publisher(seconds: float) -> None:
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("dispatch_pub")
    pub = node.create_publisher(JointState, "/dispatch/js", 1)
    msg = JointState(name=[f"Joint{i:02d}" for i in range(29)], position=[0.0] * 29, velocity=[0.0] * 29,
                     effort=[0.0] * 29)
    data = serialize_message(msg)
    while pub.get_subscription_count() == 0:
        time.sleep(0.01)
    time.sleep(0.5)
    nxt, end = time.monotonic(), time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(data)
        nxt += 0.001
        time.sleep(max(0.0, nxt - time.monotonic()))
    node.destroy_node()
    rclpy.try_shutdown()


def subscriber(path: str, seconds: float) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("dispatch_sub")
    executor = EventsExecutor()
    executor.add_node(node)
    count = [0]

    def on_message(_msg):
        count[0] += 1

    if path.startswith("events"):
        node.create_subscription(JointState, "/dispatch/js", on_message, 1, raw=path == "events-raw")
    else:
        wire = rclpy.create_node("dispatch_sub_wire", use_global_arguments=False, start_parameter_services=False,
                                 enable_rosout=False)
        sub = wire.create_subscription(JointState, "/dispatch/js", on_message, 1, raw=True)
        wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
    # wait for the first message, then measure over the window
    start = None
    next_poll = 0.0
    while True:
        if path.startswith("events"):
            executor.spin_once(timeout_sec=0.05)
        else:
            wait_set.clear_entities()
            wait_set.add_subscription(sub.handle)
            wait_set.wait(10_000_000)
            if wait_set.is_ready("subscription", 0):
                with sub.handle:
                    taken = sub.handle.take_message(JointState, True)
                if taken is not None:
                    on_message(taken[0])
            now = time.monotonic()
            if path == "waitset-spin" or now >= next_poll:
                executor.spin_once(timeout_sec=0.0)
                next_poll = now + 0.01
        if start is None and count[0] > 0:
            start, count[0], cpu0 = time.monotonic(), 0, _cpu_s()
        if start is not None and time.monotonic() - start >= seconds:
            break
    wall, cpu = time.monotonic() - start, _cpu_s() - cpu0
    print(f"{path:14s} {count[0] / wall:7.0f} msg/s  CPU {100 * cpu / wall:5.1f} % of a core  "
          f"{1e6 * cpu / max(count[0], 1):6.1f} us per message")
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--paths", default=",".join(PATHS))
    ap.add_argument("--role", help=argparse.SUPPRESS)
    ap.add_argument("--path", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == "pub":
        return publisher(args.seconds + 3.0)
    if args.role == "sub":
        return subscriber(args.path, args.seconds)
    from coman_bringup.env import graph_env

    env = graph_env(domain_id=96, log_dir=tempfile.mkdtemp(prefix="coman-dispatch-"))
    me = [sys.executable, os.path.abspath(__file__), "--seconds", str(args.seconds)]
    print(f"1 kHz JointState (29 joints) as bytes; CPU of the subscriber process, {args.seconds:g} s windows")
    for path in args.paths.split(","):
        if path not in PATHS:
            raise SystemExit(f"unknown path {path!r}: one of {', '.join(PATHS)}")
        pub = subprocess.Popen(me + ["--role", "pub"], env=env)
        subprocess.run(me + ["--role", "sub", "--path", path], env=env, check=True)
        pub.wait()


if __name__ == "__main__":
    main()
