"""The `coman` command: start the graph, run the headless demo, report.

  coman up     [--mode paced|realtime|lockstep] [--no-ik] [--viewer] [--cartesian-stiffness]
                                                                  start the graph, show who is alive, Ctrl-C stops
  coman demo   [--video F.mp4] [--bag DIR] [--out DIR] [--no-ik]  the paper's experiment, summary.json + plots
  coman fault-test [--cycles N] [--faults ik,limb,bridge,offboard] IK restarts, a cut link, a failed limb, a
                                                                  bridge restart, the allow-list: a table
  coman teleop                                                    keyboard teleoperation of a wrist, foot or the CoM
  coman target r_wrist --dx 0.05                                  one reference relative to the current one
  coman push   [--cases stiff,soft,anisotropic] [--axes x,y,z]    Cartesian stiffness at the wrist, checked by pushing it
  coman fuzz   [--examples N] [--flood-seconds S] [--seed K]      malformed data on every input, summary table

Every node runs in its own process with the graph environment of coman_bringup.env.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from coman_bringup.graph_start import new_run_dir, start_robot, stop_on_signals
from coman_ros.stamp import stamp_seconds


class _RobotClockWatch:
    """The robot's clock as `coman up` sees it (/clock, 100 Hz of robot time): the real-time factor per window;
    and the IK pair's states (ik_supervisor's /diagnostics), for `--standby`."""

    def __init__(self, domain: int, log_dir: Path):
        import rclpy
        from rosgraph_msgs.msg import Clock

        from coman_bringup.env import apply_to_this_process

        apply_to_this_process(domain, log_dir)
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node("coman_up", context=self.context, start_parameter_services=False)
        self.robot_time = None
        self._window = None  # (wall, robot time) at the start of the current window
        self.node.create_subscription(Clock, "/clock", self._on_clock, 1)
        from diagnostic_msgs.msg import DiagnosticArray

        self.ik_states: dict[str, str] = {}  # IK name -> its state, as the supervisor reports it
        self._reported_states: dict[str, str] = {}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on_clock(self, msg) -> None:
        self.robot_time = stamp_seconds(msg.clock)

    def _on_diagnostics(self, msg) -> None:
        states = {s.name.split(": ", 1)[1]: s.message for s in msg.status if s.name.startswith("wbc_supervisor: ")}
        if states:
            self.ik_states = states

    def ik_report(self) -> str | None:
        """'IK: wbc_3 active, wbc_4 standby' when the pair's states changed, else None."""
        if not self.ik_states or self.ik_states == self._reported_states:
            return None
        self._reported_states = dict(self.ik_states)
        return "IK: " + ", ".join(f"{name} {state}" for name, state in self.ik_states.items())

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.1, end - time.monotonic())))

    def report(self) -> str | None:
        """'robot time, real-time factor' since the last report, None before the robot's clock runs."""
        if self.robot_time is None:
            return None
        now = time.monotonic()
        if self._window is None or self.robot_time < self._window[1]:  # first sample, or the bridge restarted
            self._window = (now, self.robot_time)
            return None
        wall, robot = now - self._window[0], self.robot_time - self._window[1]
        self._window = (now, self.robot_time)
        return f"t = {self.robot_time:.1f} s robot time, real-time factor {robot / wall:.2f}" if wall > 0 else None

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def cmd_up(args) -> int:
    from coman_bringup.processes import Graph

    domain = int(args.domain if args.domain is not None else os.environ.get("ROS_DOMAIN_ID", 0))
    run_dir = new_run_dir(args.out, "up")
    stop = stop_on_signals()
    with Graph(domain, run_dir) as graph:
        start_robot(graph, args.mode, {"viewer": args.viewer}, ik=not args.no_ik, limb_processes=args.limb_processes,
                    standby=args.standby)
        if args.cartesian_stiffness:
            graph.add_cartesian_stiffness()
        print(f"coman up: {args.mode} mode, domain {domain}, logs in {run_dir / 'logs'}  (Ctrl-C stops everything)")
        clock = _RobotClockWatch(domain, run_dir / "ros_logs")
        last, next_report = None, time.monotonic() + args.rtf_period
        try:
            while not stop["flag"]:
                status = graph.status()
                if status != last:
                    print("  " + "  ".join(f"{n}:{'up' if ok else 'DOWN'}" for n, ok in status.items()), flush=True)
                    last = status
                if not status["sim_bridge"]:
                    print("coman up: the bridge has stopped; stopping the graph")
                    break
                if args.restart_ik and "wbc" in status and not status["wbc"]:
                    print("coman up: the IK stopped; restarting it (the robot stands on its impedance nodes)")
                    graph.restart("wbc")
                clock.spin(0.5)
                line = clock.ik_report()
                if line:
                    print(f"  {line}", flush=True)
                if time.monotonic() >= next_report:
                    next_report += args.rtf_period
                    line = clock.report()
                    if line:
                        print(f"  {line}", flush=True)
        finally:
            clock.close()
        print("coman up: stopping ...")
    print("coman up: all processes stopped")
    return 0


def cmd_demo(args) -> int:
    from coman_bringup.demo import run_demo

    return run_demo(args)


def cmd_fault_test(args) -> int:
    from coman_bringup.fault_test import run_fault_test

    return run_fault_test(args)


def cmd_teleop(args) -> int:
    from coman_bringup.env import apply_to_this_process
    from coman_bringup.teleop_node import run_keyboard

    domain = int(args.domain if args.domain is not None else os.environ.get("ROS_DOMAIN_ID", 0))
    apply_to_this_process(domain)
    argv = ["coman teleop", "--ros-args", "-p", f"task:={args.task}", "-p", f"frame:={args.frame}"]
    return run_keyboard(argv, args.speed, args.turn, args.rate)


def cmd_target(args) -> int:
    from coman_bringup.target import run

    offset = (args.dx, args.dy, args.dz, args.droll, args.dpitch, args.dyaw)
    return run(args.task, offset, args.domain, timeout_s=args.timeout, wait=args.wait)


def cmd_push(args) -> int:
    from coman_bringup.push import run_push

    return run_push(args)

def cmd_fuzz(args) -> int:
    from coman_bringup.fuzz import main as run_fuzz

    return run_fuzz(args)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="coman", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    up = sub.add_parser("up", help="start the bridge and the impedance nodes; Ctrl-C stops them")
    up.add_argument("--mode", choices=("paced", "realtime", "lockstep"), default="paced",
                    help="paced (default): wall-clock pace, robot time waits for a slow host; realtime: "
                         "hardware-like timing; lockstep: each step waits for every limb (reproducible)")
    up.add_argument("--rtf-period", type=float, default=5.0, help="print the real-time factor this often [s]")
    up.add_argument("--viewer", action="store_true", help="open the MuJoCo viewer (needs a desktop)")
    up.add_argument("--no-ik", action="store_true", help="the robot only: bridge and impedance nodes")
    up.add_argument("--restart-ik", action="store_true", help="restart the IK whenever it dies")
    up.add_argument("--standby", action="store_true",
                    help="the IK as a pair: an active wbc_node and a hot standby that takes over when it dies "
                         "(ik_supervisor; docs/faults.md)")
    up.add_argument("--limb-processes", action="store_true",
                    help="one process per limb (isolated from each other, at several times the CPU) instead of the "
                         "five limbs' nodes in one process")
    up.add_argument("--cartesian-stiffness", action="store_true",
                    help="also start cartesian_stiffness_node (Cartesian stiffness requests, docs/impedance.md)")
    up.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)")
    up.add_argument("--out", default=None, help="where run folders go (default ./out)")
    up.set_defaults(func=cmd_up)
    demo = sub.add_parser("demo", help="headless demo scenario with summary and plots")
    from coman_bringup.demo import add_arguments

    add_arguments(demo)
    demo.set_defaults(func=cmd_demo)
    faults = sub.add_parser("fault-test", help="the faults the robot must survive, measured (docs/faults.md)",
                            description="See docs/faults.md.")
    from coman_bringup.fault_test import add_arguments as fault_arguments

    fault_arguments(faults)
    faults.set_defaults(func=cmd_fault_test)
    teleop = sub.add_parser("teleop", help="drive a wrist, a foot or the CoM with the keys of this terminal")
    teleop.add_argument("--task", default="r_wrist", choices=("l_wrist", "r_wrist", "l_sole", "r_sole", "com"))
    teleop.add_argument("--frame", default="world", help="frame of the key twists: world or a URDF frame")
    teleop.add_argument("--speed", type=float, default=0.05, help="linear speed of a key [m/s]")
    teleop.add_argument("--turn", type=float, default=0.2, help="angular speed of a key [rad/s]")
    teleop.add_argument("--rate", type=float, default=30.0, help="twists per second while a key is held [Hz]")
    teleop.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)")
    teleop.set_defaults(func=cmd_teleop)
    target = sub.add_parser("target", help="move a task of the IK by an offset from its current reference")
    target.add_argument("task", choices=("l_wrist", "r_wrist", "l_sole", "r_sole", "com"))
    for axis, unit in (("dx", "m"), ("dy", "m"), ("dz", "m"), ("droll", "rad"), ("dpitch", "rad"), ("dyaw", "rad")):
        target.add_argument(f"--{axis}", type=float, default=0.0, help=f"offset in world axes [{unit}]")
    target.add_argument("--timeout", type=float, default=10.0, help="wait this long for the IK [s]")
    target.add_argument("--wait", action="store_true", help="exit once the tracked reference reached the target")
    target.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 0)")
    target.set_defaults(func=cmd_target)
    push = sub.add_parser("push", help="request a Cartesian stiffness at r_wrist, push the wrist, compare deflections")
    from coman_bringup.push import add_arguments as add_push_arguments

    add_push_arguments(push)
    push.set_defaults(func=cmd_push)

    fuzz = sub.add_parser("fuzz", help="malformed data on every topic and parameter of the live graph; summary table")
    from coman_bringup.fuzz import add_arguments as fuzz_arguments

    fuzz_arguments(fuzz)
    fuzz.set_defaults(func=cmd_fuzz)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
