"""Record what a user of the graph can see (topics), in the coman process, for summaries and plots.

Runs an rclpy node on its own executor thread. Only reads topics: like any user, it never reaches into a node.
The control-rate topics (1 kHz: joint states, odometry, F/T, the limbs' commands; the IK's solutions) are taken
as serialized bytes and decoded by coman_ros.cdr: typed, their deserialisation alone (~100 us per message, ten
topics at 1 kHz) took more than a core of the two the graph runs on.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from coman_bringup.background import BackgroundNode
from coman_description import LIMBS, load_description
from coman_ros.cdr import CdrError, JointStateDecoder, decode_odometry, decode_wrench_stamped
from coman_ros.limb_command import COMMAND_TOPIC, CommandLayouts
from coman_ros.qos import sensor_qos
from coman_ros.sampled import InputSampler
from coman_ros.stamp import header_seconds


IK_TASK_TOPICS = ("l_wrist", "r_wrist", "l_sole", "r_sole", "com")  # /cartesian/<task>/... of wbc_node
DIAGNOSTIC_KEYS = ("ticks", "failures", "tick_p50_us", "tick_p99_us", "model_us", "qp_us")


class Recorder(BackgroundNode):
    """Subscribes to the graph's state topics and keeps time series as lists (converted on demand).

    Series (rows of `array(key)`, first column the robot time in s):
      joint_states  [t, q(29), qdot(29), tau(29)]        odom  [t, x y z, qx qy qz qw]
      ft_<l|r>_ankle [t, F(3), M(3)]                     limb_<limb>  [t, q_d, tau] of /impedance/command
    and with `ik_topics` (the IK's outputs):
      solution  [t, q_d(29)]                             com_position  [t, x y z]   (CoM of q_d)
      error_<task>  [t, e...] of /cartesian/<task>/task_error (no stamp in the message: t = the robot time
                    when it arrived, within a few ms of the IK tick that computed it)
      reference_<task>  [t, x y z, qx qy qz qw] of /cartesian/<task>/current_reference
      diagnostics  [t, ticks, failures, tick_p50_us, tick_p99_us, model_us, qp_us] of the 'wbc: cycle' status
    `latest[key]` keeps the last message of the IK topics (e.g. latest["reference_r_wrist"]);
    `solution_arrivals` the wall time (time.monotonic) each /cartesian/solution arrived (a restart's start-up time),
    `solution_sources` the system time (time.time, s) its publisher wrote it (DDS source timestamp): which IK
    published a solution, before or after a kill, whenever the recorder gets to it; `solution_sequences` its
    publication sequence number (each publisher counts its own from 1: a new publisher is where it goes back).
    """

    def __init__(self, domain_id: int, name: str = "coman_recorder", ik_topics: bool = True,
                 limb_commands: bool = True):
        """`limb_commands` False: not the limbs' 1 kHz commands (a measurement that needs none of them then loads
        the two cores it measures less)."""
        super().__init__(domain_id, name)
        self.desc = load_description()
        self._lock = threading.Lock()
        self.series: dict[str, list] = {}
        self.latest_joint_stamp = -1.0
        # /joint_states and the limbs' commands in a deep queue: the recorder shares two cores with the graph, and
        # a test that judges consecutive steps (the watchdog's 20 ms, a torque ramp) needs the steps a starved
        # moment would otherwise drop (with depth 10, a CI run's killed-arm test found no two consecutive steps
        # for 130 ms after the kill): 1 s of them, about 1 MB each. The other topics keep a short one: taking
        # every message of every 1 kHz topic cost the graph CPU its IK then lacked (a fresh clone's test).
        deep = QoSProfile(depth=1000)
        qos = QoSProfile(depth=10)
        self.malformed = 0
        self._decoders = {}  # per topic: the decoder keeps that topic's joint names parsed once
        self._subscribe_raw(JointState, "/joint_states", self._on_joint_states, deep)
        sensors = sensor_qos(depth=10)  # (coman_ros.qos: the IMU and the F/T)
        self.node.create_subscription(Odometry, "/ground_truth/odom", self._decoding(decode_odometry, self._on_odom),
                                      qos, raw=True)
        for ft in ("l_ankle", "r_ankle"):
            self.node.create_subscription(WrenchStamped, f"/ft/{ft}", self._decoding(
                decode_wrench_stamped, lambda m, k=ft: self._on_ft(k, m)), sensors, raw=True)
        if limb_commands:  # (one message per impedance process: coman_ros.limb_command)
            self._command_layouts = CommandLayouts(self.desc)
            self._limb_joints = {limb: self.desc.limb_index(limb) for limb in LIMBS}
            self._command_values = np.zeros((2, self.desc.n_joints))  # q_d, tau in the robot's order
            self._subscribe_raw(JointState, COMMAND_TOPIC, self._on_command, deep, layouts=len(LIMBS))
        self.latest: dict[str, object] = {}
        self.solution_arrivals: list[float] = []
        self.solution_sources: list[float] = []
        self.solution_sequences: list[int] = []  # each one's publication sequence number (per publisher, from 1)
        self._solution_input = None
        if ik_topics:
            # sampled after every spin (coman_ros.sampled), not called back: rclpy's EventsExecutor cannot give a
            # callback the message's info, whose source timestamp says when (so by whom) a solution was written
            self._decoders["/cartesian/solution"] = JointStateDecoder()
            self._sampler = InputSampler(self.node)
            self._solution_input = self._sampler.subscribe(JointState, "/cartesian/solution", qos, raw=True)
            self.node.create_subscription(PointStamped, "/cartesian/com_position", self._on_com, qos)
            self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos)
            for task in IK_TASK_TOPICS:
                self.node.create_subscription(Float64MultiArray, f"/cartesian/{task}/task_error",
                                              lambda m, k=task: self._on_error(k, m), qos)
                self.node.create_subscription(PoseStamped, f"/cartesian/{task}/current_reference",
                                              lambda m, k=task: self._on_reference(k, m), qos)
        self.start_spinning()

    def _subscribe_raw(self, msg_type, topic: str, callback, qos, layouts: int = 1) -> None:
        """A JointState topic taken as bytes, `callback` called with its decoded view (coman_ros.cdr)."""
        decoder = self._decoders[topic] = JointStateDecoder(layouts)
        self.node.create_subscription(msg_type, topic, self._decoding(decoder.decode, callback), qos, raw=True)

    def _decoding(self, decode, callback):
        """A raw callback: malformed bytes (a fuzzer's) are counted in `malformed` and not recorded."""
        def on_bytes(data):
            try:
                msg = decode(data)
            except CdrError:
                self.malformed += 1
                return
            callback(msg)
        return on_bytes

    def _append(self, key, row):
        with self._lock:
            self.series.setdefault(key, []).append(row)

    def _on_joint_states(self, msg):
        t = header_seconds(msg)
        self.latest_joint_stamp = t
        n = self.desc.n_joints
        if len(msg.position) == n and len(msg.velocity) == n and len(msg.effort) == n:  # rows of one width
            self._append("joint_states", np.concatenate(([t], msg.position, msg.velocity, msg.effort)))

    def _on_odom(self, msg):
        self._append("odom", np.concatenate(([header_seconds(msg)], msg.position, msg.orientation)))  # x y z, qx qy qz qw

    def _on_ft(self, key, msg):
        self._append(f"ft_{key}", np.concatenate(([header_seconds(msg)], msg.force, msg.torque)))

    def _on_command(self, msg):
        """A command of whole limbs: a row per limb. One the bridge must refuse for its names or lengths (a
        fuzzer's) is not recorded."""
        layout = self._command_layouts.of(msg.name)
        n = len(msg.name)
        if isinstance(layout, str) or len(msg.position) != n or len(msg.effort) != n:
            return
        limbs, slots = layout
        values, t = self._command_values, header_seconds(msg)
        values[0, slots], values[1, slots] = msg.position, msg.effort
        for limb in limbs:
            joints = self._limb_joints[limb]
            self._append(f"limb_{limb}", np.concatenate(([t], values[0, joints], values[1, joints])))

    def before_destroy(self) -> None:
        if self._solution_input is not None:
            self._sampler.destroy()

    def after_spin(self) -> None:
        if self._solution_input is None:
            return
        while (taken := self._solution_input.take_with_info()) is not None:
            data, info = taken
            try:
                msg = self._decoders["/cartesian/solution"].decode(data)
            except CdrError:
                self.malformed += 1
                continue
            self._on_solution(msg, info["source_timestamp"], info.get("publication_sequence_number"))

    def _on_solution(self, msg, source_ns: int, sequence: int | None = None):
        self.latest["solution"] = msg
        if len(msg.position) == self.desc.n_joints:
            row = np.concatenate(([header_seconds(msg)], msg.position))
            with self._lock:  # (one lock for the three lists: their rows stay aligned)
                self.solution_arrivals.append(time.monotonic())
                self.solution_sources.append(source_ns * 1e-9)
                self.solution_sequences.append(-1 if sequence is None else int(sequence))
                self.series.setdefault("solution", []).append(row)

    def _on_com(self, msg: PointStamped):
        p = msg.point
        self._append("com_position", np.array([header_seconds(msg), p.x, p.y, p.z]))

    def _on_error(self, task, msg: Float64MultiArray):
        self._append(f"error_{task}", np.concatenate(([self.latest_joint_stamp], msg.data)))

    def _on_reference(self, task, msg: PoseStamped):
        self.latest[f"reference_{task}"] = msg
        p, o = msg.pose.position, msg.pose.orientation
        self._append(f"reference_{task}", np.array([header_seconds(msg), p.x, p.y, p.z, o.x, o.y, o.z, o.w]))

    def _on_diagnostics(self, msg: DiagnosticArray):
        for status in msg.status:
            if status.name == "wbc: cycle":
                values = {kv.key: kv.value for kv in status.values}
                try:
                    row = [float(values[k]) for k in DIAGNOSTIC_KEYS]
                except (KeyError, ValueError):
                    return
                self._append("diagnostics", np.array([header_seconds(msg)] + row))

    def keys(self) -> list[str]:
        with self._lock:
            return list(self.series)

    def count(self, key) -> int:
        with self._lock:
            return len(self.series.get(key, ()))

    def array(self, key) -> np.ndarray:
        with self._lock:
            rows = list(self.series.get(key, ()))
        return np.array(rows) if rows else np.zeros((0, 1))

    def counts(self) -> dict[str, int]:
        """Rows recorded so far per series: a mark from which `since` reads (a phase, a robot session)."""
        with self._lock:
            return {k: len(v) for k, v in self.series.items()}

    def since(self, counts: dict[str, int]) -> "RecordedSince":
        return RecordedSince(self, counts)


class RecordedSince:
    """The rows a Recorder recorded after `counts` (Recorder.counts()), with the Recorder's `array`/`keys`."""

    def __init__(self, rec: Recorder, counts: dict[str, int]):
        self._rec, self._counts = rec, dict(counts)

    def array(self, key) -> np.ndarray:
        return self._rec.array(key)[self._counts.get(key, 0):]

    def keys(self) -> list[str]:
        return self._rec.keys()
