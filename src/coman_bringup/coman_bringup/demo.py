"""`coman demo`: the paper's experiment and the use cases, headless, in one run (docs/demo.md).

The full graph (bridge, five impedance processes, the IK, the teleop node), in paced mode by default (`--mode`:
the wall clock's pace, robot time slowed, never the limbs starved, on a slow host); the demo drives
it only through topics and parameter services, as a user's program would:

  stand     double support, the IK holding its initial targets (the present poses)
  beta      posture_beta 1 -> 0.5 through /wbc's SetParameters service (the paper's experiment: the last
            level mixes the M(q)-weighted posture with the minimum effort, the gravity torques go down)
  wrist     the right wrist 10 cm forward through /cmd_vel (teleop_node -> /cartesian/r_wrist/velocity_reference)
            and back
  balance   CoM 70 % of the way to the right sole's centre (/cartesian/com/reference), swing_foot:=l_sole, CoM
            over the right sole, the left foot 5 cm up (/cartesian/l_sole/reference) and down, swing_foot:=none,
            CoM back to the middle
  restart   the wrist moving through /cmd_vel, kill -9 of the IK, 2 s on the impedance nodes alone, restart
            with the posture_beta it ran with (--restart-from-config: config/wbc.yaml's, then set again), the
            wrist back to where it was
Progress: one line per event and per second of robot time. Summary printed and written to
out/<run>/summary.json, the recorded series to series.npz, PNG plots. `--video F.mp4`: offscreen MP4 rendered
by the bridge's renderer process; `--bag DIR`: every topic as a ROS 2 bag (MCAP) by a recorder process, with
/tf, /tf_static and the task targets (/task_targets markers) it computes (coman_bringup.bag_scene), and the
bridge's /robot_description: Foxglove's 3D panel shows COMAN moving with its targets.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coman_ros.stamp import header_seconds as _stamp

PHASES = ("beta", "wrist", "balance", "restart")
WRIST_DX = 0.10  # the wrist goes 10 cm forward (world x)
REACHED_M = 3e-4  # a filtered reference within this of its target has arrived
REF_TIMEOUT_S = 10.0  # sim seconds a motion may take before the demo gives up on it
# The IK's CoM reference filter (wbc_node parameters, set at its start): slower than config/wbc.yaml's 0.1 m/s,
# 0.5 m/s^2, which make the compliant robot sway by +-10 mm about the target and peel the unloaded foot off the
# floor (measured; docs/demo.md)
IK_PARAMS = {"max_com_velocity": 0.05, "max_com_acceleration": 0.1}
NO_IK_DURATION_S = 10.0  # --no-ik without --duration: stand this long


# events marked on the plots (the marks of Demo.event), with short labels
PLOT_LABELS = {"beta": "beta 1 -> 0.5", "wrist_out": "wrist +10 cm", "wrist_back": "wrist back",
               "com_right": "CoM 70 % right", "swing": "swing_foot l_sole", "com_over": "CoM over r_sole",
               "lift": "lift", "down": "down", "swing_end": "double support", "com_back": "CoM back",
               "kill": "kill -9 IK", "restart": "restart IK"}


class DemoError(RuntimeError):
    """The scenario cannot go on (a process died, something did not happen in time); the run still reports."""


@dataclass
class Timing:
    """Sim-time durations of the scenario [s] and its set points."""
    stand: float = 2.0  # double support before the beta switch
    beta: float = 0.5  # posture_beta after the switch
    beta_settle: float = 2.0  # after the switch, before the next phase (tau_g 'after' = its last 0.5 s)
    wrist_speed: float = 0.10  # teleop speed [m/s] on /cmd_vel
    hold: float = 0.5  # pause at either end of a motion
    com_fraction: float = 0.7  # CoM shift in double support: this fraction of the way to the right sole's centre
    lift: float = 0.05  # swing foot rise [m]
    lift_hold: float = 1.0  # the foot stays up this long
    settle: float = 0.5  # after a CoM shift, a touchdown, a motion
    kill_after: float = 0.4  # kill -9 the IK this long into the wrist motion
    dead: float = 2.0  # the IK stays dead this long
    end: float = 1.0  # stand at the end


# ---------------------------------------------------------------------------------------------- helpers
def _pose_xyz(msg) -> np.ndarray:
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def ik_down_time(solutions: np.ndarray, n_before: int, kill_t: float) -> float:
    """Robot time without an IK: from the kill (`kill_t`) to the stamp of the restarted IK's first solution, the
    first row of the recorded `solutions` ([t, q_d...], in arrival order) after the `n_before` rows recorded
    before the restart. Not the newest row: by the time a wait for it returns, more may have arrived."""
    if len(solutions) <= n_before:
        raise ValueError(f"no solution recorded after the first {n_before}")
    return float(solutions[n_before, 0]) - kill_t


class Demo:
    """The scenario, step by step; every wait is on the robot's clock (paced and lockstep: the scenario is the same
    whatever the CPU, only its wall time changes)."""

    def __init__(self, graph, rec, timing: Timing, run_dir: Path, stop: dict, out=print):
        from geometry_msgs.msg import PoseStamped, Twist
        from rclpy.qos import QoSProfile

        from coman_bringup.parameter_client import ParameterSetter

        self.graph, self.rec, self.timing, self.run_dir, self.stop, self.out = graph, rec, timing, run_dir, stop, out
        self._PoseStamped, self._Twist = PoseStamped, Twist
        node = rec.node
        qos = QoSProfile(depth=10)
        self.cmd_vel = node.create_publisher(Twist, "/cmd_vel", qos)
        self.refs = {t: node.create_publisher(PoseStamped, f"/cartesian/{t}/reference", qos)
                     for t in ("com", "l_sole")}
        self.params = ParameterSetter(node, "/wbc")
        self.events: list[tuple[float, str]] = []
        self.marks: dict[str, float] = {}
        self.dead_ok: set[str] = set()
        self.wall_start = time.monotonic()
        self.next_report = 1.0
        self.restart: dict = {}
        self.beta_now = 1.0  # posture_beta the IK runs with (config/wbc.yaml until the beta phase)
        self.restart_with_running_params = True

    # ---- clock, progress, events -------------------------------------------------------------------------
    @property
    def now(self) -> float:
        return self.rec.latest_joint_stamp

    def event(self, label: str, mark: str | None = None, at: float | None = None) -> None:
        """Log and record `label` at robot time `at` (default: now)."""
        t = self.now if at is None else at
        self.events.append((t, label))
        if mark:
            self.marks[mark] = t
        self.out(f"  t = {t:6.3f} s  {label}")

    def _progress(self) -> None:
        now = self.now
        if now < self.next_report:
            return
        self.next_report = float(np.floor(now)) + 1.0
        rec = self.rec
        parts = [f"t = {np.floor(now):4.0f} s sim, {time.monotonic() - self.wall_start:6.1f} s wall"]
        odom = rec.array("odom")
        if len(odom):
            parts.append(f"pelvis z {odom[-1, 3]:.3f} m")
        ft = [rec.array(f"ft_{k}") for k in ("l_ankle", "r_ankle")]
        if all(len(f) for f in ft):
            parts.append(f"F_z l/r {ft[0][-1, 3]:5.0f}/{ft[1][-1, 3]:5.0f} N")
        errs = []
        for task in ("r_wrist", "com", "l_sole"):
            e = rec.array(f"error_{task}")
            if len(e) and e[-1, 0] > now - 0.1:
                errs.append(f"{task} {1e3 * np.linalg.norm(e[-1, 1:4]):.2f}")
        if errs:
            parts.append("err mm " + " ".join(errs))
        self.out("  " + " | ".join(parts), flush=True)

    def wait(self, until: float | None = None, cond=None, every=None, timeout_s: float = REF_TIMEOUT_S,
             what: str = "") -> None:
        """Until robot time `until`, or `cond()` is true (at most `timeout_s` of robot time, else DemoError);
        `every(now)` is called on each poll (e.g. a teleop command). Reports progress, watches the processes."""
        start = self.now
        last_progress_wall, last_sim = time.monotonic(), start
        while True:
            if self.stop["flag"]:
                raise DemoError("stopped by a signal")
            dead = [n for n, ok in self.graph.status().items() if not ok and n not in self.dead_ok]
            if dead:
                raise DemoError(f"process(es) died: {', '.join(dead)}; see {self.run_dir / 'logs'}")
            now = self.now
            self._progress()
            if cond is not None and cond():
                return
            if until is not None and now >= until:
                return
            if cond is not None and now - start > timeout_s:
                raise DemoError(f"{what or 'condition'}: not within {timeout_s:g} s of robot time")
            if now > last_sim:
                last_sim, last_progress_wall = now, time.monotonic()
            elif time.monotonic() - last_progress_wall > 60.0:
                raise DemoError("the robot's clock stopped for 60 s of wall time")
            if every is not None:
                every(now)
            time.sleep(0.005)

    def hold_for(self, seconds: float) -> None:
        self.wait(until=self.now + seconds)

    # ---- commands ---------------------------------------------------------------------------------------
    def set_param(self, name: str, value, label: str | None = None, mark: str | None = None) -> None:
        """Set a parameter of /wbc; the event is at the robot time the request was sent: the IK may apply it before
        the answer comes back (robot time goes on meanwhile), so the answer's time would be after its effect."""
        sent_at = self.now
        ok, reason = self.params.set(name, value)
        if not ok:
            raise DemoError(f"/wbc rejected {name} := {value}: {reason}")
        self.event(label or f"{name} := {value} (/wbc/set_parameters)", mark, at=sent_at)

    def latest_ref(self, task: str, after: float = -1.0):
        msg = self.rec.latest.get(f"reference_{task}")
        return msg if msg is not None and _stamp(msg) > after else None

    def wait_ref(self, task: str, after: float, what: str):
        self.wait(cond=lambda: self.latest_ref(task, after) is not None, timeout_s=REF_TIMEOUT_S, what=what)
        return self.latest_ref(task, after)

    def send_pose(self, task: str, xyz, orientation=None) -> None:
        msg = self._PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in xyz)
        if orientation is not None:
            msg.pose.orientation = orientation
        else:
            msg.pose.orientation.w = 1.0
        pub = self.refs[task]
        self.wait(cond=lambda: pub.get_subscription_count() > 0, what=f"a subscriber of /cartesian/{task}/reference")
        pub.publish(msg)

    def wait_arrived(self, task: str, target, what: str) -> None:
        """Until /cartesian/<task>/current_reference (the IK's filtered reference) is at `target`."""
        target = np.asarray(target, dtype=float)
        self.wait(cond=lambda: np.linalg.norm(_pose_xyz(self.rec.latest[f"reference_{task}"]) - target) < REACHED_M,
                  what=what)

    def twist(self, vx: float) -> None:
        msg = self._Twist()
        msg.linear.x = float(vx)
        self.cmd_vel.publish(msg)

    def drive_wrist_to(self, x_target: float, what: str) -> None:
        """Like a user on a joystick: /cmd_vel along x, proportional to what is left (at most wrist_speed),
        at 50 Hz of robot time, until the IK's r_wrist reference is within REACHED_M; then a zero twist."""
        speed, gain, period = self.timing.wrist_speed, 4.0, 0.02
        state = {"next": -1.0}

        def remaining():
            return x_target - _pose_xyz(self.rec.latest["reference_r_wrist"])[0]

        def command(now):
            if now >= state["next"]:
                state["next"] = now + period
                self.twist(float(np.clip(gain * remaining(), -speed, speed)))

        self.wait(cond=lambda: abs(remaining()) < REACHED_M, every=command, what=what)
        self.twist(0.0)

    # ---- phases -----------------------------------------------------------------------------------------
    def wait_for_teleop(self) -> None:
        self.wait(cond=lambda: self.cmd_vel.get_subscription_count() > 0
                  and self.rec.node.count_subscribers("/cartesian/r_wrist/velocity_reference") > 0,
                  timeout_s=30.0, what="teleop_node and the IK on /cmd_vel")

    def phase_beta(self) -> None:
        tm = self.timing
        self.set_param("posture_beta", float(tm.beta), f"posture_beta 1 -> {tm.beta:g} (/wbc/set_parameters)",
                       mark="beta")
        self.beta_now = float(tm.beta)
        self.hold_for(tm.beta_settle)
        self.marks["beta_settled"] = self.now

    def phase_wrist(self) -> None:
        tm = self.timing
        self.wait_for_teleop()
        x0 = _pose_xyz(self.rec.latest["reference_r_wrist"])[0]
        self.event(f"r_wrist +{100 * WRIST_DX:.0f} cm through /cmd_vel", mark="wrist_out")
        self.drive_wrist_to(x0 + WRIST_DX, "the wrist 10 cm forward")
        self.event("r_wrist out", mark="wrist_out_reached")
        self.hold_for(tm.hold)
        self.marks["wrist_out_end"] = self.now
        self.event("r_wrist back through /cmd_vel", mark="wrist_back")
        self.drive_wrist_to(x0, "the wrist back")
        self.event("r_wrist back")
        self.hold_for(tm.hold)

    def phase_balance(self) -> None:
        """Single support on the right foot, the left foot 5 cm up and down.

        The CoM goes first 70 % of the way to the right sole's centre in double support (the left foot keeps
        ~70 N, well above the impedance's stance threshold), then swing_foot:=l_sole (the IK anchors the right
        foot only and holds the left one as a task where it stands), then the rest of the way; the left foot
        unloads and its leg switches to its own gravity (ankle F/T below 20 N) before it is lifted."""
        from coman_bringup.support import support_geometry

        tm = self.timing
        com0 = _pose_xyz(self.latest_ref("com"))
        # the right sole's centre in the IK's world, from the IK's own desired joints
        geometry = support_geometry(np.array(self.rec.latest["solution"].position))
        right = geometry["r_sole"]["centre"]

        def toward_right(fraction):
            target = com0.copy()
            target[:2] += fraction * (right[:2] - com0[:2])
            return target

        partway = toward_right(tm.com_fraction)
        self.event(f"CoM {100 * tm.com_fraction:.0f} % towards the right sole ({1e3 * (partway[1] - com0[1]):+.0f} mm "
                   "in y, /cartesian/com/reference)", mark="com_right")
        self.send_pose("com", partway)
        self.wait_arrived("com", partway, "the CoM towards the right foot")
        self.hold_for(tm.settle)
        t = self.now
        self.set_param("swing_foot", "l_sole", "swing_foot := l_sole (the IK anchors r_sole only)", mark="swing")
        foot = self.wait_ref("l_sole", t, "/cartesian/l_sole/current_reference after swing_foot:=l_sole")
        down, orientation = _pose_xyz(foot), foot.pose.orientation
        over = toward_right(1.0)
        self.event("CoM over the right sole's centre", mark="com_over")
        self.send_pose("com", over)
        self.wait_arrived("com", over, "the CoM over the right foot")
        self.hold_for(tm.settle)
        up = down + [0.0, 0.0, tm.lift]
        self.event(f"l_sole +{100 * tm.lift:.0f} cm (/cartesian/l_sole/reference)", mark="lift")
        self.send_pose("l_sole", up, orientation)
        self.wait_arrived("l_sole", up, "the left foot up")
        self.event("l_sole up", mark="lifted")
        self.hold_for(tm.lift_hold)
        self.event("l_sole down", mark="down")
        self.send_pose("l_sole", down, orientation)
        self.wait_arrived("l_sole", down, "the left foot down")
        self.event("l_sole on the floor", mark="touchdown")
        self.hold_for(tm.settle)
        self.set_param("swing_foot", "none", "swing_foot := none (double support)", mark="swing_end")
        self.event("CoM -> back to the middle", mark="com_back")
        self.send_pose("com", com0)
        self.wait_arrived("com", com0, "the CoM back")
        self.hold_for(tm.settle)

    def phase_restart(self) -> None:
        tm, rec = self.timing, self.rec
        self.wait_for_teleop()
        x0 = _pose_xyz(rec.latest["reference_r_wrist"])[0]
        self.event("r_wrist forward through /cmd_vel", mark="restart_motion")
        start = self.now
        state = {"next": -1.0}

        def push(now):
            if now >= state["next"]:
                state["next"] = now + 0.02
                self.twist(tm.wrist_speed)

        self.wait(until=start + tm.kill_after, every=push)
        self.dead_ok.add("wbc")
        last_solution = np.array(rec.latest["solution"].position)
        self.graph.nodes["wbc"].kill()
        self.event("kill -9 wbc (mid-motion)", mark="kill")
        self.twist(0.0)
        self.hold_for(tm.dead)
        held = {}
        from coman_description import LIMBS

        for limb in LIMBS:
            a = rec.array(f"limb_{limb}")
            n = len(rec.desc.limbs[limb])
            held[limb] = a[-1, 1:1 + n].copy()
        n_before = rec.count("solution")
        if self.restart_with_running_params:
            # a restart with the values the IK was running with (as `ros2 run ... -p posture_beta:=0.5` would):
            # config/wbc.yaml alone would bring back posture_beta 1 (see docs/demo.md: the restart jump)
            wbc = self.graph.nodes["wbc"]
            wbc.argv = [a for a in wbc.argv] + ["-p", f"posture_beta:={self.beta_now}"]
        self.graph.restart("wbc")
        self.dead_ok.discard("wbc")
        self.event("restart wbc" + (f" (posture_beta:={self.beta_now:g} as it ran)" if self.restart_with_running_params
                                    else " (parameters from config/wbc.yaml)"), mark="restart")
        self.wait(cond=lambda: rec.count("solution") > n_before, timeout_s=REF_TIMEOUT_S,
                  what="a /cartesian/solution from the restarted IK")
        solutions = rec.array("solution")
        first = solutions[n_before, 1:]
        desc = rec.desc
        jump_held = max(float(np.abs(first[desc.limb_index(limb)] - held[limb]).max()) for limb in LIMBS)
        self.restart = {"restart_jump_rad": jump_held,
                        "restart_jump_vs_last_solution_rad": float(np.abs(first - last_solution).max()),
                        "ik_down_s": round(ik_down_time(solutions, n_before, self.marks["kill"]), 3)}
        self.event(f"restarted IK publishing (jump {jump_held:.2e} rad against the held setpoints)",
                   mark="restarted")
        if not self.restart_with_running_params and self.beta_now != 1.0:
            self.set_param("posture_beta", float(self.beta_now), f"posture_beta := {self.beta_now:g} again (the "
                           "restarted IK started from config/wbc.yaml)")
        self.wait_ref("r_wrist", self.marks["restart"], "the restarted IK's r_wrist reference")
        self.wait_for_teleop()
        self.event("r_wrist back through /cmd_vel", mark="restart_back")
        self.drive_wrist_to(x0, "the wrist back after the restart")
        self.event("r_wrist back")
        self.hold_for(tm.hold)


# ---------------------------------------------------------------------------------------------- the run
def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of `coman demo` (cli.py's demo sub-parser)."""
    t = Timing()
    parser.add_argument("--duration", type=float, default=0.0,
                        help="at least this much robot time: stand at the end until then (--no-ik: the run, "
                        f"default {NO_IK_DURATION_S:g} s)")
    parser.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: a random free-ish id)")
    parser.add_argument("--out", default=None, help="where run folders go (default ./out)")
    parser.add_argument("--no-ik", action="store_true", help="the robot only: bridge and impedance nodes, standing")
    parser.add_argument("--mode", choices=("paced", "realtime", "lockstep"), default="paced",
                        help="the bridge's mode: paced (default; the wall clock's pace, robot time waits for a slow "
                        "host), lockstep (each step waits for every limb: reproducible, slower), realtime")
    parser.add_argument("--phases", default=",".join(PHASES),
                        help=f"comma-separated subset of {','.join(PHASES)} (always in that order)")
    parser.add_argument("--stand", type=float, default=t.stand, help="double support at the start [s]")
    parser.add_argument("--beta", type=float, default=t.beta, help="posture_beta after the switch")
    parser.add_argument("--beta-settle", type=float, default=t.beta_settle, help="after the beta switch [s]")
    parser.add_argument("--lift-hold", type=float, default=t.lift_hold, help="the swing foot stays up [s]")
    parser.add_argument("--settle", type=float, default=t.settle, help="pause after a CoM shift or touchdown [s]")
    parser.add_argument("--restart-from-config", action="store_true",
                        help="restart the IK with config/wbc.yaml only (posture_beta 1), not the values it ran with")
    parser.add_argument("--video", default=None, metavar="FILE.mp4", help="render the run offscreen into an MP4")
    parser.add_argument("--bag", default=None, metavar="DIR", help="record every topic as a ROS 2 bag (MCAP), "
                        "with /tf, /tf_static and /task_targets markers for a 3D view")
    return parser


def _timing(args) -> Timing:
    t = Timing()
    for name, attr in (("stand", "stand"), ("beta", "beta"), ("beta_settle", "beta_settle"),
                       ("lift_hold", "lift_hold"), ("settle", "settle")):
        value = getattr(args, name, None)
        if value is not None:
            setattr(t, attr, float(value))
    return t


def _phases(args) -> list[str]:
    raw = getattr(args, "phases", None) or ",".join(PHASES)
    chosen = [p.strip() for p in raw.split(",") if p.strip()]
    unknown = [p for p in chosen if p not in PHASES]
    if unknown:
        raise SystemExit(f"coman demo: unknown phase(s) {', '.join(unknown)} (of {', '.join(PHASES)})")
    return [p for p in PHASES if p in chosen]


def _start_bag(graph, path: Path):
    from coman_bringup.processes import NodeProcess

    argv = [sys.executable, "-m", "coman_bringup.bag", "record", str(path), "--tf", "--ros-args", "-r",
            "__node:=bag_recorder"]
    node = NodeProcess("bag", argv, graph.env, graph.run_dir / "logs" / "bag.log")
    graph.nodes["bag"] = node
    return node.start()


def run_demo(args) -> int:
    from coman_bringup.env import apply_to_this_process
    from coman_bringup.graph_start import new_run_dir, start_robot, stop_on_signals
    from coman_bringup.processes import Graph
    from coman_bringup.recorder import Recorder

    domain = args.domain if args.domain is not None else random.randint(30, 90)
    run_dir = new_run_dir(args.out, "demo")
    apply_to_this_process(domain, run_dir / "ros_logs")
    stop = stop_on_signals()
    use_ik = not args.no_ik
    phases = _phases(args) if use_ik else []
    timing = _timing(args)
    duration = float(args.duration or (0.0 if use_ik else NO_IK_DURATION_S))
    video = getattr(args, "video", None)
    bag = getattr(args, "bag", None)
    bag_path = Path(bag).resolve() if bag else None
    if bag_path is not None and bag_path.exists():
        print(f"coman demo: {bag_path} exists; a bag needs a new directory")
        return 2
    for wanted, module, package in ((bag_path, "rosbags", "rosbags"), (video, "imageio_ffmpeg", "imageio-ffmpeg"),
                                    (video, "imageio", "imageio")):
        if wanted and importlib.util.find_spec(module) is None:
            print(f"coman demo: --{'bag' if module == 'rosbags' else 'video'} needs the Python package {package} "
                  "(requirements.txt)")
            return 2
    mode = getattr(args, "mode", "paced")
    print(f"coman demo: headless, {mode}; phases {', '.join(['stand'] + phases) if use_ik else 'stand (no IK)'}; "
          f"domain {domain}; output {run_dir}" + (f"; video {video}" if video else "")
          + (f"; bag {bag_path}" if bag_path else ""), flush=True)
    error = None
    with Graph(domain, run_dir) as graph:
        if bag_path is not None:
            _start_bag(graph, bag_path)
        rec = Recorder(domain)
        demo = Demo(graph, rec, timing, run_dir, stop)
        demo.restart_with_running_params = not getattr(args, "restart_from_config", False)
        try:
            bridge = {"video": str(Path(video).resolve())} if video else {}
            start_robot(graph, mode, bridge, ik=use_ik, ik_params=IK_PARAMS)
            if use_ik:
                graph.add("teleop", "teleop_node", (), {"task": "r_wrist"})
            if not rec.wait_for(lambda: rec.latest_joint_stamp > 0.0 or not all(graph.status().values()), 90.0) \
                    or rec.latest_joint_stamp <= 0.0:
                raise DemoError(f"the simulation did not start; see the logs in {run_dir / 'logs'}")
            demo.wall_start = time.monotonic()
            demo.event("simulation running (all limbs answered)")
            if use_ik:
                demo.wait(cond=lambda: demo.latest_ref("r_wrist") is not None and demo.latest_ref("com") is not None
                          and "solution" in rec.latest, timeout_s=30.0, what="the IK's first outputs")
                demo.event("IK running: initial targets = present poses, double support")
            demo.wait(until=timing.stand if use_ik else max(duration, timing.stand))
            for phase in phases:
                getattr(demo, f"phase_{phase}")()
            end = max(demo.now + (timing.end if use_ik else 0.0), duration)
            demo.wait(until=end)
            demo.event("end")
        except DemoError as exc:
            error = str(exc)
            print(f"coman demo: {error}", flush=True)
        finally:
            wall = time.monotonic() - demo.wall_start
            graph.stop_all()  # the bag recorder last (it was started first): it records until the end
            rec.close()
    extra = {"domain_id": domain, "ik": use_ik, "video": str(Path(video).resolve()) if video else None,
             "bag": str(bag_path) if bag_path else None}
    if video:
        path = Path(video)
        extra["video_bytes"] = path.stat().st_size if path.exists() else 0  # 0: see logs/sim_bridge.log
    summary, plots = summarize(rec, demo, run_dir, wall, phases, timing, error, extra)
    if bag_path is not None and bag_path.exists():
        from coman_bringup.bag import bag_info

        info = bag_info(bag_path)
        summary["bag_messages"] = info["messages"]
        summary["bag_topics"] = len(info["topics"])
        from coman_bringup.report import write_summary

        write_summary(run_dir, summary)
    print("coman demo: summary")
    for k, v in summary.items():
        print(f"  {k:34s} {json.dumps(v) if isinstance(v, (dict, list)) else v}")
    print("  plots: " + ", ".join(str(Path(p).name) for p in plots))
    return 0 if summary.get("fell") is False and error is None else 1


def summarize(rec, demo: Demo, run_dir: Path, wall: float, phases, timing: Timing, error, extra) -> tuple[dict, list]:
    """summary.json, series.npz and the plots of a run."""
    from coman_bringup.report import (ground_truth_series, ik_tick_times, plot_demo, plot_stand, stand_summary,
                                      task_error_maxima, window_mean, write_summary)
    from coman_bringup.support import polygon_margin

    marks, events = demo.marks, demo.events
    js, odom = rec.array("joint_states"), rec.array("odom")
    summary = stand_summary(rec, wall, {"run_dir": str(run_dir), **extra})
    summary["phases"] = ["stand"] + list(phases)
    if error:
        summary["error"] = error
    truth = ground_truth_series(js, odom) if len(js) > 1 and len(odom) > 1 else {}
    swing = (marks["swing"], marks["swing_end"]) if "swing" in marks and "swing_end" in marks else None
    if truth:
        t = truth["t"]
        end = t[-1]
        # stance feet only while in stance: r_sole always; l_sole before the swing and after its touchdown
        slips = {"r_sole": [(t[0], end, t[0])]}
        if swing is not None:
            slips["l_sole"] = [(t[0], swing[0], t[0]), (swing[1], end, swing[1])]
        else:
            slips["l_sole"] = [(t[0], end, t[0])]
        worst = 0.0
        for sole, spans in slips.items():
            p = truth[sole]
            for a, b, ref in spans:
                sel = (t >= a) & (t <= b)
                if sel.any():
                    p0 = p[int(np.searchsorted(t, ref))]
                    worst = max(worst, float(np.max(np.linalg.norm(p[sel, :2] - p0[:2], axis=1))))
        summary["max_foot_slip_mm"] = round(1e3 * worst, 3)
        summary["foot_slip_note"] = "stance feet while in stance (the lifted foot moves on purpose)"
        if "beta" in marks:
            before = window_mean(t, truth["tau_g_norm"], marks["beta"] - 1.0, marks["beta"])
            after_end = marks.get("beta_settled", marks["beta"] + timing.beta_settle)
            after = window_mean(t, truth["tau_g_norm"], after_end - 0.5, after_end)
            summary["tau_gravity_norm_before_Nm"] = None if before is None else round(before, 4)
            summary["tau_gravity_norm_after_Nm"] = None if after is None else round(after, 4)
            if before and after:
                summary["tau_gravity_change_pct"] = round(100.0 * (after - before) / before, 2)
        if swing is not None:
            sel = (t >= swing[0]) & (t <= swing[1])
            z0 = truth["l_sole"][int(np.searchsorted(t, swing[0])), 2]
            summary["swing_foot_lift_mm"] = round(1e3 * float(truth["l_sole"][sel, 2].max() - z0), 2)
            k_lift = int(np.searchsorted(t, marks["lift"]))
            k_end = min(int(np.searchsorted(t, swing[1])), len(t) - 1)
            summary["swing_foot_touchdown_offset_mm"] = round(
                1e3 * float(np.linalg.norm(truth["l_sole"][k_end] - truth["l_sole"][k_lift])), 2)
            single = (t >= marks.get("lift", swing[0])) & (t <= marks.get("touchdown", swing[1]))
            if single.any():
                margins = [polygon_margin(c, r) for c, r in zip(truth["com"][single], truth["r_corners"][single])]
                summary["single_support_com_margin_mm"] = round(1e3 * min(margins), 2)
    if "wrist_out" in marks and "wrist_out_end" in marks and len(odom):
        from coman_bringup.report import frame_positions

        picks = odom[[int(np.searchsorted(odom[:, 0], marks["wrist_out"])),
                      int(np.searchsorted(odom[:, 0], marks["wrist_out_end"])) - 1]]
        wrist = frame_positions(js, picks, frames=("r_wrist",))["r_wrist"]
        summary["r_wrist_reach_error_mm"] = round(
            1e3 * float(np.linalg.norm(wrist[1] - wrist[0] - [WRIST_DX, 0.0, 0.0])), 3)
    if summary.get("ik"):
        summary["max_task_error"] = task_error_maxima(rec)
        if "beta" in marks:
            window = [(marks["beta"], marks.get("beta_settled", marks["beta"] + timing.beta_settle))]
            summary["max_task_error_beta_phase"] = task_error_maxima(rec, window)
        summary.update(ik_tick_times(rec))
        for k, v in demo.restart.items():
            summary[k] = float(f"{v:.3g}")
    summary["events"] = [[round(t, 3), label] for t, label in events]
    write_summary(run_dir, summary)
    _save_series(rec, run_dir, events, marks)
    marked = [(t, PLOT_LABELS[name]) for name, t in marks.items() if name in PLOT_LABELS]
    plots = plot_stand(rec, run_dir, marked)
    plots += plot_demo(rec, run_dir, marked, truth, swing)
    return summary, plots


def _save_series(rec, run_dir: Path, events, marks) -> Path:
    """Everything recorded, for re-plotting or checks: series.npz (arrays as in Recorder.array)."""
    arrays = {k: rec.array(k) for k in rec.keys()}
    arrays["event_times"] = np.array([t for t, _ in events])
    arrays["event_labels"] = np.array([label for _, label in events])
    arrays["mark_names"] = np.array(list(marks))
    arrays["mark_times"] = np.array(list(marks.values()))
    path = Path(run_dir) / "series.npz"
    np.savez_compressed(path, **arrays)
    return path


class SavedRun:
    """A finished run read back from its series.npz and summary.json (same `array`/`keys` as the Recorder)."""

    def __init__(self, run_dir):
        self.run_dir = Path(run_dir)
        data = np.load(self.run_dir / "series.npz")
        self.summary = json.loads((self.run_dir / "summary.json").read_text())
        self._arrays = {k: data[k] for k in data.files}
        self.marks = dict(zip(self._arrays["mark_names"].tolist(), self._arrays["mark_times"].tolist()))
        self.events = list(zip(self._arrays["event_times"].tolist(), self._arrays["event_labels"].tolist()))

    def array(self, key) -> np.ndarray:
        return self._arrays.get(key, np.zeros((0, 1)))

    def keys(self) -> list[str]:
        return [k for k in self._arrays if not k.startswith(("event_", "mark_"))]


def replot(run_dir) -> int:
    """Summary and plots again from a run's saved series (e.g. after a change of report.py)."""
    saved = SavedRun(run_dir)
    s = saved.summary
    demo = argparse.Namespace(marks=saved.marks, events=saved.events,
                              restart={k: s[k] for k in ("restart_jump_rad", "restart_jump_vs_last_solution_rad",
                                                         "ik_down_s") if k in s})
    extra = {k: s.get(k) for k in ("domain_id", "ik", "video", "bag")}
    summary, plots = summarize(saved, demo, saved.run_dir, s.get("wall_time_s", 0.0), s.get("phases", ["stand"])[1:],
                               Timing(), s.get("error"), extra)
    print(json.dumps(summary, indent=1))
    print("plots: " + ", ".join(p.name for p in plots))
    return 0


def main(argv=None) -> int:
    parser = add_arguments(argparse.ArgumentParser(prog="python -m coman_bringup.demo", description=__doc__,
                                                   formatter_class=argparse.RawDescriptionHelpFormatter))
    parser.add_argument("--replot", metavar="RUN_DIR", default=None,
                        help="no run: summary and plots again from RUN_DIR/series.npz")
    args = parser.parse_args(argv)
    if args.replot:
        return replot(args.replot)
    return run_demo(args)


if __name__ == "__main__":
    raise SystemExit(main())
