"""sim_bridge: the MuJoCo COMAN on the ROS graph, standing in for the robot's hardware (docs/interfaces.md).

A thin adapter around `Simulation` and `LimbWatchdog`. One thread does everything: the loop steps the physics
and, whenever it has to wait (for the wall clock, for the limbs' commands), it waits on the limbs' commands
(/impedance/command, coman_ros.limb_command; coman_ros.loop.WaitLoop, raw bytes), so the commands are handled exactly there and need no locking;
parameter requests and pushes are served by the node's executor between waits.
No ROS timer drives the simulation: rcl timers skip missed periods, so sim time comes from a step counter
and the wall clock.

Modes (parameter `mode`):
- paced (default): steps follow the wall clock, but robot time never runs more than `pace_lead_s` ahead of a
  live limb's latest command: on a host too slow for 1 kHz the bridge waits and robot time slows (the
  real-time factor drops below 1) instead of starving the limbs into the watchdog. A limb silent for
  `limb_dead_after_s` of wall time is declared dead: robot time goes on without it and the watchdog damps it.
- realtime: steps follow the wall clock whatever the limbs do (hardware-like timing).
- lockstep: each step waits for every live limb's answer to the last state (bit-reproducible).
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rcl_interfaces.msg import SetParametersResult
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from coman_description import FT_SENSORS, IMU_FRAME, LIMBS, load_description
from coman_ros.cdr import (CdrError, ClockEncoder, ImuEncoder, JointStateDecoder, JointStateEncoder,
                           OdometryEncoder, WrenchStampedEncoder)
from coman_ros.finite import all_finite
from coman_ros.limb_command import COMMAND_DEPTH, COMMAND_TOPIC, CommandLayouts
from coman_ros.qos import sensor_qos
from coman_ros.loop import WaitLoop
from coman_ros.params import check_choice, declare
from coman_ros.run import run_node
from coman_ros.sampled import InputSampler
from coman_ros.throttle import ThrottledLogger
from coman_sim_bridge.model import BASE_BODY
from coman_sim_bridge.simulation import Simulation
from coman_sim_bridge.stats import StepTimer
from coman_sim_bridge.watchdog import LimbWatchdog, damping_gains

MODES = ("paced", "realtime", "lockstep")
POSTURES = ("home",)
HOLD_PUBLISH_PERIOD_S = 0.01  # /joint_states at 100 Hz while held at t = 0 (interfaces.md)
HOLD_REPORT_PERIOD_S = 5.0
VIEWER_PERIOD_S = 1.0 / 60.0
NS = 1_000_000_000


def _stamp_ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


class _Outputs:
    """The bridge's messages, laid out once as serialized CDR (coman_ros.cdr); `publish` patches the values in
    place and publishes the bytes: the same standard types on the wire, no message object per step."""

    def __init__(self, node: Node, description):
        self.joint_states = JointStateEncoder(description.joint_names)
        self.imu = ImuEncoder(IMU_FRAME)
        self.wrenches = {name: WrenchStampedEncoder(frame) for name, frame in FT_SENSORS.items()}
        self.odom = OdometryEncoder("world", BASE_BODY)
        self.clock = ClockEncoder()
        self.joint_states_pub = node.create_publisher(JointState, "/joint_states", 1)
        sensors = sensor_qos()  # (coman_ros.qos: best effort, as sensor drivers publish)
        self.imu_pub = node.create_publisher(Imu, "/imu/data", sensors)
        self.wrench_pubs = {name: node.create_publisher(WrenchStamped, f"/ft/{name}", sensors) for name in FT_SENSORS}
        # the ground truth stays reliable: it is for evaluation (bags, recorders), which want every sample
        self.odom_pub = node.create_publisher(Odometry, "/ground_truth/odom", 1)
        self.clock_pub = node.create_publisher(Clock, "/clock", 1)
        self.published_ns = -1  # the stamp of the latest /joint_states (the state the limbs answer next)

    def publish(self, sim: Simulation, with_clock: bool) -> None:
        """The step's sensors first and /joint_states last: a limb woken by a joint state finds the IMU and F/T
        samples of the same step already in its queues."""
        t_ns = sim.time_ns
        quat_wxyz, gyro, acc = sim.imu()
        imu = self.imu
        imu.set_stamp(t_ns)
        imu.orientation[0:3] = quat_wxyz[1:4]
        imu.orientation[3] = quat_wxyz[0]
        np.copyto(imu.angular_velocity, gyro)
        np.copyto(imu.linear_acceleration, acc)
        self.imu_pub.publish(imu.data())

        for name, encoder in self.wrenches.items():
            wrench = sim.wrench(name)
            encoder.set_stamp(t_ns)
            np.copyto(encoder.force, wrench[0:3])
            np.copyto(encoder.torque, wrench[3:6])
            self.wrench_pubs[name].publish(encoder.data())

        pose, twist = sim.base_pose(), sim.base_twist()  # [x y z qw qx qy qz], [v w]
        odom = self.odom
        odom.set_stamp(t_ns)
        np.copyto(odom.position, pose[0:3])
        odom.orientation[0:3] = pose[4:7]
        odom.orientation[3] = pose[3]
        np.copyto(odom.linear, twist[0:3])
        np.copyto(odom.angular, twist[3:6])
        self.odom_pub.publish(odom.data())

        if with_clock:
            self.clock.set_stamp(t_ns)
            self.clock_pub.publish(self.clock.data())

        js = self.joint_states
        js.set_stamp(t_ns)
        self.published_ns = t_ns
        np.copyto(js.position, sim.q)
        np.copyto(js.velocity, sim.qdot)
        np.copyto(js.effort, sim.tau)
        self.joint_states_pub.publish(js.data())


class SimBridge(Node):
    def __init__(self):
        super().__init__("sim_bridge")
        self.description = desc = load_description()
        self.mode = declare(self, "mode", "paced", "paced: the wall clock's pace, but robot time waits for the live "
                            "limbs (never more than pace_lead_s ahead of their commands); realtime: the wall "
                            "clock's pace whatever the limbs do; lockstep: each step waits for every live limb's "
                            "command answering the last state", choices=MODES)
        self.pace_lead_s = declare(self, "pace_lead_s", 0.003, "paced: robot time runs at most this far ahead of "
                                   "any live limb's latest command [s]; below watchdog_timeout_s",
                                   low=0.001, high=0.019)
        self.limb_dead_after_s = declare(self, "limb_dead_after_s", 0.5, "paced: a limb whose commands stop for "
                                         "this wall time no longer holds robot time back (the watchdog damps it) "
                                         "[s]", low=0.005, high=10.0)
        self.lockstep_timeout_s = declare(self, "lockstep_timeout_s", 0.05, "lockstep: longest wall-time wait for "
                                          "the live limbs' commands before stepping anyway [s]", low=0.001, high=10.0)
        self.watchdog_timeout_s = declare(self, "watchdog_timeout_s", 0.02, "sim time a limb's command stays valid; "
                                          "a limb whose latest command is that old gets damping only [s]",
                                          low=0.001, high=10.0)
        self.clock_every_steps = declare(self, "clock_every_steps", 10, "publish /clock every this many steps",
                                         low=1, high=1000)
        self.max_catchup_steps = declare(self, "max_catchup_steps", 5, "realtime: most steps taken at once to "
                                         "catch up with the wall clock; a larger lag is dropped", low=1, high=1000)
        self.rtf_log_period_s = declare(self, "rtf_log_period_s", 5.0, "wall time between real-time factor log "
                                        "lines [s]", low=0.5, high=3600.0)
        self.max_external_force = declare(self, "max_external_force", 200.0, "largest force accepted on "
                                          "/sim/external_wrench [N]", low=0.0, high=5000.0)
        self.max_external_torque = declare(self, "max_external_torque", 50.0, "largest torque accepted on "
                                           "/sim/external_wrench [N m]", low=0.0, high=1000.0)
        self.duration_s = declare(self, "duration_s", 0.0, "exit cleanly after this much sim time (0: run forever) "
                                  "[s]", low=0.0, high=1.0e6, read_only=True)
        posture = declare(self, "initial_posture", "home", "posture the simulation starts (and is held) in",
                          choices=POSTURES, read_only=True)
        viewer = declare(self, "viewer", False, "open the MuJoCo viewer (needs a display)", read_only=True)
        video = declare(self, "video", "", "write an MP4 of the run to this path ('' = off); rendered in its own "
                        "process", read_only=True)
        video_fps = declare(self, "video_fps", 30, "frames per second of sim time in the video", low=1, high=120,
                            read_only=True)
        for name, value, choices in (("mode", self.mode, MODES), ("initial_posture", posture, POSTURES)):
            if value not in choices:
                raise ValueError(f"{name}={value!r} is not one of {', '.join(choices)}")
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.sim = Simulation(description=desc)
        self.sim.reset(desc.home)  # "home" is the one posture offered (POSTURES)
        self.damping = damping_gains(desc, self.sim.dt)
        self.watchdog = LimbWatchdog({limb: desc.limb_index(limb) for limb in LIMBS}, self.damping,
                                     self.watchdog_timeout_s)
        n = desc.n_joints
        self._commanded = np.zeros(n)  # latest valid command per joint
        self._torque = np.zeros(n)  # what the watchdog lets through, before clamping
        self._limb_index = {limb: desc.limb_index(limb) for limb in LIMBS}
        self._command_layouts = CommandLayouts(desc)
        self._latest_stamp_ns = dict.fromkeys(LIMBS, -1)
        self._last_command_wall = dict.fromkeys(LIMBS, -math.inf)  # paced: wall time of each limb's latest command
        self._paced_dead: set[str] = set()  # paced: limbs declared dead (robot time no longer waits for them)
        self._warn = ThrottledLogger(self.get_logger())
        self.outputs = _Outputs(self, desc)
        # /robot_description as robot_state_publisher offers it (reliable, transient local, depth 1): the URDF text
        # of the file MuJoCo and pinocchio load, published once; late joiners (RViz, Foxglove, a bag) get it too.
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        self._description_pub = self.create_publisher(
            String, "/robot_description", QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                     durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._description_pub.publish(String(data=desc.urdf.read_text()))
        # The commands drive the loop: raw takes on a wait set of their own (coman_ros.loop), decoded here. One
        # topic for every limb (coman_ros.limb_command): one message per impedance process and step.
        self._sampler = InputSampler(self)
        self._command_input = self._sampler.subscribe(JointState, COMMAND_TOPIC, COMMAND_DEPTH, raw=True)
        self._command_decoder = JointStateDecoder(layouts=len(LIMBS))  # (a process per limb: five name lists)
        self._loop = None
        self._pushed: set[str] = set()  # bodies under an external wrench
        # Pushes are sampled with /clock (every clock_every_steps steps), in order: a streamed or flooded push costs
        # at most its queue's depth in takes per /clock, never a callback per message.
        self._external_wrench_input = self._sampler.subscribe(WrenchStamped, "/sim/external_wrench", 10)

        # main-loop state
        self._executor = None
        self.timer = StepTimer()
        self._wall_start = None  # wall time when stepping started
        self._rtf_wall, self._rtf_steps = 0.0, 0  # start of the current real-time factor window
        self._pace_origin = None  # realtime: wall time of sim time 0, shifted by dropped lag (None: re-anchor)
        self._dropped_steps = 0
        self._held_steps = 0  # paced: wall-clock steps robot time did not take because the limbs held it back
        self.watchdog_trips = 0  # limbs switched to damping only while stepping
        self._just_waited = False  # paced: the last pass waited on the commands (and took the ones that came)
        self._viewer = self._open_viewer() if viewer else None
        self._next_viewer_sync = 0.0
        self._video = self._open_video(video, video_fps) if video else None
        self.get_logger().info(
            f"sim_bridge ready: mode {self.mode}, dt {self.sim.dt * 1e3:g} ms, watchdog {self.watchdog_timeout_s} s, "
            f"damping D = {self.damping.min():g}..{self.damping.max():g} N m s/rad, "
            f"duration {'forever' if self.duration_s == 0 else f'{self.duration_s:g} s'}")

    # ---- parameters ----------------------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "mode":
                reason = check_choice(p, MODES)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == "mode" and p.value != self.mode:
                self._pace_origin = None  # realtime restarts its pacing from the current sim time
            if p.name in ("mode", "lockstep_timeout_s", "clock_every_steps", "max_catchup_steps", "rtf_log_period_s",
                          "max_external_force", "max_external_torque", "pace_lead_s", "limb_dead_after_s"):
                setattr(self, p.name, p.value)
            elif p.name == "watchdog_timeout_s":
                self.watchdog_timeout_s = self.watchdog.timeout_s = p.value
        return SetParametersResult(successful=True)

    # ---- commands ------------------------------------------------------------------------------------------
    def _take_commands(self, timeout_s: float) -> None:
        """Wait up to `timeout_s` (wall) for a command and handle the ones that are there."""
        if self._loop.wait(timeout_s)[0]:
            self._take_queued_commands()

    def _take_queued_commands(self) -> None:
        """The commands that arrived since the last take, oldest first, without waiting: until every limb has
        answered the latest state (nothing newer can be queued: no empty take in the usual step) or the queue is
        empty; at most its depth.

        Why realtime and paced sleep until a step is due and take the commands then, instead of waking for each:
        a wake-up costs ~40-110 us of CPU here (the kernel's and rmw_wait's)."""
        command_input, published_ns, latest = self._command_input, self.outputs.published_ns, self._latest_stamp_ns
        for _ in range(COMMAND_DEPTH):
            if min(latest.values()) >= published_ns:
                return
            data = command_input.take()
            if data is None:
                return
            self._on_command_bytes(data)

    def _on_command_bytes(self, data: bytes) -> None:
        try:
            msg = self._command_decoder.decode(data)
        except CdrError as err:
            self._warn.warn("command.malformed", f"rejected {COMMAND_TOPIC}: malformed ({err}); its limbs keep "
                            "their previous torques")
            return
        self._on_command(msg)

    def _on_command(self, msg) -> None:
        """A command of one or more whole limbs (coman_ros.limb_command): all of it applies, or none."""
        layout = self._command_layouts.of(msg.name)
        if isinstance(layout, str):
            self._warn.warn("command.names", f"rejected {COMMAND_TOPIC}: {layout}; no limb's torque changes")
            return
        limbs, slots = layout
        stamp_ns = msg.stamp_ns
        reason = self._check_stamp(limbs, stamp_ns) or self._check_values(msg)
        if reason:
            self._warn.warn("command", f"rejected {COMMAND_TOPIC} of {', '.join(limbs)}: {reason}; they keep their "
                            "previous torques")
            return
        self._commanded[slots] = msg.effort
        wall = time.perf_counter()
        for limb in limbs:
            self._latest_stamp_ns[limb] = stamp_ns
            self._last_command_wall[limb] = wall
            if limb in self._paced_dead:
                self._paced_dead.discard(limb)
                self.get_logger().info(f"limb {limb} answers again: robot time waits for it again")
            self.watchdog.command(limb, stamp_ns / NS)

    def _check_stamp(self, limbs, stamp_ns: int) -> str | None:
        """A command answers a state this bridge published, and no older one than each of its limbs' last answer:
        one stamped later (another clock, a forged message) must neither apply nor keep a dead limb alive, and an
        older one (a late duplicate, a replay) must not undo a newer torque."""
        if stamp_ns > self.sim.time_ns:
            return f"stamped {stamp_ns / NS:.3f} s, after the simulation's time {self.sim.time:.3f} s"
        for limb in limbs:
            if stamp_ns < self._latest_stamp_ns[limb]:
                return (f"stamped {stamp_ns / NS:.3f} s, older than the last command of {limb} "
                        f"({self._latest_stamp_ns[limb] / NS:.3f} s)")
        return None

    @staticmethod
    def _check_values(msg) -> str | None:
        """The torques (effort) are applied; position and velocity are not, but a command carrying NaN there is
        broken all the same."""
        n = len(msg.name)
        if len(msg.effort) != n:
            return f"effort has {len(msg.effort)} values for {n} names"
        if not all_finite(msg.effort):
            return "effort contains NaN or inf"
        return SimBridge._check_unused(msg)

    @staticmethod
    def _check_unused(msg) -> str | None:
        """position and velocity are not applied, but a command carrying NaN there is broken all the same."""
        n = len(msg.name)
        for field in ("position", "velocity"):
            values = getattr(msg, field)
            if len(values) == 0:
                continue
            if len(values) != n:
                return f"{field} has {len(values)} values for {n} names"
            if not all_finite(values):
                return f"{field} contains NaN or inf"
        return None

    def _on_external_wrench(self, msg: WrenchStamped) -> None:
        """A push (docs/interfaces.md): applied at the origin of body header.frame_id, in world axes, every step
        until replaced; zero removes it. Bad ones are rejected with a throttled warning and change nothing."""
        body = msg.header.frame_id
        f, t = msg.wrench.force, msg.wrench.torque
        wrench = (f.x, f.y, f.z, t.x, t.y, t.z)
        reason = None
        if not all(math.isfinite(v) for v in wrench):
            reason = "NaN or inf"
        elif math.hypot(*wrench[:3]) > self.max_external_force or math.hypot(*wrench[3:]) > self.max_external_torque:
            reason = (f"|F| {math.hypot(*wrench[:3]):.4g} N / |M| {math.hypot(*wrench[3:]):.4g} N m above "
                      f"max_external_force {self.max_external_force:g} / max_external_torque "
                      f"{self.max_external_torque:g}")
        elif body in ("", "world"):
            reason = "header.frame_id must name the robot link to push"
        if reason is None:
            try:
                self.sim.set_external_wrench(body, wrench)
            except ValueError as err:
                reason = str(err)
        if reason:
            self._warn.warn("external_wrench", f"rejected /sim/external_wrench on {body!r}: {reason}; the "
                            "external wrenches stay as they were")
            return
        # logged when a body starts or stops being pushed, not at every new value (a wrench may be streamed)
        if any(wrench) and body not in self._pushed:
            self._pushed.add(body)
            self.get_logger().info(f"external wrench on {body} from t = {self.sim.time:.3f} s: F = {wrench[:3]} N, "
                                   f"M = {wrench[3:]} N m (world axes)")
        elif not any(wrench) and body in self._pushed:
            self._pushed.discard(body)
            self.get_logger().info(f"external wrench on {body} removed at t = {self.sim.time:.3f} s")

    # ---- main loop -----------------------------------------------------------------------------------------
    def run(self, executor, stop) -> None:
        """Hold at t = 0 until every limb has answered once, then step until a stop request or `duration_s`."""
        self._executor, self._stop = executor, stop
        self._loop = WaitLoop(self, executor, [self._command_input])
        if not self._hold():
            return
        self.watchdog.update(self.sim.time)  # all live now: that start is logged once, here
        self.get_logger().info(f"all limbs answered: stepping starts ({self.mode})")
        self._wall_start = self._rtf_wall = time.perf_counter()
        while self._running() and not self._finished():
            if self.mode == "lockstep":
                self._lockstep_step()
            elif self.mode == "paced":
                self._paced_steps()
            else:
                self._realtime_steps()
            self._present()
            self._log_rtf()

    def _running(self) -> bool:
        return not self._stop.requested and rclpy.ok(context=self.context)

    def _finished(self) -> bool:
        return self.duration_s > 0.0 and self.sim.steps >= round(self.duration_s / self.sim.dt)

    def _hold(self) -> bool:
        """Publish the t = 0 state at 100 Hz until every limb has answered; False if shut down meanwhile."""
        wall = time.perf_counter()
        next_publish, next_report = wall, wall + HOLD_REPORT_PERIOD_S
        while self._running():
            silent = self.watchdog.silent()
            if not silent:
                return True
            now = time.perf_counter()
            if now >= next_publish:
                self.outputs.publish(self.sim, with_clock=True)
                self._present()
                next_publish = max(next_publish + HOLD_PUBLISH_PERIOD_S, now)  # no burst after a stall
            if now >= next_report:
                self.get_logger().info(f"held at t = 0 until every limb answers; waiting for {', '.join(silent)}")
                next_report += HOLD_REPORT_PERIOD_S
            self._take_commands(max(0.0, next_publish - time.perf_counter()))
        return False

    def _update_watchdog(self) -> None:
        """Re-evaluate the limbs at the current sim time; log each transition once."""
        for limb, live in self.watchdog.update(self.sim.time):
            # throttled per limb (5 lines per 2 s, the rest counted): a limb flapping at the edge of the timeout on
            # an overloaded host would otherwise log every transition, and an rclpy log line costs ~1 ms here
            if live:
                self._warn.warn(f"watchdog_live_{limb}", f"limb {limb} is live again at t = {self.sim.time:.3f} s")
            else:
                self.watchdog_trips += 1
                self._warn.warn(f"watchdog_dead_{limb}", f"limb {limb}: no command for {self.watchdog_timeout_s} s "
                                f"of sim time at t = {self.sim.time:.3f} s: damping only")

    def _apply_and_step(self) -> None:
        self._update_watchdog()
        self.watchdog.torques(self._commanded, self.sim.qdot, out=self._torque)
        self.sim.step(self._torque)

    def _publish(self) -> None:
        with_clock = self.sim.steps % self.clock_every_steps == 0
        if with_clock:
            for push in self._external_wrench_input.queued():
                self._on_external_wrench(push)
        self.outputs.publish(self.sim, with_clock=with_clock)

    def _lockstep_step(self) -> None:
        self.timer.start()
        self._apply_and_step()
        self._publish()
        self.timer.stop()
        t_ns = self.sim.time_ns
        deadline = time.perf_counter() + self.lockstep_timeout_s
        self._update_watchdog()  # wait only for limbs still live at t_k
        waiting = [limb for limb in LIMBS if self.watchdog.live[limb]]
        if not waiting:  # no limb to wait for: still take the commands (a limb coming back) and parameter requests
            self._take_commands(0.0)
        while waiting and self._running():
            remaining = deadline - time.perf_counter()
            if remaining <= 0.0:
                break
            self._take_commands(remaining)
            waiting = [limb for limb in waiting if self._latest_stamp_ns[limb] < t_ns]

    def _realtime_steps(self) -> None:
        now = time.perf_counter()
        if self._pace_origin is None:
            self._pace_origin = now - self.sim.steps * self.sim.dt
        due = int((now - self._pace_origin) / self.sim.dt) - self.sim.steps
        if due <= 0:
            self._loop.sleep(self._pace_origin + (self.sim.steps + 1) * self.sim.dt - now)
            return
        self._take_queued_commands()
        if due > self.max_catchup_steps:  # too far behind: drop the excess instead of a burst of stale steps
            dropped = due - self.max_catchup_steps
            self._pace_origin += dropped * self.sim.dt
            self._dropped_steps += dropped
            due = self.max_catchup_steps
        if self.duration_s > 0.0:
            due = min(due, round(self.duration_s / self.sim.dt) - self.sim.steps)
        self.timer.start()
        for _ in range(due):
            self._apply_and_step()
        # Only the newest state is published: states no limb could answer in time would be pure load.
        self._publish()
        self.timer.stop(steps=due)

    def _paced_steps(self) -> None:
        """As many steps as the wall clock asks for, but none that would take robot time more than pace_lead_s
        past a live limb's latest command; while the limbs hold it back, the wall clock's lead is dropped (robot
        time slows) beyond max_catchup_steps."""
        now = time.perf_counter()
        dt = self.sim.dt
        if self._pace_origin is None:
            self._pace_origin = now - self.sim.steps * dt
        due = int((now - self._pace_origin) / dt) - self.sim.steps
        if due <= 0:
            self._loop.sleep(self._pace_origin + (self.sim.steps + 1) * dt - now)
            return
        if not self._just_waited:  # after a wait on the commands, the ones there were taken by it
            self._take_queued_commands()
        self._just_waited = False
        allowed = self._steps_allowed(now)
        if due > allowed + self.max_catchup_steps:  # held back: drop the lead the limbs cannot follow
            dropped = due - allowed - self.max_catchup_steps
            self._pace_origin += dropped * dt
            self._held_steps += dropped
            due -= dropped
        steps = min(due, allowed, self.max_catchup_steps)
        if self.duration_s > 0.0:
            steps = min(steps, round(self.duration_s / dt) - self.sim.steps)
        if steps <= 0:  # waiting for a limb: its command, or the wall time after which it is declared dead
            self._take_commands(self._paced_wait_s(now))
            self._just_waited = True
            return
        self.timer.start()
        for _ in range(steps):
            self._apply_and_step()
        self._publish()
        self.timer.stop(steps=steps)

    def _steps_allowed(self, now: float) -> int:
        """Steps the live limbs let robot time take (pace_lead_s past the oldest latest command); a limb silent for
        limb_dead_after_s of wall time is declared dead here and no longer counts."""
        lead_ns = round(self.pace_lead_s * NS)
        dt_ns = round(self.sim.dt * NS)
        oldest = None
        for limb in LIMBS:
            if limb in self._paced_dead or not self.watchdog.live[limb]:
                continue
            if now - self._last_command_wall[limb] > self.limb_dead_after_s:
                self._paced_dead.add(limb)
                self.get_logger().warning(
                    f"limb {limb}: no command for {self.limb_dead_after_s:g} s of wall time at t = "
                    f"{self.sim.time:.3f} s: robot time goes on without it (the watchdog damps it)")
                continue
            stamp = self._latest_stamp_ns[limb]
            oldest = stamp if oldest is None else min(oldest, stamp)
        if oldest is None:
            return self.max_catchup_steps
        return max(0, (oldest + lead_ns - self.sim.time_ns) // dt_ns)

    def _paced_wait_s(self, now: float) -> float:
        """How long to wait for the limbs holding robot time back: until the first of them would be declared
        dead (a command wakes the wait earlier)."""
        waits = [self._last_command_wall[limb] + self.limb_dead_after_s - now for limb in LIMBS
                 if limb not in self._paced_dead and self.watchdog.live[limb]]
        return max(0.0, min(waits, default=0.0))

    def _log_rtf(self) -> None:
        now = time.perf_counter()
        if now - self._rtf_wall < self.rtf_log_period_s:
            return
        steps = self.sim.steps - self._rtf_steps
        rtf = steps * self.sim.dt / (now - self._rtf_wall)
        median, p99 = self.timer.recent_us()
        dropped = f", {self._dropped_steps} steps of lag dropped so far" if self._dropped_steps else ""
        if self.watchdog_trips:
            dropped += f", {self.watchdog_trips} watchdog trips so far"
        if self.mode == "paced" and self._held_steps:
            dropped += f", {self._held_steps * self.sim.dt:.2f} s of wall time waited for the limbs so far"
        self.get_logger().info(f"t = {self.sim.time:.2f} s sim, real-time factor {rtf:.2f} ({self.mode}); bridge "
                               f"work per step {median:.0f} us median, {p99:.0f} us p99{dropped}")
        self._rtf_wall, self._rtf_steps = now, self.sim.steps

    # ---- viewer and video ----------------------------------------------------------------------------------
    def _open_viewer(self):
        try:
            import mujoco.viewer

            return mujoco.viewer.launch_passive(self.sim.model, self.sim.data, show_left_ui=False,
                                                show_right_ui=False)
        except Exception as err:  # no display, no GL: the simulation is still useful headless
            self.get_logger().error(f"viewer could not open ({err}); running headless")
            return None

    def _open_video(self, path: str, fps: int):
        from coman_sim_bridge.video import VideoRecorder

        recorder = VideoRecorder(path, self.sim.model.nq, fps=fps)
        self.get_logger().info(f"recording video to {path} at {fps} fps of sim time (separate process)")
        return recorder

    def _present(self) -> None:
        if self._video is not None:
            self._video.offer(self.sim.time, self.sim.data.qpos)
        if self._viewer is not None:
            now = time.perf_counter()
            if now >= self._next_viewer_sync:
                if self._viewer.is_running():
                    self._viewer.sync()
                self._next_viewer_sync = now + VIEWER_PERIOD_S

    # ---- exit ----------------------------------------------------------------------------------------------
    @property
    def long_close(self) -> bool:
        """close() has long work of its own (coman_ros.run bounds the teardown after it, not from the loop's end)."""
        return self._video is not None or self._viewer is not None

    def close(self) -> None:
        wall = time.perf_counter() - self._wall_start if self._wall_start is not None else 0.0
        rtf = self.sim.time / wall if wall > 0 else math.nan
        median, p99 = self.timer.total_us()
        self.get_logger().info(f"sim_bridge exits: t = {self.sim.time:.3f} s sim, {self.sim.steps} steps, "
                               f"{wall:.2f} s wall, real-time factor {rtf:.2f}, {self.watchdog_trips} watchdog "
                               f"trips; bridge work per step "
                               f"{median:.0f} us median, {p99:.0f} us p99")
        if self._video is not None:
            frames, dropped = self._video.close()
            self.get_logger().info(f"video: {frames} frames written, {dropped} dropped (renderer too slow)")
        if self._viewer is not None:
            self._viewer.close()
            time.sleep(1.0)  # the viewer thread must finish before the model goes (else a segfault at exit)
        self._sampler.destroy()


def main(args=None) -> int:
    return run_node(SimBridge, args, loop=lambda node, executor, stop: node.run(executor, stop))


if __name__ == "__main__":
    sys.exit(main())
