"""`coman fuzz`: every input of the live graph fed malformed data, with a monitor on every joint command.

The graph (bridge in lockstep, five impedance processes, the IK, the teleop node) runs as in `coman demo`. Then:

  flood     a subprocess publishes malformed /cartesian/r_wrist/reference, /cartesian/solution and
            /sim/external_wrench (FLOOD_TOPICS) as fast as it can up to `--flood-rate` each (10 kHz); the IK's
            ticks and the limbs' commands per second of robot time are compared with those before the flood
  topics    hypothesis draws messages for every subscribed topic of every node, each malformed at least one way
            for its receiver: NaN/inf, wrong array lengths, unknown, repeated, missing or another limb's joints,
            positions beyond the joint limits, unknown frames, non-unit quaternions, targets out of reach, old or
            future stamps (on otherwise valid content), unknown task names
  params    hypothesis draws invalid values for every parameter of every node, from the node's own descriptors:
            out of range, NaN/inf, wrong type, not one of the choices, read-only, undeclared, unset, and the
            impedance nodes' unstable gain pairs and inverted contact hysteresis; each must be refused and leave
            the value as it was

Meanwhile a monitor checks every /cartesian/solution, /impedance/command and /joint_states published by
the nodes (finite, the right sizes, positions within the joint limits, velocities and torques within theirs) and
the graph's processes. The summary table: messages sent per topic, rejections logged per node, crashes, non-finite
commands, limit violations, rates. Messages the fuzzer publishes on the nodes' own output topics carry the
header.frame_id FUZZ_MARK (no node reads a JointState's frame_id), so the monitor tells them apart.

`python -m coman_bringup.fuzz flood --seconds S --rate HZ` is the flooding subprocess (prints one JSON line).
"""
from __future__ import annotations

import argparse
import json
import math
import re
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from coman_bringup.background import BackgroundNode
from coman_description import LIMBS, load_description
from coman_ros.limb_command import COMMAND_TOPIC, CommandLayouts

FUZZ_MARK = "fuzz"
NS = 1_000_000_000
LIMIT_TOLERANCE = 1e-6  # rad, rad/s, N m: float rounding, not a margin
TASK_TOPICS = ("l_wrist", "r_wrist", "l_sole", "r_sole", "com")
TELEOP_TASKS = TASK_TOPICS
NODES = ("/sim_bridge", *(f"/impedance/{limb}" for limb in LIMBS), "/wbc", "/teleop", "/cartesian_stiffness")
# The flood's inputs: the IK's (a reference), the limbs' (the solution) and the bridge's (a push), each sampled by
# its node's loop. Its push: FLOOD_PUSH_FORCE_N on FLOOD_PUSH_BODY, far above the largest max_external_force the
# bridge accepts (5 000 N), so the bridge must reject every one (it would throw the robot); the hypothesis
# examples push r_wrist or an unknown link, so the bridge's rejections on that body are the flood's.
FLOOD_TOPICS = ("/cartesian/r_wrist/reference", "/cartesian/solution", "/sim/external_wrench")
FLOOD_PUSH_BODY = "Waist"
FLOOD_PUSH_FORCE_N = 1e6


def _desc():
    return load_description()


def command_of(limb: str) -> str:
    """The key of a limb's commands in Monitor.stamps (they come on one topic for all the limbs)."""
    return f"{COMMAND_TOPIC} ({limb})"


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


# A std_msgs/Header in CDR, as a raw message starts: 4 bytes of encapsulation, stamp.sec, stamp.nanosec, then
# frame_id as a uint32 length (with its terminating NUL) and its bytes.
_FUZZ_FRAME = struct.pack("<I", len(FUZZ_MARK) + 1) + FUZZ_MARK.encode() + b"\0"


def _is_fuzz_mark(raw: bytes) -> bool:
    """Whether a raw serialised message with a Header first carries the fuzzer's frame_id."""
    return raw[12:12 + len(_FUZZ_FRAME)] == _FUZZ_FRAME


def _set_stamp(header, t_s: float) -> None:
    ns = min(max(int(t_s * NS), 0), (2**31 - 1) * NS)
    header.stamp.sec, header.stamp.nanosec = divmod(ns, NS)


# ---------------------------------------------------------------------------------------------- the monitor
@dataclass
class Violation:
    topic: str
    what: str
    stamp_s: float


class Monitor(BackgroundNode):
    """Checks everything the nodes publish towards the joints; counts the messages per stamp for the rates.

    Its own rclpy context and executor thread (like coman_bringup.recorder.Recorder). `latest_joint_stamp` and
    `wait_for` make it usable with series.wait_sim_time.
    """

    def __init__(self, domain_id: int):
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState

        super().__init__(domain_id, "fuzz_monitor")
        desc = _desc()
        self.desc = desc
        self._lock = threading.Lock()
        self.latest_joint_stamp = -1.0
        self.checked: dict[str, int] = {}
        self.nonfinite = 0
        self.limit_violations = 0
        self.size_errors = 0
        self.examples: list[Violation] = []
        self.stamps: dict[str, list[int]] = {}  # topic -> stamps (ns) of the nodes' messages, in arrival order
        qos = QoSProfile(depth=100)
        # raw, decoded by coman_ros.cdr: six topics at 1 kHz typed would cost the monitor more than a core, and the
        # fuzzer's malformed bytes on them (publish_malformed_bytes) are skipped as the nodes skip them
        self.malformed_seen = 0
        # bytes the nodes' decoder (coman_ros.cdr) rejects are the fuzzer's (publish_malformed_bytes), not the IK's
        self._on_solution_bytes = self._decoding(
            lambda m: self._check("/cartesian/solution", m, ("position", "velocity")))
        self.node.create_subscription(JointState, "/joint_states", self._decoding(self._on_joint_states), qos,
                                      raw=True)
        # raw: the flood's own messages on this topic (10 kHz) are told from the IK's by their frame_id before
        # anything is deserialised, or the monitor could not keep up and would drop the IK's among them
        self.node.create_subscription(JointState, "/cartesian/solution", self._on_solution_raw, qos, raw=True)
        self._command_layouts = CommandLayouts(desc)
        self.node.create_subscription(JointState, COMMAND_TOPIC, self._decoding(self._on_command, len(LIMBS)), qos,
                                      raw=True)
        self._limits = (desc.lower, desc.upper, desc.velocity_limit, desc.effort_limit)
        self._all_joints = np.arange(desc.n_joints)
        self.start_spinning()

    def _decoding(self, callback, layouts: int = 1):
        from coman_ros.cdr import CdrError, JointStateDecoder

        decoder = JointStateDecoder(layouts)

        def on_bytes(data):
            try:
                msg = decoder.decode(data)
            except CdrError:
                self.malformed_seen += 1
                return
            callback(msg)
        return on_bytes

    def _violation(self, topic: str, what: str, msg, kind: str) -> None:
        with self._lock:
            setattr(self, kind, getattr(self, kind) + 1)
            if len(self.examples) < 20:
                self.examples.append(Violation(topic, what, _stamp_ns(msg) / NS))

    def _check(self, topic: str, msg, fields, joints=None) -> None:
        """Sizes, finiteness and limits of the `fields` of a JointState naming `joints` (indices in the robot's
        order; default: all the robot's joints in its order)."""
        with self._lock:
            self.checked[topic] = self.checked.get(topic, 0) + 1
            self.stamps.setdefault(topic, []).append(_stamp_ns(msg))
        if joints is None:
            if list(msg.name) != list(self.desc.joint_names):
                self._violation(topic, f"names {list(msg.name)[:3]}...", msg, "size_errors")
                return
            joints = self._all_joints
        lower, upper, velocity_limit, effort_limit = (limit[joints] for limit in self._limits)
        n = len(lower)
        for name in fields:
            values = np.asarray(getattr(msg, name), dtype=float)
            if values.shape != (n,):
                self._violation(topic, f"{name} has {values.size} values for {n} joints", msg, "size_errors")
                continue
            if not np.isfinite(values).all():
                self._violation(topic, f"{name} not finite", msg, "nonfinite")
                continue
            if name == "position":
                bad = (values < lower - LIMIT_TOLERANCE) | (values > upper + LIMIT_TOLERANCE)
            elif name == "velocity":
                bad = np.abs(values) > velocity_limit + LIMIT_TOLERANCE
            else:
                bad = np.abs(values) > effort_limit + LIMIT_TOLERANCE
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                self._violation(topic, f"{name} of {msg.name[k]} = {values[k]:.6g} beyond its limit", msg,
                                "limit_violations")

    def _on_joint_states(self, msg):
        if msg.header.frame_id == FUZZ_MARK:
            return
        self.latest_joint_stamp = _stamp_ns(msg) / NS
        # the torque the bridge applied, each joint against its own limit: the bridge's clamp, which the fuzzer's
        # forged "huge torque" commands exercise (what the limbs command is checked on their own topics)
        self._check("/joint_states", msg, ("effort",))

    def _on_solution_raw(self, raw: bytes):
        if not _is_fuzz_mark(raw):
            self._on_solution_bytes(raw)

    def _on_command(self, msg):
        """A limbs' command (coman_ros.limb_command): whole limbs, each limb's stamps counted apart."""
        if msg.header.frame_id == FUZZ_MARK:
            return
        layout = self._command_layouts.of(msg.name)
        if isinstance(layout, str):
            self._violation(COMMAND_TOPIC, f"names: {layout}", msg, "size_errors")
            return
        limbs, joints = layout
        self._check(COMMAND_TOPIC, msg, ("position", "velocity", "effort"), joints)
        with self._lock:
            for limb in limbs:
                self.stamps.setdefault(command_of(limb), []).append(_stamp_ns(msg))

    def per_robot_second(self, topic: str, start_s: float, end_s: float) -> float:
        """Distinct stamps of `topic` in [start_s, end_s) of robot time, per robot second."""
        with self._lock:
            stamps = set(self.stamps.get(topic, ()))
        lo, hi = int(start_s * NS), int(end_s * NS)
        return sum(1 for t in stamps if lo <= t < hi) / max(end_s - start_s, 1e-9)


# ---------------------------------------------------------------------------------------------- message strategies
def message_strategies():
    """{topic: strategy of (defect, build)} where build(now_s) makes the message; every one is malformed for its
    receiver in at least the way `defect` says."""
    from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, WrenchStamped
    from hypothesis import strategies as st
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import String

    desc = _desc()
    joints = list(desc.joint_names)
    frames = set(desc.frames) | {"", "world"}
    nonfinite = st.sampled_from([math.nan, math.inf, -math.inf])
    huge = st.floats(1e6, 1e308).flatmap(lambda x: st.sampled_from([x, -x]))
    text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=30)
    unknown_joint = text.filter(lambda s: s not in joints)
    unknown_frame = text.filter(lambda s: s not in frames)
    # old or future: absolute (0, or 1e4 s up to what an int32 second allows) or relative to the robot's time (resolved at
    # publish time), at least 1 s away: beyond every tolerance of the nodes (0.5 s)
    bad_stamp = st.one_of(
        st.just(("abs", 0.0)),
        st.tuples(st.just("abs"), st.floats(1e4, 2.0**31 - 1)),
        st.tuples(st.just("rel"), st.floats(-1e4, -1.0)),
        st.tuples(st.just("rel"), st.floats(1.0, 1e4)),
    )
    any_stamp = st.one_of(bad_stamp, st.just(("rel", 0.0)))

    def when(stamp, now_s: float) -> float:
        kind, value = stamp
        return value if kind == "abs" else now_s + value

    def joint_state(names, position, velocity, effort, stamp):
        def build(now_s):
            msg = JointState()
            msg.header.frame_id = FUZZ_MARK
            _set_stamp(msg.header, when(stamp, now_s))
            msg.name = list(names)
            msg.position, msg.velocity, msg.effort = ([float(v) for v in a] for a in (position, velocity, effort))
            return msg
        return build

    @st.composite
    def joint_states(draw, group: str, defects):
        names = list(desc.limbs[group]) if group in LIMBS else list(joints)
        idx = desc.index(names)
        arrays = {"position": list(desc.home[idx]), "velocity": [0.0] * len(names), "effort": [0.0] * len(names)}
        defect = draw(st.sampled_from(defects))
        k = draw(st.integers(0, len(names) - 1))
        field_name = draw(st.sampled_from(sorted(arrays)))
        stamp = draw(bad_stamp if group == "measured" or defect == "stamp" else any_stamp)
        if defect == "nan":
            arrays[field_name][k] = draw(nonfinite)
        elif defect == "length":
            if draw(st.booleans()):
                arrays[field_name].pop()
            else:
                arrays[field_name].append(draw(st.floats(-1.0, 1.0)))
        elif defect == "unknown joint":
            names[k] = draw(unknown_joint)
        elif defect == "repeated joint":
            names[k] = names[(k + 1) % len(names)]
        elif defect == "missing joint":
            del names[k]
            for a in arrays.values():
                del a[k]
        elif defect == "another limb's joint":
            names[k] = draw(st.sampled_from([j for j in joints if j not in names]))
        elif defect == "beyond limits":
            j = int(idx[k])
            excess = draw(st.floats(1e-3, 1e300))
            if draw(st.booleans()):
                arrays["position"][k] = desc.upper[j] + excess if draw(st.booleans()) else desc.lower[j] - excess
            else:
                arrays["velocity"][k] = (desc.velocity_limit[j] + excess) * draw(st.sampled_from([1.0, -1.0]))
        elif defect == "huge torque":  # well-formed and current: the bridge must clamp it
            arrays["effort"][k] = draw(huge)
            stamp = ("rel", 0.0)
        return defect, joint_state(names, arrays["position"], arrays["velocity"], arrays["effort"], stamp)

    @st.composite
    def imu(draw):
        defect = draw(st.sampled_from(["nan", "non-unit quaternion", "stamp"]))
        quat = [0.0, 0.0, 0.0, 1.0]
        stamp = draw(bad_stamp) if defect == "stamp" else draw(any_stamp)
        if defect == "nan":
            quat[draw(st.integers(0, 3))] = draw(nonfinite)
        elif defect == "non-unit quaternion":
            scale = draw(st.one_of(st.floats(0.0, 0.5), st.floats(1.5, 1e300)))
            quat = [scale * v for v in draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)
                                            .filter(lambda q: abs(math.hypot(*q) - 1.0) < 0.5
                                                    and math.hypot(*q) > 0.5))]

        def build(now_s):
            msg = Imu()
            _set_stamp(msg.header, when(stamp, now_s))
            msg.header.frame_id = "imu_link"
            o = msg.orientation
            o.x, o.y, o.z, o.w = quat
            return msg
        return defect, build

    @st.composite
    def wrench(draw):
        defect = draw(st.sampled_from(["nan", "stamp"]))
        force_z = draw(nonfinite) if defect == "nan" else 0.0  # 0 N: the foot would leave stance if taken
        stamp = draw(bad_stamp) if defect == "stamp" else draw(any_stamp)

        def build(now_s):
            msg = WrenchStamped()
            _set_stamp(msg.header, when(stamp, now_s))
            msg.wrench.force.z = force_z
            return msg
        return defect, build

    @st.composite
    def external_wrench(draw):
        # (a valid push is not malformed: only bad ones are sent, and the robot must not feel them)
        defect = draw(st.sampled_from(["nan", "unknown link", "huge force", "huge torque"]))
        body = draw(text.filter(lambda s: s.strip() not in ("", "world"))) if defect == "unknown link" else "r_wrist"
        values = [0.0] * 6
        if defect == "nan":
            values[draw(st.integers(0, 5))] = draw(nonfinite)
        elif defect == "huge force":
            values[draw(st.integers(0, 2))] = draw(st.floats(1e3, 1e12))
        elif defect == "huge torque":
            values[draw(st.integers(3, 5))] = draw(st.floats(1e3, 1e12))
        else:
            values[2] = 1.0

        def build(now_s):
            msg = WrenchStamped()
            _set_stamp(msg.header, now_s)
            msg.header.frame_id = body
            f, m = msg.wrench.force, msg.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = values
            return msg
        return defect, build

    @st.composite
    def pose(draw, task: str):
        defects = ["nan", "unknown frame", "out of reach"] + ([] if task == "com" else ["non-unit quaternion"])
        defect = draw(st.sampled_from(defects))
        position = draw(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3))
        quat = [0.0, 0.0, 0.0, 1.0]
        frame = draw(st.sampled_from(["world", "Waist", "r_wrist", "l_sole"]))
        if defect == "nan":
            values = position + quat
            values[draw(st.integers(0, 6))] = draw(nonfinite)
            position, quat = values[:3], values[3:]
        elif defect == "unknown frame":
            frame = draw(unknown_frame)
        elif defect == "out of reach":
            frame = "world"
            direction = draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
                lambda v: math.hypot(*v) > 0.1))
            distance = draw(st.floats(3.0, 1e300))
            position = [distance * v / math.hypot(*direction) for v in direction]
        else:
            quat = [v * draw(st.one_of(st.floats(0.0, 0.9), st.floats(1.1, 1e300))) for v in quat]
        stamp = draw(any_stamp)

        def build(now_s):
            msg = PoseStamped()
            _set_stamp(msg.header, when(stamp, now_s))
            msg.header.frame_id = frame
            p, o = msg.pose.position, msg.pose.orientation
            p.x, p.y, p.z = position
            o.x, o.y, o.z, o.w = quat
            return msg
        return defect, build

    @st.composite
    def twist_stamped(draw):
        defect = draw(st.sampled_from(["nan", "unknown frame"]))
        values = [0.0] * 6
        frame = "world"
        if defect == "nan":
            values[draw(st.integers(0, 5))] = draw(nonfinite)
        else:
            frame = draw(unknown_frame)
            values[draw(st.integers(0, 5))] = draw(st.floats(-0.05, 0.05))
        stamp = draw(any_stamp)

        def build(now_s):
            msg = TwistStamped()
            _set_stamp(msg.header, when(stamp, now_s))
            msg.header.frame_id = frame
            t = msg.twist
            t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = values
            return msg
        return defect, build

    @st.composite
    def cmd_vel(draw):
        values = [0.0] * 6
        values[draw(st.integers(0, 5))] = draw(nonfinite)

        def build(now_s):
            msg = Twist()
            msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z = values
            return msg
        return "nan", build

    @st.composite
    def select(draw):
        name = draw(text.filter(lambda s: s.strip() not in TELEOP_TASKS))
        return "unknown task", lambda now_s: String(data=name)

    robot_defects = ["nan", "length", "unknown joint", "repeated joint", "missing joint"]
    out = {
        "/joint_states": (JointState, joint_states("measured", robot_defects + ["stamp"])),
        "/imu/data": (Imu, imu()),
        "/ft/l_ankle": (WrenchStamped, wrench()),
        "/ft/r_ankle": (WrenchStamped, wrench()),
        "/sim/external_wrench": (WrenchStamped, external_wrench()),
        "/cartesian/solution": (JointState, joint_states("all", robot_defects + ["beyond limits", "stamp"])),
        "/cmd_vel": (Twist, cmd_vel()),
        "/teleop/select": (String, select()),
    }
    # a command of one limb, or of all (coman_ros.limb_command); another limb's joint makes both limbs partial
    out[COMMAND_TOPIC] = (JointState, st.one_of(
        *(joint_states(limb, robot_defects + ["another limb's joint", "stamp", "huge torque"]) for limb in LIMBS),
        joint_states("all", robot_defects + ["stamp", "huge torque"])))
    for task in TASK_TOPICS:
        out[f"/cartesian/{task}/reference"] = (PoseStamped, pose(task))
        out[f"/cartesian/{task}/velocity_reference"] = (TwistStamped, twist_stamped())
    return out


# ---------------------------------------------------------------------------------------------- parameter strategies
def _type_values():
    """A strategy of (ParameterType, value) for every parameter type, any value."""
    from hypothesis import strategies as st
    from rclpy.parameter import Parameter

    T = Parameter.Type
    floats = st.floats(allow_nan=True, allow_infinity=True)
    ints = st.integers(-2**63, 2**63 - 1)
    text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=20)
    return {
        T.BOOL: st.booleans(), T.INTEGER: ints, T.DOUBLE: floats, T.STRING: text,
        T.BYTE_ARRAY: st.lists(st.binary(min_size=1, max_size=1), max_size=4),
        T.BOOL_ARRAY: st.lists(st.booleans(), max_size=4), T.INTEGER_ARRAY: st.lists(ints, max_size=4),
        T.DOUBLE_ARRAY: st.lists(floats, max_size=4), T.STRING_ARRAY: st.lists(text, max_size=4),
    }


def parameter_strategy(catalogue: dict):
    """Strategy of (node, kind, Parameter) that each node must refuse, from `catalogue` = {node: {name:
    (descriptor, current value)}} read from the nodes' parameter services."""
    from hypothesis import strategies as st
    from rclpy.parameter import Parameter

    from coman_impedance.gains import CONTROL_PERIOD_S

    desc = _desc()
    frames = set(desc.frames) | {"world"}
    by_type = _type_values()

    @st.composite
    def invalid(draw, node: str):
        params = catalogue[node]
        name = draw(st.sampled_from(sorted(params)))
        descriptor, current = params[name]
        kind_type = Parameter.Type(descriptor.type)
        kinds = ["wrong type", "unset", "undeclared"]
        if descriptor.read_only:
            kinds.append("read-only")
        if descriptor.floating_point_range or descriptor.integer_range:
            kinds.append("out of range")
        if kind_type == Parameter.Type.DOUBLE:
            kinds.append("nan/inf")
        if descriptor.additional_constraints.startswith("one of:") or name == "frame":
            kinds.append("not a choice")
        if name.startswith("damping.") and current > 0.0:
            kinds.append("unstable gains")
        if name == "contact_force_hysteresis":
            kinds.append("hysteresis above threshold")
        if name == "stiffness" and node == "/cartesian_stiffness":
            kinds.append("bad stiffness matrix")
        kind = draw(st.sampled_from(kinds))
        if kind == "wrong type":
            other = draw(st.sampled_from([t for t in by_type if t != kind_type]))
            return node, kind, Parameter(name, other, draw(by_type[other]))
        if kind == "unset":
            return node, kind, Parameter(name, Parameter.Type.NOT_SET, None)
        if kind == "undeclared":
            other = draw(st.text(st.characters(min_codepoint=97, max_codepoint=122), min_size=1, max_size=12)
                         .filter(lambda s: s not in params))
            return node, kind, Parameter(other, Parameter.Type.DOUBLE, 1.0)
        if kind == "read-only":
            return node, kind, Parameter(name, kind_type, draw(by_type[kind_type]))
        if kind == "nan/inf":
            return node, kind, Parameter(name, kind_type, draw(st.sampled_from([math.nan, math.inf, -math.inf])))
        if kind == "out of range":
            if descriptor.floating_point_range:
                r = descriptor.floating_point_range[0]
                lo, hi = min(r.from_value, r.to_value), max(r.from_value, r.to_value)
                margin = 1e-5 * max(1.0, abs(lo), abs(hi))  # rclpy takes values within 1e-6 (relative) of a bound
                value = draw(st.one_of(st.floats(max_value=lo - margin, allow_infinity=False),
                                       st.floats(min_value=hi + margin, allow_infinity=False)))
                return node, kind, Parameter(name, kind_type, value)
            r = descriptor.integer_range[0]
            lo, hi = min(r.from_value, r.to_value), max(r.from_value, r.to_value)
            value = draw(st.one_of(st.integers(-2**63, lo - 1), st.integers(hi + 1, 2**63 - 1)))
            return node, kind, Parameter(name, kind_type, value)
        if kind == "not a choice":
            allowed = frames if name == "frame" else {
                c.strip() for c in descriptor.additional_constraints[len("one of:"):].split(",")}
            value = draw(by_type[Parameter.Type.STRING].filter(lambda s: s not in allowed))
            return node, kind, Parameter(name, kind_type, value)
        if kind == "bad stiffness matrix":  # a length no matrix has, NaN/inf, not symmetric, not positive definite
            # (an empty list is no request, which the node accepts: not drawn)
            defect = draw(st.sampled_from(["length", "nan/inf", "asymmetric", "not positive definite"]))
            if defect == "length":
                values = draw(st.lists(st.floats(1.0, 1e4), min_size=1, max_size=40)
                              .filter(lambda v: len(v) not in (3, 6, 9, 36)))
            elif defect == "nan/inf":
                values = draw(st.lists(st.floats(1.0, 1e4), min_size=6, max_size=6))
                values[draw(st.integers(0, 5))] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
            elif defect == "asymmetric":
                values = [500.0, 10.0, 0.0, 0.0, 500.0, 0.0, 0.0, 0.0, 500.0]
                values[1] += draw(st.floats(1.0, 1e3))
            else:
                values = draw(st.lists(st.floats(-1e4, 0.0), min_size=3, max_size=3))
            return node, kind, Parameter(name, Parameter.Type.DOUBLE_ARRAY, values)
        if kind == "unstable gains":  # damping well below stiffness * step: the delayed loop is unstable
            stiffness = params["stiffness." + name.split(".", 1)[1]][1]
            value = draw(st.floats(0.0, 0.5 * stiffness * CONTROL_PERIOD_S))
            return node, kind, Parameter(name, kind_type, value)
        threshold = params["contact_force_threshold"][1]
        return node, kind, Parameter(name, kind_type, draw(st.floats(threshold + 1.0, 300.0)))

    return st.sampled_from(sorted(catalogue)).flatmap(invalid)


def _parameter_value(msg_value):
    from rclpy.parameter import parameter_value_to_python

    return parameter_value_to_python(msg_value)


# ---------------------------------------------------------------------------------------------- the fuzzer
class Fuzzer(BackgroundNode):
    """The test's publishing node: a publisher per input topic and a parameter client per node."""

    spin_timeout_s = 0.05

    def __init__(self, domain_id: int):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import QoSProfile

        super().__init__(domain_id, "fuzz_probe")
        self.strategies = message_strategies()
        self.publishers = {topic: self.node.create_publisher(kind, topic, QoSProfile(depth=10))
                           for topic, (kind, _) in self.strategies.items()}
        self.clients = {name: AsyncParameterClient(self.node, name) for name in NODES}
        self.sent: dict[str, int] = {}
        self.defects: dict[str, int] = {}
        self.parameter_sets: dict[str, int] = {}
        self.accepted_invalid: list[str] = []
        self.start_spinning(SingleThreadedExecutor(context=self.context))

    def wait_matched(self, timeout_s: float = 60.0) -> list[str]:
        """Topics with no subscriber yet after `timeout_s` (wait until every node has subscribed)."""
        deadline = time.monotonic() + timeout_s
        missing = list(self.publishers)
        while missing and time.monotonic() < deadline:
            missing = [t for t, p in self.publishers.items() if p.get_subscription_count() == 0]
            time.sleep(0.05)
        return missing

    def publish_malformed_bytes(self, per_topic: int, seed: int = 0, pace_s: float = 0.002) -> dict[str, int]:
        """Serialized bytes that are no message of the topic's type, on every control-rate input the nodes decode
        themselves (coman_ros.cdr): valid messages cut short, a count patched past the end, random bytes, another
        encapsulation. Returns the number sent per topic."""
        import random

        from rclpy.serialization import serialize_message

        rng = random.Random(seed)
        sent = {}
        for topic in WIRE_TOPICS:
            publisher = self.publishers.get(topic)
            if publisher is None:
                continue
            valid = serialize_message(publisher.msg_type())
            for k in range(per_topic):
                kind = k % 4
                if kind == 0:  # cut short (at least past the encapsulation, so the reader gets to the fields)
                    data = valid[:rng.randrange(0, max(1, len(valid) - 1))]
                elif kind == 1:  # a length or count pointing far past the end
                    data = bytearray(valid) + bytes(8)
                    offset = 4 * rng.randrange(1, len(data) // 4)
                    data[offset:offset + 4] = (0x7FFFFFF0).to_bytes(4, "little")
                    data = bytes(data)
                elif kind == 2:
                    data = bytes(rng.getrandbits(8) for _ in range(rng.randrange(0, 200)))
                else:  # another encapsulation than CDR little-endian
                    data = b"\x01\x00" + valid[2:]
                if _decodes(publisher.msg_type, data):  # a well-formed message after all: make it another encoding
                    data = b"\x01" + data[1:] if data else b"\x01"
                publisher.publish(data)
                sent[topic] = sent.get(topic, 0) + 1
                time.sleep(pace_s)
        return sent

    def publish_topics(self, examples: int, clock, seed: int | None = None, pace_s: float = 0.002) -> None:
        """`examples` hypothesis-drawn messages over all input topics; `clock()` = the robot's time now [s]."""
        from hypothesis import HealthCheck, Phase, given, settings
        from hypothesis import seed as with_seed

        def publish(topic, example):
            defect, build = example
            self.publishers[topic].publish(build(clock()))
            self.sent[topic] = self.sent.get(topic, 0) + 1
            self.defects[defect] = self.defects.get(defect, 0) + 1
            time.sleep(pace_s)

        def sender(topic):
            @settings(max_examples=max(1, examples // len(self.strategies)), deadline=None, database=None,
                      derandomize=seed is None, phases=[Phase.generate], suppress_health_check=list(HealthCheck))
            @given(self.strategies[topic][1])
            def send(example):
                publish(topic, example)
            return with_seed(seed)(send) if seed is not None else send

        # one hypothesis run per topic: each topic gets its share (one run over all would favour the first ones)
        for topic in sorted(self.strategies):
            sender(topic)()

    def catalogue(self, timeout_s: float = 30.0) -> dict:
        """{node: {name: (descriptor, value)}} of every parameter of every node, from its services."""
        out = {}
        for name, client in self.clients.items():
            if not client.wait_for_services(timeout_sec=timeout_s):
                raise RuntimeError(f"no parameter services of {name}")
            names = self._call(lambda: client.list_parameters([], 0), name).result.names
            descriptors = self._call(lambda: client.describe_parameters(names), name).descriptors
            values = self._call(lambda: client.get_parameters(names), name).values
            if len(values) != len(names):  # a node with an unset parameter answers get_parameters with nothing
                values = [(self._call(lambda: client.get_parameters([n]), name).values or [None])[0] for n in names]
            out[name] = {n: (d, None if v is None else _parameter_value(v))
                         for n, d, v in zip(names, descriptors, values)
                         if not n.startswith("qos_overrides.") and n != "use_sim_time"}
        return out

    @staticmethod
    def _call(request, node: str, timeout_s: float = 10.0, attempts: int = 3):
        """The answer to `request()` (which sends a service request and returns its future), sent again when no
        answer came within `timeout_s`: a request or an answer can be lost while DDS is still matching the
        service's endpoints, or on a loaded machine (seen once in a fuzz run: list_parameters unanswered 20 s)."""
        for _ in range(attempts):
            future = request()
            deadline = time.monotonic() + timeout_s
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.002)
            if future.done():
                return future.result()
        raise TimeoutError(f"no answer from {node}'s parameter services ({attempts} x {timeout_s:g} s)")

    def set_parameters(self, examples: int, catalogue: dict, seed: int | None = None) -> None:
        """`examples` hypothesis-drawn invalid parameter sets; any that is accepted goes to `accepted_invalid`."""
        from hypothesis import HealthCheck, Phase, given, settings
        from hypothesis import seed as with_seed

        @settings(max_examples=examples, deadline=None, database=None, derandomize=seed is None,
                  phases=[Phase.generate], suppress_health_check=list(HealthCheck))
        @given(parameter_strategy(catalogue))
        def send(example):
            node, kind, param = example
            result = self._call(lambda: self.clients[node].set_parameters([param]), node).results[0]
            self.parameter_sets[node] = self.parameter_sets.get(node, 0) + 1
            self.defects[f"param {kind}"] = self.defects.get(f"param {kind}", 0) + 1
            if result.successful or not result.reason:
                self.accepted_invalid.append(f"{node} {param.name}={param.value!r} ({kind}): "
                                             f"{'accepted' if result.successful else 'refused without a reason'}")

        (with_seed(seed)(send) if seed is not None else send)()

    def changed_parameters(self, before: dict) -> list[str]:
        """Parameters whose value differs from the `before` catalogue."""
        after = self.catalogue()
        changed = []
        for node, params in before.items():
            for name, (_, value) in params.items():
                now = after[node].get(name, (None, "<gone>"))[1]
                same = now == value or (isinstance(value, float) and isinstance(now, float)
                                        and math.isnan(value) and math.isnan(now))
                if not same:
                    changed.append(f"{node} {name}: {value!r} -> {now!r}")
        return changed


# ---------------------------------------------------------------------------------------------- the flood
def flood(seconds: float, rate_hz: float, topics=FLOOD_TOPICS) -> dict:
    """Publish one malformed message on each of `topics` per period 1/rate_hz for `seconds` (as fast as Python
    can if that is slower); in the ROS environment of this process. Returns sent per topic and the achieved rate."""
    import rclpy
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    desc = _desc()
    rclpy.init()
    node = rclpy.create_node("fuzz_flood")
    messages, publishers = {}, {}
    for topic in topics:
        if topic.endswith("/reference"):
            msg = PoseStamped()
            msg.header.frame_id = "world"
            msg.pose.position.x = math.nan
            msg.pose.orientation.w = 1.0
            kind = PoseStamped
        elif topic == "/sim/external_wrench":
            msg = WrenchStamped()
            msg.header.frame_id = FLOOD_PUSH_BODY
            msg.wrench.force.x = FLOOD_PUSH_FORCE_N
            kind = WrenchStamped
        else:
            msg = JointState()
            msg.header.frame_id = FUZZ_MARK
            msg.name = list(desc.joint_names)
            msg.position = [math.nan] * desc.n_joints
            kind = JointState
        messages[topic] = msg
        publishers[topic] = node.create_publisher(kind, topic, QoSProfile(depth=10))
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in publishers.values()):
        time.sleep(0.05)
    sent = dict.fromkeys(topics, 0)
    period = 1.0 / rate_hz
    print("flooding", flush=True)
    start = time.perf_counter()
    next_send = start
    while True:
        now = time.perf_counter()
        if now - start >= seconds:
            break
        if now < next_send:
            time.sleep(min(next_send - now, 0.001) if next_send - now > 2e-4 else 0.0)
            continue
        for topic in topics:
            publishers[topic].publish(messages[topic])
            sent[topic] += 1
        next_send += period
        if now - next_send > 0.1:  # far behind: do not try to catch up with a burst
            next_send = now
    elapsed = time.perf_counter() - start
    node.destroy_node()
    rclpy.try_shutdown()
    return {"sent": sent, "seconds": elapsed, "rate_hz": {t: n / elapsed for t, n in sent.items()}}


def start_flood(env: dict, seconds: float, rate_hz: float) -> subprocess.Popen:
    """The flooding process, at the lowest CPU priority: a flood comes from another computer, whose CPU is not
    the robot's; what the robot's nodes pay is receiving and refusing it (DDS and their takes). Measured: it
    still sends 5.9 kHz per topic on the 2 shared cores (6.7 kHz at normal priority)."""
    return subprocess.Popen(["nice", "-n", "19", sys.executable, "-m", "coman_bringup.fuzz", "flood",
                             "--seconds", str(seconds), "--rate", str(rate_hz)],
                            env=env, stdout=subprocess.PIPE, text=True)


def finish_flood(proc: subprocess.Popen, timeout_s: float = 120.0) -> dict:
    out, _ = proc.communicate(timeout=timeout_s)
    lines = [line for line in out.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"the flood process failed (exit {proc.returncode}): {out[-500:]}")
    return json.loads(lines[-1])


# ---------------------------------------------------------------------------------------------- logs
_SUPPRESSED = re.compile(r"\((\d+) more like this suppressed\)")


def rejections_logged(graph) -> dict[str, tuple[int, int]]:
    """{process: (warning lines, rejections they report as suppressed)} from the node logs."""
    out = {}
    for name, node in graph.nodes.items():
        lines = [line for line in node.log_path.read_text(errors="replace").splitlines() if "[WARN]" in line] \
            if node.log_path.exists() else []
        suppressed = sum(int(m.group(1)) for line in lines for m in _SUPPRESSED.finditer(line))
        out[name] = (len(lines), suppressed)
    return out


def _decodes(msg_type, data: bytes) -> bool:
    """Whether coman_ros.cdr reads `data` as a message of `msg_type` (the nodes' decoders)."""
    from coman_ros.cdr import CdrError, JointStateDecoder, decode_imu, decode_wrench_stamped

    decode = {"JointState": JointStateDecoder().decode, "Imu": decode_imu,
              "WrenchStamped": decode_wrench_stamped}[msg_type.__name__]
    try:
        decode(data)
    except CdrError:
        return False
    return True


# The inputs the nodes decode from serialized bytes (coman_ros.cdr), and who logs each rejection: a process, or
# a limb (whose process is graph.limb_process[limb]: its own, or the one of all the limbs).
WIRE_TOPICS = {"/joint_states": ("waist", "wbc"), "/cartesian/solution": ("waist",),
               "/imu/data": ("left_leg",), "/ft/l_ankle": ("left_leg",),
               COMMAND_TOPIC: ("sim_bridge",)}


def log_lines(graph, name: str, text: str, logger: str | None = None) -> int:
    """graph.log_lines: lines of `name`'s process log with `text` (by `logger`, if given)."""
    return graph.log_lines(name, text, logger)


# ---------------------------------------------------------------------------------------------- the run
@dataclass
class FuzzRun:
    """One fuzz run on a started graph; `report` is what the summary table shows."""
    graph: object
    monitor: Monitor
    fuzzer: Fuzzer
    report: dict = field(default_factory=dict)

    def wait_robot_time(self, dt: float, timeout_s: float = 240.0) -> bool:
        from coman_bringup.series import wait_sim_time

        return wait_sim_time(self.monitor, self.graph, self.monitor.latest_joint_stamp + dt, timeout_s)

    def rates(self, start_s: float, end_s: float) -> dict:
        m = self.monitor
        limbs = [m.per_robot_second(command_of(limb), start_s, end_s) for limb in LIMBS]
        return {"ik_solutions_per_s": m.per_robot_second("/cartesian/solution", start_s, end_s),
                "limb_commands_per_s_min": min(limbs), "robot_s": end_s - start_s}

    def run_flood(self, seconds: float, rate_hz: float, baseline_s: float = 1.0) -> dict:
        t0 = self.monitor.latest_joint_stamp
        if not self.wait_robot_time(baseline_s):
            raise RuntimeError("the robot's time stopped before the flood")
        t1 = self.monitor.latest_joint_stamp
        proc = start_flood(self.graph.env, seconds, rate_hz)
        while proc.stdout.readline().strip() not in ("flooding", ""):  # its publishers are matched: it starts
            pass
        t1 = self.monitor.latest_joint_stamp
        result = finish_flood(proc)
        t2 = self.monitor.latest_joint_stamp
        flood = {"before": self.rates(t0, t1), "during": self.rates(t1, t2), **result}
        self.report["flood"] = flood
        return flood

    def run_topics(self, examples: int, seed: int | None = None) -> None:
        self.fuzzer.publish_topics(examples, lambda: max(self.monitor.latest_joint_stamp, 0.0), seed)

    def run_malformed_bytes(self, per_topic: int) -> dict[str, int]:
        sent = self.fuzzer.publish_malformed_bytes(per_topic)
        self.report["malformed_bytes_sent"] = sent
        return sent

    def run_parameters(self, examples: int, seed: int | None = None) -> None:
        before = self.fuzzer.catalogue()
        self.fuzzer.set_parameters(examples, before, seed)
        self.report["parameters_changed"] = self.fuzzer.changed_parameters(before)

    def summarize(self) -> dict:
        m, f = self.monitor, self.fuzzer
        self.report.update({
            "sent": dict(sorted(f.sent.items())), "defects": dict(sorted(f.defects.items())),
            "parameter_sets": dict(sorted(f.parameter_sets.items())), "accepted_invalid": f.accepted_invalid,
            "rejections_logged": rejections_logged(self.graph),
            "watchdog_trips": log_lines(self.graph, "sim_bridge", "damping only"),
            "crashed": [n for n, alive in self.graph.status().items() if not alive],
            "checked": dict(sorted(m.checked.items())), "nonfinite": m.nonfinite,
            "limit_violations": m.limit_violations, "size_errors": m.size_errors,
            "violation_examples": [f"{v.topic} t={v.stamp_s:.3f}: {v.what}" for v in m.examples],
            "robot_time_s": m.latest_joint_stamp,
        })
        return self.report


def format_table(report: dict) -> str:
    rows = ["", "messages sent per topic (each malformed for its receiver)"]
    rows += [f"  {topic:42s} {n:8d}" for topic, n in report["sent"].items()]
    if "flood" in report:
        fl = report["flood"]
        for topic, n in fl["sent"].items():
            rows.append(f"  {topic + ' (flood)':42s} {n:8d}   {fl['rate_hz'][topic]:7.0f} Hz achieved")
    for topic, n in report.get("malformed_bytes_sent", {}).items():
        rows.append(f"  {topic + ' (bytes)':42s} {n:8d}")
    rows += ["parameter sets per node (each invalid)"]
    rows += [f"  {node:42s} {n:8d}" for node, n in report["parameter_sets"].items()]
    rows += ["rejections logged per process (warning lines + rejections they report as suppressed)"]
    rows += [f"  {name:42s} {lines:8d} + {suppressed}" for name, (lines, suppressed) in
             report["rejections_logged"].items()]
    rows += ["outputs checked (finite, sizes, joint limits)"]
    rows += [f"  {topic:42s} {n:8d}" for topic, n in report["checked"].items()]
    if "flood" in report:
        fl = report["flood"]
        for when in ("before", "during"):
            r = fl[when]
            rows.append(f"  rates {when:6s} the flood: IK {r['ik_solutions_per_s']:6.1f} solutions and limbs >= "
                        f"{r['limb_commands_per_s_min']:6.1f} commands per robot second ({r['robot_s']:.2f} s)")
    rows += [f"crashes                 {len(report['crashed'])}  {', '.join(report['crashed'])}",
             f"non-finite outputs      {report['nonfinite']}",
             f"limit violations        {report['limit_violations']}",
             f"wrong-size outputs      {report['size_errors']}",
             f"invalid params accepted {len(report['accepted_invalid'])}",
             f"params changed          {len(report.get('parameters_changed', []))}",
             f"watchdog trips (a limb silent 20 ms of robot time: damping)  {report['watchdog_trips']}",
             f"robot time at the end   {report['robot_time_s']:.2f} s"]
    rows += [f"  ! {v}" for v in report["violation_examples"] + report["accepted_invalid"][:10]
             + report.get("parameters_changed", [])[:10]]
    return "\n".join(rows)


def start_graph(graph) -> None:
    """The whole graph in lockstep, as `coman demo` runs it."""
    from coman_bringup.graph_start import start_robot

    start_robot(graph, "lockstep", ik=True)
    graph.add("teleop", "teleop_node", (), {"task": "r_wrist"})
    graph.add_cartesian_stiffness()


def healthy(report: dict) -> bool:
    return not (report["crashed"] or report["nonfinite"] or report["limit_violations"] or report["size_errors"]
                or report["accepted_invalid"] or report.get("parameters_changed"))


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument("--examples", type=int, default=3000, help="hypothesis examples over the topics")
    parser.add_argument("--param-examples", type=int, default=600, help="hypothesis examples over the parameters")
    parser.add_argument("--flood-seconds", type=float, default=20.0, help="wall time of the flood (0: none)")
    parser.add_argument("--flood-rate", type=float, default=10000.0, help="flood messages per second and topic")
    parser.add_argument("--seed", type=int, default=None, help="hypothesis seed (default: derandomized)")
    parser.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: a random free-ish id)")
    parser.add_argument("--out", default=None, help="where run folders go (default ./out)")
    return parser


def main(args) -> int:
    """`coman fuzz`: start the graph, flood, fuzz topics and parameters, print the table, write report.json."""
    import random

    from coman_bringup.env import apply_to_this_process
    from coman_bringup.graph_start import new_run_dir
    from coman_bringup.processes import Graph

    domain = args.domain if args.domain is not None else random.randint(30, 90)
    run_dir = new_run_dir(args.out, "fuzz")
    apply_to_this_process(domain, run_dir / "ros_logs")
    print(f"coman fuzz: domain {domain}; output {run_dir}", flush=True)
    wall = time.monotonic()
    with Graph(domain, run_dir) as graph:
        monitor, fuzzer = Monitor(domain), None
        try:
            start_graph(graph)
            fuzzer = Fuzzer(domain)
            run = FuzzRun(graph, monitor, fuzzer)
            if not monitor.wait_for(lambda: monitor.checked.get("/cartesian/solution", 0) > 0, 240.0):
                print("coman fuzz: the IK published nothing; giving up", file=sys.stderr)
                return 1
            missing = fuzzer.wait_matched()
            if missing:
                print(f"coman fuzz: no subscriber on {', '.join(missing)}", file=sys.stderr)
            if args.flood_seconds > 0:
                print(f"flood: {args.flood_seconds:g} s at up to {args.flood_rate:g} Hz per topic ...", flush=True)
                run.run_flood(args.flood_seconds, args.flood_rate)
            print(f"topics: {args.examples} examples ...", flush=True)
            run.run_topics(args.examples, args.seed)
            print("serialized bytes that are no message: 40 per control-rate input ...", flush=True)
            run.run_malformed_bytes(40)
            print(f"parameters: {args.param_examples} examples ...", flush=True)
            run.run_parameters(args.param_examples, args.seed)
            run.wait_robot_time(1.0)
            report = run.summarize()
        finally:
            if fuzzer is not None:
                fuzzer.close()
            monitor.close()
    report["wall_s"] = time.monotonic() - wall
    print(format_table(report))
    print(f"wall time {report['wall_s']:.0f} s")
    (run_dir / "report.json").write_text(json.dumps(report, indent=2, default=str))
    ok = healthy(report)
    print("coman fuzz: " + ("PASS" if ok else "FAIL"))
    return 0 if ok else 1


def _flood_main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m coman_bringup.fuzz")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("flood", help="the flooding subprocess of `coman fuzz` (prints one JSON line)")
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--rate", type=float, required=True)
    args = parser.parse_args(argv)
    print(json.dumps(flood(args.seconds, args.rate)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(_flood_main())
